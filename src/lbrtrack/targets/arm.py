"""The whole arm follows the hand: task-space conditioning, then differential IK, seven targets.

Where :class:`~lbrtrack.targets.conditioning.TargetConditioner` maps each hand sample to one
joint angle and filters that, the arm's conditioner filters the hand itself and moves the
flange:

Per hand sample (:meth:`ArmTargetConditioner.add_sample`): the same rejections as the
single-joint conditioner (NaN, lost tracking, out-of-order capture times, jumps faster than
``max_hand_speed`` with re-acquisition after ``reacquire_samples`` consistent samples), the
tracker latency from the stream's timestamps (:mod:`lbrtrack.targets.latency`), then one
constant-jerk Kalman filter per axis of the hand position in the robot base frame
(:class:`~lbrtrack.targets.conditioning.JerkKalman`, capture-time axis).

Per tick (:meth:`ArmTargetConditioner.tick`, every ``tick_period``, 4 ms): the hand predicted
to the end of the tick (latency and the tick compensated), plus ``offset`` (the flange's place
relative to the hand, base frame), is the flange's target; the flange's orientation is held at
its orientation when the conditioner started. One damped-least-squares step
(:func:`lbrtrack.targets.ik.dls_step`: joint ranges, speeds and accelerations, singularity
damping, workspace clamp) gives the seven joint targets at the tick's end and their rates.
Each joint's :class:`~lbrtrack.targets.handoff.LatestTarget` gets the segment
``(t, q_i, qd_i, 0, 0, status)``: position continuous across ticks (each segment ends where the
next starts), the rate as velocity feedforward. With ``acceleration_feedforward`` the segment
also carries the IK path's acceleration (a second IK step one tick ahead,
:func:`central_acceleration`), and ``smoothing_hz`` lets the hand prediction's jump at each
sample enter the flange target continuous in position, velocity and acceleration
(:meth:`ArmTargetConditioner.smoothed_estimate`). With ``follower_hz`` a jerk-limited
follower (:func:`follower_step`) stands between the IK and the hand-offs: each published
segment starts where the last one has got to, continuous in position, velocity and
acceleration, within acceleration, jerk and speed bounds, from the arm at rest at ``q0``.
With no accepted sample for ``stale_after`` s
the flange's target freezes where it is and the joints brake within their limits.

Statuses: ``"ok"``, ``"outside workspace"`` (the target was clamped to the nearest reachable
point; :attr:`ArmTargetConditioner.clamped_by` says how far, m), ``"at joint limit"``,
``"velocity limited"``, ``"near singularity"``, and the single-joint conditioner's rejection
and ``"stale: ..."`` strings. Everything takes the time as an argument, so the same code runs
in a thread (:class:`ArmTargetPump`) and in lockstep (:func:`condition_arm_lockstep`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.targets.conditioning import (
    FUTURE_CAPTURE,
    JUMP_REJECTED,
    NAN_REJECTED,
    OK,
    OUT_OF_ORDER,
    TRACKING_LOST,
    JerkKalman,
    TargetPump,
)
from lbrtrack.targets.handoff import LatestTarget
from lbrtrack.targets.ik import (
    AT_LIMIT,
    NEAR_SINGULAR,
    OUTSIDE_WORKSPACE,
    VELOCITY_LIMITED,
    ArmKinematics,
    IKConfig,
    Workspace,
    dls_step,
    flange,
)
from lbrtrack.targets.latency import LatencyEstimator
from lbrtrack.targets.mapping import FrameTransform
from lbrtrack.targets.sample import TargetSample

__all__ = [
    "OUTSIDE_WORKSPACE_STATUS",
    "ArmConditionedRun",
    "ArmConditioningConfig",
    "ArmTargetConditioner",
    "ArmTargetPump",
    "central_acceleration",
    "condition_arm_lockstep",
    "follower_step",
    "smoothing_transition",
]

OUTSIDE_WORKSPACE_STATUS = "outside workspace"
N_JOINTS = 7
OFF_SCHEDULE = 0.25  # a tick more than this share of a period late or early is off schedule


@dataclass(frozen=True, slots=True)
class ArmConditioningConfig:
    """Settings of :class:`ArmTargetConditioner` (SI units).

    Attributes:
        tick_period: IK step and publication period, s.
        stale_after: watchdog timeout since the last accepted sample, s.
        measurement_noise: standard deviation of a hand position sample per axis, m.
        filter_bandwidth_hz: per-axis Kalman filter bandwidth parameter, Hz (3 Hz: the
            synthetic hand's 1 m/s reaches leave the flange target within 5 mm of the hand's
            offset point, against 14 mm at the joint conditioner's 2 Hz).
        predict: compensate latency by prediction.
        max_prediction: longest extrapolation of the estimate, s.
        max_hand_speed: faster apparent hand motion is a jump, m/s.
        jump_margin: noise allowance of the jump test, m.
        reacquire_samples: consistent rejected samples in a row that re-seed the target.
        offset: the flange's target relative to the hand, base frame, m.
        max_feedforward_speed: bound on the predicted hand velocity used as feedforward, m/s.
        latency_window, transit_floor: of the latency estimator, s.
        acceleration_feedforward: publish the joint targets' acceleration with each segment
            (:func:`central_acceleration`, from this tick's IK step, the last one and one
            step ahead); False: the rate only, ``(t, q, qd, 0, 0)``. Either way the positions
            at the ticks are the IK's.
        acceleration_profile: ``"constant"`` (the mean over the tick, no jerk) or
            ``"linear"`` (from the path's acceleration at the tick's start to the one at its
            end, with that jerk) (:func:`central_acceleration`).
        smoothing_hz: 0, or the triple pole (Hz) at which the flange target's correction
            after each hand sample dies out (:func:`smoothing_transition`): the Kalman
            filter's prediction jumps at every sample, its corrections then enter the
            target continuous in position, velocity and acceleration.
        max_feedforward_acceleration: bound on a published acceleration, rad/s^2 (below the
            controllers' 15 rad/s^2 plausibility bound; the IK's rate change may reach its
            ``max_acceleration``).
        follower_hz: 0 (off: each joint's segment is the IK's), or the triple pole (Hz) of the
            jerk-limited follower between the IK and the hand-offs
            (:func:`follower_step`): every published segment then starts where the last one
            has got to at the tick (position, velocity and acceleration continuous across
            ticks, off-schedule ones included), from the arm at rest at ``q0`` when the
            conditioner starts, with its jerk within ``follower_max_jerk`` and its
            acceleration within ``follower_max_acceleration``.
        follower_max_acceleration: the follower's acceleration bound, rad/s^2 (8: with the
            loop's re-anchor blend at the start of commanding, which cancels the target's
            acceleration there and adds at most 0.374 of it plus its own 2 + 2 rad/s^2, the
            desired motion stays within the controllers' 15 rad/s^2).
        follower_max_jerk: the follower's jerk bound, rad/s^3 (0 to the acceleration bound
            in two ticks; below the controllers' 1e4 rad/s^3 plausibility bound).
    """

    tick_period: float = 0.004
    stale_after: float = 0.1
    measurement_noise: float = 5e-4
    filter_bandwidth_hz: float = 3.0
    predict: bool = True
    max_prediction: float = 0.1
    max_hand_speed: float = 5.0
    jump_margin: float = 0.03
    reacquire_samples: int = 5
    offset: tuple[float, float, float] = (0.0, 0.0, 0.10)
    max_feedforward_speed: float = 1.5
    latency_window: float = 10.0
    transit_floor: float = 0.0
    acceleration_feedforward: bool = False
    max_feedforward_acceleration: float = 12.0
    acceleration_profile: str = "constant"
    smoothing_hz: float = 0.0
    follower_hz: float = 0.0
    follower_max_acceleration: float = 8.0
    follower_max_jerk: float = 1000.0

    def __post_init__(self) -> None:
        for name in (
            "tick_period",
            "stale_after",
            "measurement_noise",
            "filter_bandwidth_hz",
            "max_prediction",
            "max_hand_speed",
            "max_feedforward_speed",
            "latency_window",
            "max_feedforward_acceleration",
            "follower_max_acceleration",
            "follower_max_jerk",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"ArmConditioningConfig.{name} must be a number")
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"ArmConditioningConfig.{name} must be > 0, got {value}")
        if len(self.offset) != 3 or not all(math.isfinite(v) for v in self.offset):
            raise ParameterError("ArmConditioningConfig.offset must be three finite numbers (m)")
        if self.stale_after <= self.tick_period:
            raise ParameterError("ArmConditioningConfig: stale_after must exceed tick_period")
        if not isinstance(self.reacquire_samples, int) or self.reacquire_samples < 1:
            raise ParameterError("ArmConditioningConfig.reacquire_samples must be an integer >= 1")
        if not (math.isfinite(self.smoothing_hz) and self.smoothing_hz >= 0.0):
            raise ParameterError("ArmConditioningConfig.smoothing_hz must be >= 0 (Hz)")
        if not (
            isinstance(self.follower_hz, int | float)
            and math.isfinite(self.follower_hz)
            and 0.0 <= self.follower_hz * self.tick_period <= 0.1
        ):
            raise ParameterError(
                "ArmConditioningConfig.follower_hz must be >= 0 Hz and at most 0.1 / tick_period"
                f" (a stable sampled follower), got {self.follower_hz!r}"
            )
        if self.acceleration_profile not in ("constant", "linear"):
            raise ParameterError(
                "ArmConditioningConfig.acceleration_profile must be 'constant' or 'linear', got "
                f"{self.acceleration_profile!r}"
            )
        if not isinstance(self.acceleration_feedforward, bool):
            raise ParameterError("ArmConditioningConfig.acceleration_feedforward must be a bool")


def _ik_status(flags: int) -> str:
    if flags & OUTSIDE_WORKSPACE:
        return OUTSIDE_WORKSPACE_STATUS
    if flags & AT_LIMIT:
        return "at joint limit"
    if flags & VELOCITY_LIMITED:
        return "velocity limited"
    if flags & NEAR_SINGULAR:
        return "near singularity"
    return OK


def smoothing_transition(omega: float, dt: float) -> np.ndarray:
    """``exp(A dt)`` of the error ``e`` with ``(d/dt + omega)^3 e = 0`` (triple pole at
    ``-omega`` rad/s), state ``(e, de/dt, d2e/dt2)``: how a correction of the flange target
    dies out over ``dt`` s (Taylor series; ``omega dt`` is well below 1 at a tick)."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(omega**3), -3.0 * omega**2, -3.0 * omega]])
    Ad = A * dt
    term = np.eye(3)
    phi = np.eye(3)
    for n in range(1, 25):
        term = term @ Ad / n
        phi = phi + term
    return phi


def follower_step(
    state: np.ndarray,
    target: np.ndarray,
    omega: float,
    dt: float,
    max_acceleration: float,
    max_jerk: float,
    max_velocity: np.ndarray | None = None,
) -> np.ndarray:
    """The jerk over the next ``dt`` s of a jerk-limited follower per joint, rad/s^3.

    ``state`` and ``target`` are ``(3, n)``: position (rad), velocity (rad/s) and
    acceleration (rad/s^2) of the follower and of the target at the tick; ``target`` may carry
    a fourth row, the target's jerk. The jerk places the error's three poles at ``-omega``
    (rad/s) with the target's derivatives fed forward,
    ``j = j_t + 3 w (a_t - a) + 3 w^2 (v_t - v) + w^3 (q_t - q)`` (exact on a target within
    the bounds), then within ``max_jerk`` and such that the acceleration at the tick's end
    stays within ``max_acceleration``, and (``max_velocity``, rad/s per joint) such that the
    velocity the follower would reach at the tick's end if its acceleration were then ramped
    to zero at ``max_jerk`` in whole ticks, ``v_1 + a_1 (|a_1| / (2 J) + dt / 2)``, stays
    within the bound (the largest such jerk, in closed form; braking at ``-max_jerk`` where
    none is; the acceleration bound first). Piecewise-constant jerk keeps the follower's
    position, velocity and acceleration continuous; ``omega dt`` of at most 0.63 (0.1 cycle
    per tick) keeps the sampled loop stable (poles at 0.83 for 10 Hz at 4 ms).
    """
    q, v, a = state[0], state[1], state[2]
    jerk = target[3] if len(target) > 3 else 0.0
    j = (
        jerk
        + 3.0 * omega * (target[2] - a)
        + 3.0 * omega**2 * (target[1] - v)
        + omega**3 * (target[0] - q)
    )
    j = np.clip(j, -max_jerk, max_jerk)
    j = np.clip(j, (-max_acceleration - a) / dt, (max_acceleration - a) / dt)
    if max_velocity is None:
        return j
    vmax = np.asarray(max_velocity, dtype=float)
    # the peak is v + a dt / 2 + g(a_1), g(x) = x dt + x |x| / (2 J), rising in a_1: the
    # acceleration at the tick's end that puts it at +-vmax, g(x) = r solved in closed form
    J = max_jerk

    def root(r: np.ndarray) -> np.ndarray:
        return np.sign(r) * J * (np.sqrt(dt * dt + 2.0 * np.abs(r) / J) - dt)

    base = v + 0.5 * a * dt
    j_hi = np.clip((root(vmax - base) - a) / dt, -J, J)
    j_lo = np.clip((root(-vmax - base) - a) / dt, -J, J)
    j = np.maximum(np.minimum(j, j_hi), np.minimum(j_lo, j_hi))
    return np.clip(j, (-max_acceleration - a) / dt, (max_acceleration - a) / dt)


def central_acceleration(
    qd_prev: np.ndarray,
    qd: np.ndarray,
    qd_next: np.ndarray,
    dt: float,
    max_acceleration: float,
    linear: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Rate, acceleration and jerk at a tick's start of the segment over the tick (rad/s,
    rad/s^2, rad/s^3).

    The IK's joint targets are a polygon: rate ``qd_prev`` over the last tick, ``qd`` over
    this one, ``qd_next`` over the next (predicted). Its acceleration at the tick's start is
    the second difference of the positions ``A_0 = (qd - qd_prev) / dt``, at its end
    ``A_1 = (qd_next - qd) / dt``, each clipped to ``max_acceleration``. ``linear``: the
    acceleration goes from ``A_0`` to ``A_1`` over the tick (jerk ``(A_1 - A_0) / dt``: the
    acceleration is continuous across ticks); otherwise it is their mean (the central
    difference ``(qd_next - qd_prev) / (2 dt)``), jerk 0. The rate at the start,
    ``v_0 = qd - dt (2 a_0 + a_1) / 6`` (``a_0``, ``a_1`` the segment's accelerations at its
    ends), makes the segment end exactly at the next tick's target ``q + qd dt``, so the
    positions stay continuous whatever the clip. Returns ``(v_0, a_0, jerk, clipped)``.
    """
    a0_raw = (qd - qd_prev) / dt
    a1_raw = (qd_next - qd) / dt
    a0 = np.clip(a0_raw, -max_acceleration, max_acceleration)
    a1 = np.clip(a1_raw, -max_acceleration, max_acceleration)
    clipped = bool(np.any(a0 != a0_raw) or np.any(a1 != a1_raw))
    if not linear:
        a0 = a1 = np.clip(0.5 * (a0_raw + a1_raw), -max_acceleration, max_acceleration)
    jerk = (a1 - a0) / dt
    return qd - dt * (2.0 * a0 + a1) / 6.0, a0, jerk, clipped


class ArmTargetConditioner:
    """Hand samples in, seven joint targets out through differential IK (module doc).

    Args:
        kinematics: the arm (:class:`lbrtrack.model.rigid.ArmDynamics` or any
            :class:`~lbrtrack.targets.ik.ArmKinematics`).
        q0: the joint positions at the start, rad (the measured ones); the flange's
            orientation there is held.
        config: conditioning settings.
        ik: differential-IK limits and gains (default: iiwa 14 ranges and speeds).
        workspace: where the flange can go (default :class:`~lbrtrack.targets.ik.Workspace`).
        base_from_tracker: tracker frame -> robot base frame.
        outputs: the seven hand-offs the loop reads (new ones if None).
    """

    def __init__(
        self,
        kinematics: ArmKinematics,
        q0: Sequence[float],
        config: ArmConditioningConfig | None = None,
        ik: IKConfig | None = None,
        workspace: Workspace | None = None,
        base_from_tracker: FrameTransform | None = None,
        outputs: Sequence[LatestTarget] | None = None,
    ) -> None:
        q = np.asarray(q0, dtype=float)
        if q.shape != (N_JOINTS,) or not np.all(np.isfinite(q)):
            raise ParameterError("ArmTargetConditioner: q0 must be seven finite angles (rad)")
        self.kinematics = kinematics
        self.config = cfg = config or ArmConditioningConfig()
        self.ik = ik or IKConfig()
        self.workspace = workspace if workspace is not None else Workspace()
        self.base_from_tracker = base_from_tracker or FrameTransform()
        if outputs is None:
            outputs = tuple(LatestTarget(float(v)) for v in q)
        if len(outputs) != N_JOINTS:
            raise ParameterError("ArmTargetConditioner: need seven outputs")
        self.outputs = tuple(outputs)
        self.q = q.copy()
        self.qd = np.zeros(N_JOINTS)
        p0, self.rotation = flange(kinematics, q)
        self.offset = np.asarray(cfg.offset, dtype=float)
        self._hold = p0
        self.latency = LatencyEstimator(cfg.latency_window, cfg.transit_floor)
        self.kalman = tuple(
            JerkKalman(cfg.measurement_noise, cfg.filter_bandwidth_hz) for _ in range(3)
        )
        self.received = 0
        self.accepted = 0
        self.rejected = 0
        self.clamped_ticks = 0
        self.accel_limited_ticks = 0
        self._smooth: np.ndarray | None = None  # (3 axes, pos/vel/acc) at _smooth_t
        self._smooth_t = math.nan
        self.clamped_by = 0.0
        self.max_clamped_by = 0.0
        self._last_t_capture = -math.inf
        self._last_position: np.ndarray | None = None
        self._last_accept_receive = -math.inf
        self._pending: tuple[np.ndarray, float, int] | None = None
        self._last_reject = ""
        self._last_reject_receive = -math.inf
        self._stale = True
        self.status = "no target yet"
        self.flange_target = p0.copy()
        self.position_error = 0.0
        self.off_schedule_ticks = 0
        self._t_tick = -math.inf
        # the follower's last published segments (t, then q, qd, qdd, jerk per joint)
        self._follow_t = -math.inf
        self._follow = np.zeros((4, N_JOINTS))
        self._follow[0] = q
        self._qd_max = np.asarray(self.ik.qd_max, dtype=float)

    # -- per sample ----------------------------------------------------------------------
    def add_sample(self, sample: TargetSample) -> str:
        """Fold in one sample; return ``"ok"`` or why it was rejected."""
        self.received += 1
        if not sample.finite:
            return self._reject(NAN_REJECTED, sample.t_receive)
        if not sample.valid:
            return self._reject(TRACKING_LOST, sample.t_receive)
        if sample.t_capture <= self._last_t_capture:
            return self._reject(OUT_OF_ORDER, sample.t_receive)
        offset = self.latency.offset
        if not math.isnan(offset) and sample.t_capture + offset > sample.t_receive + 0.05:
            return self._reject(FUTURE_CAPTURE, sample.t_receive)
        p = np.asarray(self.base_from_tracker.apply(sample.position), dtype=float)
        t_cap = sample.t_capture
        cfg = self.config
        if self._last_position is not None:
            gap = t_cap - self._last_t_capture
            if not self._consistent(self._last_position, p, gap):
                pending = self._pending
                if pending is not None and self._consistent(pending[0], p, t_cap - pending[1]):
                    pending = (p, t_cap, pending[2] + 1)
                else:
                    pending = (p, t_cap, 1)
                self._pending = pending
                if pending[2] < cfg.reacquire_samples:
                    return self._reject(JUMP_REJECTED, sample.t_receive)
                for k in self.kalman:
                    k.initialised = False
                self._smooth = None
        self._pending = None
        self.latency.update(sample)
        restart = t_cap - self._last_t_capture > cfg.stale_after
        if restart:
            self._smooth = None
        for axis, k in enumerate(self.kalman):
            if restart or not k.initialised:
                k.reset(t_cap, float(p[axis]))
            else:
                k.update(t_cap, float(p[axis]))
        self._last_t_capture = t_cap
        self._last_position = p
        self._last_accept_receive = sample.t_receive
        self.accepted += 1
        return OK

    def _consistent(self, p0: np.ndarray, p1: np.ndarray, dt: float) -> bool:
        cfg = self.config
        return float(np.linalg.norm(p1 - p0)) <= cfg.max_hand_speed * max(dt, 0.0) + (
            cfg.jump_margin
        )

    def _reject(self, reason: str, t_receive: float) -> str:
        self.rejected += 1
        self._last_reject = reason
        if math.isfinite(t_receive):
            self._last_reject_receive = t_receive
        return reason

    # -- per tick ------------------------------------------------------------------------
    def hand_estimate(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """The hand's position (m) and velocity (m/s), base frame, predicted to ``now``."""
        cfg = self.config
        pos = np.empty(3)
        vel = np.empty(3)
        for axis, k in enumerate(self.kalman):
            if cfg.predict:
                t_eval = min(now - self.latency.offset, k.t + cfg.max_prediction)
                th, om, _, _ = k.predict(t_eval)
            else:
                th, om = float(k.x[0]), float(k.x[1])
            pos[axis], vel[axis] = th, om
        speed = float(np.linalg.norm(vel))
        if speed > cfg.max_feedforward_speed:
            vel *= cfg.max_feedforward_speed / speed
        return pos, vel

    def _eval_time(self, now: float) -> float:
        k = self.kalman[0]
        return min(now - self.latency.offset, k.t + self.config.max_prediction)

    def _prediction(self, t_eval: float) -> np.ndarray:
        return np.array([k.predict(t_eval)[:3] for k in self.kalman])

    def _bounded(self, vel: np.ndarray) -> np.ndarray:
        speed = float(np.linalg.norm(vel))
        limit = self.config.max_feedforward_speed
        return vel * (limit / speed) if speed > limit else vel

    def smoothed_estimate(
        self, now: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The hand (position m, velocity m/s, base frame) at ``now + dt`` and one tick
        further, the Kalman prediction plus the decaying correction (``smoothing_hz``).

        The smoothed state ``S`` (position, velocity, acceleration per axis) at the last
        tick's evaluation time ``t0`` is compared with the current filter's prediction ``R``
        at ``t0``; the difference (the prediction's jump at the samples since) decays as
        :func:`smoothing_transition` to ``t1``: ``S(t1) = R(t1) + Phi (S(t0) - R(t0))``.
        Without new samples ``S`` moves as the prediction. Advances the state to ``t1``.
        """
        dt = self.config.tick_period
        omega = 2.0 * math.pi * self.config.smoothing_hz
        t1 = self._eval_time(now + dt)
        r1 = self._prediction(t1)
        if self._smooth is None or not self.config.predict:
            s1 = r1
        else:
            err = self._smooth - self._prediction(self._smooth_t)
            s1 = r1 + err @ smoothing_transition(omega, t1 - self._smooth_t).T
        t2 = self._eval_time(now + 2.0 * dt)
        s2 = self._prediction(t2) + (s1 - r1) @ smoothing_transition(omega, t2 - t1).T
        self._smooth, self._smooth_t = s1, t1
        return s1[:, 0], self._bounded(s1[:, 1]), s2[:, 0], self._bounded(s2[:, 1])

    def tick(self, now: float, source_status: str = OK) -> str:
        """Advance to local time ``now`` (s): one IK step, publish seven segments."""
        cfg = self.config
        dt = cfg.tick_period
        age = now - self._last_accept_receive
        fresh = all(k.initialised for k in self.kalman) and age <= cfg.stale_after
        ahead: tuple[np.ndarray, np.ndarray] | None = None
        if fresh:
            if cfg.smoothing_hz > 0.0:
                if self._stale:
                    self._smooth = None
                hand, vel, hand2, vel2 = self.smoothed_estimate(now)
                ahead = (hand2 + self.offset, vel2)
            else:
                hand, vel = self.hand_estimate(now + dt)
            target = hand + self.offset
            self._stale = False
        else:
            if not self._stale:
                self._hold = flange(self.kinematics, self.q)[0]
            self._stale = True
            target, vel = self._hold, np.zeros(3)
        if math.isfinite(self._t_tick) and abs(now - self._t_tick - dt) > OFF_SCHEDULE * dt:
            # a late tick (a loaded machine), or an early one as a thread catches up: the loop
            # has run each joint's last segment past its end, or not to it; start from where it
            # got, so the published position does not step by the rate times the difference
            # (the follower starts there by itself, and the IK keeps its own path)
            self.off_schedule_ticks += 1
            if cfg.follower_hz == 0.0:
                self.q = np.array([out.read(now)[0] for out in self.outputs])
        self._t_tick = now
        step = dls_step(
            self.kinematics, self.q, self.qd, target, self.rotation, vel, dt, self.ik,
            self.workspace,
        )  # fmt: skip
        q_now, qd_prev = self.q, self.qd
        self.q, self.qd = step.q, step.qd
        self.clamped_by = step.clamped_by
        if step.clamped_by > 0.0:
            self.clamped_ticks += 1
            self.max_clamped_by = max(self.max_clamped_by, step.clamped_by)
        self.flange_target = target
        self.position_error = step.position_error
        if fresh:
            status = _ik_status(step.flags)
            if status == OK and self._last_reject_receive > self._last_accept_receive:
                status = self._last_reject
        elif source_status and source_status != OK:
            status = f"stale: {source_status}"
        elif self._last_reject_receive > self._last_accept_receive:
            status = f"stale: {self._last_reject}"
        elif self.accepted == 0:
            status = "stale: no sample yet"
        else:
            status = f"stale: no sample for {age:.2f} s"
        self.status = status
        if not cfg.acceleration_feedforward:
            if cfg.follower_hz > 0.0:
                zero = np.zeros(N_JOINTS)
                self._publish_followed(now, np.array([q_now, step.qd, zero]), status)
                return status
            for i, out in enumerate(self.outputs):
                out.publish((now, float(q_now[i]), float(step.qd[i]), 0.0, 0.0, status))
            return status
        # the next tick's step, from the hand predicted one tick further (same limits)
        if ahead is not None:
            target2, vel2 = ahead
        elif fresh:
            hand2, vel2 = self.hand_estimate(now + 2.0 * dt)
            target2 = hand2 + self.offset
        else:
            target2, vel2 = target, np.zeros(3)
        qd_next = dls_step(
            self.kinematics, step.q, step.qd, target2, self.rotation, vel2, dt, self.ik,
            self.workspace,
        ).qd  # fmt: skip
        v0, a, jerk, clipped = central_acceleration(
            qd_prev, step.qd, qd_next, dt, cfg.max_feedforward_acceleration,
            cfg.acceleration_profile == "linear",
        )  # fmt: skip
        if clipped:
            self.accel_limited_ticks += 1
        if cfg.follower_hz > 0.0:
            self._publish_followed(now, np.array([q_now, v0, a, jerk]), status)
            return status
        for i, out in enumerate(self.outputs):
            out.publish((now, float(q_now[i]), float(v0[i]), float(a[i]), float(jerk[i]), status))
        return status

    def _publish_followed(self, now: float, target: np.ndarray, status: str) -> None:
        """Publish the jerk-limited follower's segments (``follower_hz``) towards ``target``
        (rows: the IK's joint targets, rates, accelerations and jerks at ``now``, s).

        The follower starts where its last segments have got to at ``now``, evaluated as
        the hand-offs extrapolate them (beyond a hand-off's ``max_age`` the loop has held
        the target at rest: the follower then starts there, at rest); the first one starts
        at ``q0``, at rest (the arm as the conditioner found it)."""
        cfg = self.config
        dt = cfg.tick_period
        f = self._follow
        tau = now - self._follow_t
        state = np.empty((3, N_JOINTS))
        if not math.isfinite(tau):
            state[0], state[1], state[2] = f[0], 0.0, 0.0
        else:
            for i, out in enumerate(self.outputs):
                m = min(max(tau, 0.0), out.max_age)
                state[0, i] = f[0, i] + m * (f[1, i] + m * (0.5 * f[2, i] + m * f[3, i] / 6.0))
                if tau > out.max_age:
                    state[1, i] = state[2, i] = 0.0
                else:
                    state[1, i] = f[1, i] + m * (f[2, i] + 0.5 * m * f[3, i])
                    state[2, i] = f[2, i] + m * f[3, i]
        jerk = follower_step(
            state, target, 2.0 * math.pi * cfg.follower_hz, dt, cfg.follower_max_acceleration,
            cfg.follower_max_jerk, self._qd_max,
        )  # fmt: skip
        f[:3] = state
        f[3] = jerk
        self._follow_t = now
        for i, out in enumerate(self.outputs):
            out.publish(
                (now, float(f[0, i]), float(f[1, i]), float(f[2, i]), float(f[3, i]), status)
            )

    def stats(self) -> dict[str, Any]:
        """Status, latency, counters and the workspace clamp for the status line and summary."""
        return {
            "status": self.status,
            "latency": self.latency.stats().as_dict(),
            "received": self.received,
            "accepted": self.accepted,
            "rejected": self.rejected,
            "clamped_ticks": self.clamped_ticks,
            "acceleration_limited_ticks": self.accel_limited_ticks,
            "off_schedule_ticks": self.off_schedule_ticks,
            "max_clamped_by_m": self.max_clamped_by,
            "q": [float(v) for v in self.q],
        }


@dataclass
class ArmTargetPump(TargetPump):
    """Runs a source and an :class:`ArmTargetConditioner` in a background thread.

    As :class:`lbrtrack.targets.conditioning.TargetPump` (whose thread it runs); ``clock`` must
    be the loop's clock. When the thread dies every joint's target holds, at rest.
    """

    conditioner: ArmTargetConditioner  # type: ignore[assignment]
    _thread_name: ClassVar[str] = "lbrtrack-arm"

    def _fail(self, now: float, reason: str) -> None:
        for out in self.conditioner.outputs:
            out.publish((now, out.read(now)[0], 0.0, 0.0, 0.0, reason))


@dataclass(frozen=True)
class ArmConditionedRun:
    """The conditioned arm targets per tick: times (s), joints (rad), rates, flange targets."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    flange_target: np.ndarray
    status: list[str]


def condition_arm_lockstep(
    samples_by: Callable[[float], list[TargetSample]],
    conditioner: ArmTargetConditioner,
    t_end: float,
) -> ArmConditionedRun:
    """Run source and conditioner on a simulated clock from 0 to ``t_end`` s, one row a tick
    (the joint targets at the tick, the flange target of the step)."""
    tick = conditioner.config.tick_period
    n = int(np.ceil(t_end / tick - 1e-9))
    t = np.arange(n) * tick
    q = np.empty((n, N_JOINTS))
    qd = np.empty((n, N_JOINTS))
    target = np.empty((n, 3))
    status: list[str] = []
    for k in range(n):
        for s in samples_by(t[k]):
            conditioner.add_sample(s)
        q[k] = conditioner.q
        status.append(conditioner.tick(t[k]))
        qd[k] = conditioner.qd
        target[k] = conditioner.flange_target
    return ArmConditionedRun(t, q, qd, target, status)
