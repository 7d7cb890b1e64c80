"""The command guard: the last check between a controller and the robot (every cycle).

Torque mode (per joint):

- a non-finite torque request is replaced by 0 N m (then rate limited), counted ``non_finite``;
- the request is clamped to ``+-max_torque`` N m (``torque_clamped``);
- its change from the previous guarded torque is limited to ``max_torque_rate * dt``
  (``rate_limited``); after a gap the previous torque is re-anchored (:meth:`anchor_torque`)
  near the last command sent: what the robot reports it applies (``commandedTorque``) is
  believed only as far as the measured joint torque moved the same way since that command
  (plus ``max_anchor_mismatch`` N m) and the slew limit allows over the time that passed, so
  a forged report moves the command by at most ``max_anchor_mismatch`` N m;
- the joint position sent with it is kept within ``max_position_offset`` rad of the measured
  position (``offset_clamped``), a non-finite one replaced by the measured one.

Position mode: the commanded joint position moves at most ``max_joint_velocity * dt`` rad per
cycle from the previous command (``step_limited``), re-anchored on resync to the robot's
interpolated position; non-finite requests hold the previous command.

Measurements (:class:`MeasurementCheck`, run by the session on every accepted message before
anything acts on it): a measured motor position, its velocity (the difference over the elapsed
robot time) or a joint torque that no joint can reach from the last accepted sample in the
time that passed (``max_measured_velocity``, ``max_measured_acceleration``,
``max_measured_torque``, ``max_measured_torque_rate``, with the sensors' resolution
``measured_position_noise``, ``measured_torque_noise``) is not taken: the last accepted
measurement is held in its place and the sample counted.

Allocation-free; writes into caller lists. Never raises on the robot path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lbrtrack.errors import ParameterError
from lbrtrack.fri.schema import NUMBER_OF_JOINTS
from lbrtrack.model.robot import RobotModel

__all__ = [
    "IIWA7_MAX_TORQUE",
    "CommandGuard",
    "GuardLimits",
    "robot_guard_limits",
]


_isfinite = math.isfinite

#: Maximum joint torques of the LBR iiwa 7 R800, N m (the smaller arm; safe on the 14 R820 too).
IIWA7_MAX_TORQUE = (176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0)
#: Fastest plausible measured joint speeds, rad/s: twice the LBR iiwa 14 R820's axis speeds
#: (85, 85, 100, 75, 130, 135, 135 deg/s): a joint pushed past its speed limit is still
#: believed, a position that jumps is not.
PLAUSIBLE_VELOCITY = tuple(
    2.0 * math.radians(v) for v in (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0)
)
#: How far a re-anchored torque may differ from the last command beyond what the measured
#: torque confirms, N m per joint (about 3 % of the iiwa 7's torque limits).
ANCHOR_MISMATCH = (5.0, 5.0, 3.0, 3.0, 3.0, 1.0, 1.0)
#: Largest plausible measured joint torques, N m: twice the LBR iiwa 14 R820's torque limits.
PLAUSIBLE_TORQUE = (640.0, 640.0, 352.0, 352.0, 220.0, 80.0, 80.0)


def _seven(name: str, values: tuple[float, ...] | float) -> tuple[float, ...]:
    if isinstance(values, int | float):
        values = (float(values),) * NUMBER_OF_JOINTS
    values = tuple(float(v) for v in values)
    if len(values) != NUMBER_OF_JOINTS or not all(_isfinite(v) and v > 0.0 for v in values):
        raise ParameterError(
            f"guard limit '{name}': expected {NUMBER_OF_JOINTS} finite positive values, "
            f"got {values}"
        )
    return values


@dataclass(frozen=True, slots=True)
class GuardLimits:
    """Per-joint limits (a scalar applies to every joint).

    ``max_torque`` N m; ``max_torque_rate`` N m/s; ``max_position_offset`` rad (torque mode:
    commanded minus measured joint position; the reported friction-restoring dither is 0.1 rad);
    ``max_joint_velocity`` rad/s (position mode); ``max_anchor_mismatch`` N m (how far a
    re-anchored torque may differ from the last command beyond what the measured torque
    confirms; 5 N m on A1-A2, 3 on A3-A5, 1 on the wrist).

    Measurement plausibility (:class:`MeasurementCheck`): ``max_measured_velocity`` rad/s,
    ``max_measured_acceleration`` rad/s^2 (motor side: 2000 rad/s^2 is three times what the
    torque limit gives the paper's A1, 620 rad/s^2 at 640 N m on ``Jc`` = 1.03 kg m^2),
    ``max_measured_torque`` N m, ``max_measured_torque_rate`` N m/s,
    ``measured_position_noise`` rad and ``measured_torque_noise`` N m (the sensors' resolution
    and noise, allowed on top).
    """

    max_torque: tuple[float, ...] = field(default=IIWA7_MAX_TORQUE)
    max_torque_rate: tuple[float, ...] | float = 2000.0
    max_position_offset: tuple[float, ...] | float = 0.1
    max_joint_velocity: tuple[float, ...] | float = 1.0
    max_anchor_mismatch: tuple[float, ...] | float = field(default=ANCHOR_MISMATCH)
    max_measured_velocity: tuple[float, ...] | float = field(default=PLAUSIBLE_VELOCITY)
    max_measured_acceleration: tuple[float, ...] | float = 2000.0
    max_measured_torque: tuple[float, ...] | float = field(default=PLAUSIBLE_TORQUE)
    max_measured_torque_rate: tuple[float, ...] | float = 2.0e5
    measured_position_noise: tuple[float, ...] | float = 1e-4
    measured_torque_noise: tuple[float, ...] | float = 2.0

    def __post_init__(self) -> None:
        for name in _LIMIT_FIELDS:
            object.__setattr__(self, name, _seven(name, getattr(self, name)))


_LIMIT_FIELDS = (
    "max_torque",
    "max_torque_rate",
    "max_position_offset",
    "max_joint_velocity",
    "max_anchor_mismatch",
    "max_measured_velocity",
    "max_measured_acceleration",
    "max_measured_torque",
    "max_measured_torque_rate",
    "measured_position_noise",
    "measured_torque_noise",
)


def robot_guard_limits(robot: RobotModel, **overrides: object) -> GuardLimits:
    """The guard for ``robot``: its per-axis torque limits (N m) and speeds (rad/s, position
    mode), the default torque rate and position offset; ``overrides`` replace any field."""
    fields: dict[str, object] = {
        "max_torque": robot.torque_limits,
        "max_joint_velocity": robot.velocity_limits,
    }
    fields.update(overrides)
    return GuardLimits(**fields)  # type: ignore[arg-type]


class CommandGuard:
    """Mutable guard state (previous commands) and event counters for one session."""

    def __init__(self, limits: GuardLimits | None = None) -> None:
        self.limits = limits or GuardLimits()
        self._tau_prev = [0.0] * NUMBER_OF_JOINTS
        self._tau_out = [0.0] * NUMBER_OF_JOINTS  # the last guarded torque (the anchors' centre)
        self._tau_J_sent = [0.0] * NUMBER_OF_JOINTS  # measured torque when it was sent
        self._has_sent = False
        self._q_prev = [0.0] * NUMBER_OF_JOINTS
        self._q_anchored = False
        self.non_finite = 0
        self.torque_clamped = 0
        self.rate_limited = 0
        self.offset_clamped = 0
        self.step_limited = 0

    def counts(self) -> dict[str, int]:
        """Event counters by name."""
        return {
            "non_finite": self.non_finite,
            "torque_clamped": self.torque_clamped,
            "rate_limited": self.rate_limited,
            "offset_clamped": self.offset_clamped,
            "step_limited": self.step_limited,
        }

    @property
    def torque_anchor(self) -> list[float]:
        """The torque the rate limiter continues from (the last guarded or anchored one, N m;
        the list is updated in place): where a controller restarted after a gap starts its own
        slew from."""
        return self._tau_prev

    def anchor_torque(
        self,
        tau: list[float] | None,
        since_s: float | None = None,
        measured: list[float] | None = None,
    ) -> None:
        """Restart the rate limiter after a gap near the last command sent, never from a
        reported torque alone.

        ``tau``: what the robot reports it applies (``commandedTorque``, N m) or None;
        ``since_s``: robot time since the last command was sent (None: nothing sent yet);
        ``measured``: the measured joint torques now (N m, torque sign applied) or None.
        Before any command was sent the anchor is 0 N m (nothing of the client's is applied).
        Otherwise it is the last guarded torque ``sent`` moved towards the
        report by ``d = tau - sent`` limited to what the measured torque confirms, the band
        from 0 to its change since ``sent`` was commanded widened by ``max_anchor_mismatch``,
        and to ``max_torque_rate * since_s``; then clamped to the torque limit. A forged report
        (any value) so moves the command by at most ``max_anchor_mismatch`` N m plus what the
        joint's torque really did."""
        prev = self._tau_prev
        sent = self._tau_out
        tj_sent = self._tau_J_sent
        has_sent = self._has_sent and since_s is not None and since_s >= 0.0
        tmax = self.limits.max_torque
        rate = self.limits.max_torque_rate
        slack = self.limits.max_anchor_mismatch
        if not has_sent:  # nothing of ours is applied: start from zero
            for i in range(NUMBER_OF_JOINTS):
                prev[i] = 0.0
            return
        for i in range(NUMBER_OF_JOINTS):
            base = sent[i]
            x = tau[i] if tau is not None else base
            d = x - base if _isfinite(x) else 0.0
            moved = 0.0
            if measured is not None and _isfinite(measured[i]):
                moved = measured[i] - tj_sent[i]
            hi = (moved if moved > 0.0 else 0.0) + slack[i]
            lo = (moved if moved < 0.0 else 0.0) - slack[i]
            r = rate[i] * since_s  # type: ignore[operator]
            hi = hi if hi < r else r
            lo = lo if lo > -r else -r
            d = hi if d > hi else (lo if d < lo else d)
            x = base + d
            m = tmax[i]
            prev[i] = m if x > m else (-m if x < -m else x)

    @property
    def last_position(self) -> list[float]:
        """The last position-mode command the limiter let out (rad; its anchor before one)."""
        return self._q_prev

    def anchor_position(self, q: list[float]) -> None:
        """Restart the position-step limiter from ``q`` (rad)."""
        self._q_prev[:] = q
        self._q_anchored = True

    def torque(self, tau: list[float], dt: float, measured: list[float] | None = None) -> None:
        """Guard the torque request ``tau`` (N m) in place; ``dt`` s since the last command;
        ``measured``: the joint torques measured this cycle (N m), kept for the next anchor."""
        lim = self.limits
        tmax = lim.max_torque
        rate = lim.max_torque_rate
        prev = self._tau_prev
        out = self._tau_out
        for i in range(NUMBER_OF_JOINTS):
            x = tau[i]
            if not _isfinite(x):
                self.non_finite += 1
                x = 0.0
            m = tmax[i]
            if x > m:
                x = m
                self.torque_clamped += 1
            elif x < -m:
                x = -m
                self.torque_clamped += 1
            step = rate[i] * dt
            p = prev[i]
            if x > p + step:
                x = p + step
                self.rate_limited += 1
            elif x < p - step:
                x = p - step
                self.rate_limited += 1
            tau[i] = x
            prev[i] = x
            out[i] = x
        self._has_sent = True
        if measured is not None:
            self._tau_J_sent[:] = measured

    def position_offset(self, q: list[float], measured: list[float]) -> None:
        """Keep the torque-mode joint position ``q`` within the offset limit of ``measured``."""
        off = self.limits.max_position_offset
        for i in range(NUMBER_OF_JOINTS):
            x = q[i]
            m = measured[i]
            if not _isfinite(x):
                self.non_finite += 1
                x = m
            d = off[i]
            if x > m + d:
                x = m + d
                self.offset_clamped += 1
            elif x < m - d:
                x = m - d
                self.offset_clamped += 1
            q[i] = x

    def position_step(self, q: list[float], dt: float) -> None:
        """Limit the position-mode command ``q`` (rad, in place) to the velocity limit."""
        prev = self._q_prev
        if not self._q_anchored:
            self.anchor_position(q)
        vmax = self.limits.max_joint_velocity
        for i in range(NUMBER_OF_JOINTS):
            x = q[i]
            p = prev[i]
            if not _isfinite(x):
                self.non_finite += 1
                x = p
            step = vmax[i] * dt
            if x > p + step:
                x = p + step
                self.step_limited += 1
            elif x < p - step:
                x = p - step
                self.step_limited += 1
            q[i] = x
            prev[i] = x


class MeasurementCheck:
    """Plausibility of each measured sample against the last accepted one (run state).

    :meth:`check` takes the measured motor positions ``q`` (rad) and joint torques ``tau``
    (N m) of an accepted message at robot time ``t`` (s). Per joint, with ``dt`` the robot time
    since the last accepted sample, ``v`` its velocity (the difference over the previous
    interval, when known) and ``e`` the sensors' allowance:

    - ``|tau| <= max_measured_torque + e_tau``,
      ``|tau - tau_last| <= max_measured_torque_rate dt + 2 e_tau``;
    - ``|q - q_last| <= max_measured_velocity dt + 2 e_q`` (speed);
    - ``|q - q_last - v dt| <= max_measured_acceleration dt^2 / 2 + 2 e_q`` (acceleration:
      the velocity's change).

    A sample failing any of these is not taken (``check`` returns False; the caller holds the
    last accepted measurement); it counts in :attr:`held`, and :attr:`implausible_run` counts
    such samples in a row. :attr:`plausible_run` counts accepted samples in a row since the
    last held one or :meth:`reset` (a confirmed restart of the robot: the next sample starts
    afresh); a state is *confirmed* when it is at least the session's ``confirm``.

    After a counter jump (:meth:`jumped`: more messages missed than the session tolerates) the
    sample that jumped is not confirmed by what came before it nor does it count itself: the
    state is confirmed only by ``confirm`` plausible samples after the jump's (a forged
    datagram with the counter ahead, carrying a stale copy of the last measurement, is never
    acted on), and no velocity is taken across the jump or from the jump's sample (the next
    acceleration checks do not rest on a stale position).
    """

    def __init__(self, limits: GuardLimits) -> None:
        self.limits = limits
        self.q = [0.0] * NUMBER_OF_JOINTS
        self.tau = [0.0] * NUMBER_OF_JOINTS
        self.v = [0.0] * NUMBER_OF_JOINTS
        self.t = 0.0
        self.has_last = False
        self.has_v = False
        self.held = 0
        self.implausible_run = 0
        self.plausible_run = 0
        self.worst_joint = -1
        self.no_rate = 0

    def jumped(self) -> None:
        """A counter jump before the next sample: confirm afresh after it, no velocity across
        it or from it (class doc)."""
        self.plausible_run = -1
        self.has_v = False
        self.no_rate = 2

    def reset(self) -> None:
        """Forget the last sample (the next one is taken as it is, unconfirmed)."""
        self.has_last = False
        self.has_v = False
        self.plausible_run = 0

    def check(self, t: float, q: list[float], tau: list[float]) -> bool:
        """Whether the sample is plausible; if so it becomes the last accepted one."""
        lim = self.limits
        if self.has_last:
            dt = t - self.t
            if not dt > 0.0:
                dt = 0.0
            vmax = lim.max_measured_velocity
            amax = lim.max_measured_acceleration
            tmax = lim.max_measured_torque
            trate = lim.max_measured_torque_rate
            eq = lim.measured_position_noise
            et = lim.measured_torque_noise
            qs, ts, vs = self.q, self.tau, self.v
            has_v = self.has_v
            for i in range(NUMBER_OF_JOINTS):
                x = tau[i]
                dq = q[i] - qs[i]
                ok = (
                    -tmax[i] - et[i] <= x <= tmax[i] + et[i]
                    and abs(x - ts[i]) <= trate[i] * dt + 2.0 * et[i]
                    and abs(dq) <= vmax[i] * dt + 2.0 * eq[i]
                    and (not has_v or abs(dq - vs[i] * dt) <= 0.5 * amax[i] * dt * dt + 2.0 * eq[i])
                )
                if not ok:
                    self.held += 1
                    self.implausible_run += 1
                    self.plausible_run = 0
                    self.worst_joint = i
                    return False
            if self.no_rate > 0:
                self.no_rate -= 1
                self.has_v = False
            elif dt > 0.0:
                for i in range(NUMBER_OF_JOINTS):
                    vs[i] = (q[i] - qs[i]) / dt
                self.has_v = True
        else:
            tmax = lim.max_measured_torque
            et = lim.measured_torque_noise
            for i in range(NUMBER_OF_JOINTS):
                if not -tmax[i] - et[i] <= tau[i] <= tmax[i] + et[i]:
                    self.held += 1
                    self.implausible_run += 1
                    self.worst_joint = i
                    return False
        self.q[:] = q
        self.tau[:] = tau
        self.t = t
        self.has_last = True
        self.implausible_run = 0
        self.plausible_run += 1
        return True
