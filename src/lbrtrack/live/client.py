"""The 1 kHz tracking client: seven tracking controllers behind the FRI session's hooks.

:class:`TrackingClient` is an :class:`lbrtrack.fri.client.LBRClient`. In COMMANDING_ACTIVE
(torque mode) every cycle it

1. (after a resync) re-anchors: the controllers' run states restart, their slew limiters start
   from the torque the robot reports it applies (``commandedTorque``, clamped to the torque
   limit), their motor-velocity
   and torque-rate filters from the mean rates across the gap (a filter restarted at zero
   velocity on a moving joint would demand ``Cd omega`` at once), every joint's hold
   position is the measured link estimate ``theta_l = theta_m - tau_J/K`` (eq. 3), and joint
   A1's desired motion is moved onto that estimate (:mod:`lbrtrack.live.desired`: the first
   time by anchoring a relative trajectory, later by a decaying quintic blend). Across a gap
   of at most :data:`MAX_BRIDGE_S` inside COMMANDING_ACTIVE the anchor is the estimate plus
   the tracking error of the last cycle before the gap, so the feedback torque continues
   instead of stepping by ``Cp x error``; after longer gaps and on entry into
   COMMANDING_ACTIVE it is the estimate itself;
2. samples A1's desired motion (a trajectory in robot time or the latest conditioned target)
   and runs ``controller.step`` for A1 and for A2-A7, which hold where they were;
3. writes seven torques into the command and one row into a preallocated
   :class:`lbrtrack.recording.LogBuffer`.

Every accepted cycle (monitoring and waiting included) is logged, with the session state, so
the log keeps everything up to the last cycle; rows outside COMMANDING_ACTIVE carry
``tau_d = 0`` (nothing commanded) and ``theta_l_des = theta_l_est``.

Log columns: ``t, tau_d, theta_m, tau_J`` of A1 (robot time s, N m, rad, N m) and
:data:`LOG_EXTRA`: ``theta_l_est`` (eq. 3), ``theta_l_des``, ``omega_l_des``, ``fault``
(A1 controller's fault bits, :func:`lbrtrack.control.runtime.describe_fault`), ``faults_other``
(OR of A2-A7's), ``state`` (FRI session state number), ``quality`` (connection quality
number), ``active`` (1 in COMMANDING_ACTIVE), ``target`` (:data:`TARGET_CODES` of the desired
motion's status), ``blend`` (re-anchoring offset in effect, rad), ``t_local`` (local
monotonic clock, s, for matching the target stream), then :data:`LOG_ARM`: A2-A7's measured
``theta_m_A2`` ... ``theta_m_A7`` (rad), ``tau_J_A2`` ... (N m) and commanded ``tau_d_A2`` ...
(N m; 0 outside COMMANDING_ACTIVE and in position mode), and ``tau_sent``: A1's torque as it
went out after the guard's clamp and slew (N m; the last one sent on a cycle without reply, 0
before any and in position mode), beside the law's output ``tau_d``.

The controllers' torque and slew limits are tightened to the FRI guard's
(:class:`lbrtrack.fri.guard.GuardLimits`), so the guard mostly passes the command unchanged;
``tau_sent`` shows where it did not.

Measurements: the session hands on only plausible samples (a refused one is replaced by the
last accepted one, :class:`lbrtrack.fri.guard.MeasurementCheck`). A re-anchor waits until the
session has *confirmed* the state (``confirm`` plausible samples in a row,
:attr:`lbrtrack.fri.client.RobotState.confirmed`; after a counter jump by samples after the
jump's); until then the last commands are held and the held samples are not remembered: a
re-anchor one period after a held sample takes its rates over that period.
At the re-anchor the controllers' slew limiters start from the guard's torque anchor (the last
command sent, moved towards a reported ``commandedTorque`` only as far as the measured torque
confirms), never from the report; the mean rates across the gap and the blend's starting
velocity are clamped to the joint's speed limit (and, when cycles were missed, to within
``acceleration * gap`` of the rate before the gap, :meth:`TrackingClient.gap_rate`) and the
measured torque's rate to the slew limit. A trajectory that already moves at its start, and
a live target first published while commanding (it held the anchor until then), is joined
from the arm's state by the jerk-limited
:class:`~lbrtrack.live.desired.JoinFollower`: no velocity step at the start.

Real-time path: no allocation beyond CPython floats, no I/O, never raises (an internal error
is counted, the last command repeated and the next cycle re-anchors).
"""

from __future__ import annotations

import math
import time
from collections import namedtuple
from collections.abc import Callable, Sequence
from dataclasses import replace

from lbrtrack.control.runtime import (
    DEFAULT_CONTROLLER_SETTINGS,
    FAULT_REF_NONFINITE,
    IIWA14_LIMITS,
    ControllerState,
    TrackingController,
    joint_pd_gains,
    make_controller,
)
from lbrtrack.control.runtime.watchdog import (
    DEFAULT_WATCHDOG,
    WatchdogConfig,
    WatchdogReason,
    WatchdogState,
    watch,
)
from lbrtrack.core import vocabulary
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.fri.client import LBRClient, RobotCommand, RobotState
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.fri.schema import ClientCommandMode, SessionState
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget, ReanchorBlend
from lbrtrack.model.params import JointParams
from lbrtrack.model.ripple import RippleModel
from lbrtrack.recording import LogBuffer
from lbrtrack.targets.status import target_code

__all__ = [
    "LOG_ARM",
    "LOG_EXTRA",
    "MAX_BRIDGE_S",
    "N_JOINTS",
    "A1Row",
    "PositionClient",
    "TrackingClient",
    "build_controllers",
    "guarded_limits",
    "held_row",
    "isfinite",
]


N_JOINTS = 7
#: Longest gap (s) across which the rate filters are primed with the mean rates over the gap
#: at a re-anchor; after longer ones they restart from rest.
MAX_BRIDGE_S = 0.25
_ACTIVE = SessionState.COMMANDING_ACTIVE
_TORQUE = ClientCommandMode.TORQUE
_POSITION = ClientCommandMode.POSITION
isfinite = math.isfinite

#: Extra log columns after ``t, tau_d, theta_m, tau_J`` (module doc; the shared vocabulary's
#: :data:`~lbrtrack.core.vocabulary.LOG_A1`, ``LOG_ARM`` and ``LOG_SENT``, one source with the
#: native core).
LOG_EXTRA = vocabulary.LOG_A1 + vocabulary.LOG_ARM + vocabulary.LOG_SENT
#: A2-A7's columns of :data:`LOG_EXTRA`: theta_m, tau_J, tau_d of each.
LOG_ARM = vocabulary.LOG_ARM
#: Column index (in the log row) of the first of :data:`LOG_ARM`.
_ARM = len(vocabulary.LOG_REQUIRED) + len(vocabulary.LOG_A1)
#: Column index (in the log row) of ``tau_sent``, A1's torque as sent after the guard.
SENT_COLUMN = _ARM + len(vocabulary.LOG_ARM)
#: A1's columns of one log row, named by the shared column table
#: (:data:`~lbrtrack.core.vocabulary.LOG_A1`, in its order).
A1Row = namedtuple("A1Row", vocabulary.LOG_A1)  # type: ignore[misc]


def held_row(
    st: RobotState, est: float, fault: int, status: str, active: float, t_local: float
) -> A1Row:
    """A1's columns of a cycle that commands nothing new: before commanding (idle) or while an
    unconfirmed measurement holds the last command. The desired position is the eq. 3 link
    estimate (no tracking error), no desired velocity, no blend offset, no A2-A7 fault.

    Parameters
    ----------
    st : RobotState
        The cycle's measurement (session state and connection quality).
    est : float
        A1's eq. 3 link estimate, rad.
    fault : int
        A1's latched fault bits (flag).
    status : str
        The desired motion's status (the ``target`` column's code).
    active : float
        1.0 in COMMANDING_ACTIVE, 0.0 before (flag).
    t_local : float
        The local clock, s.
    """
    return A1Row(
        theta_l_est=est,
        theta_l_des=est,
        omega_l_des=0.0,
        fault=float(fault),
        faults_other=0.0,
        state=float(st.session_state),
        quality=float(st.quality),
        active=active,
        target=float(target_code(status)),
        blend=0.0,
        t_local=t_local,
    )


_ZEROS = (0.0,) * N_JOINTS


def _clamp(x: float, limit: float) -> float:
    """``x`` within ``+-limit`` (a non-finite ``x`` becomes 0)."""
    if not isfinite(x):
        return 0.0
    return limit if x > limit else (-limit if x < -limit else x)


def _published(desired: object) -> bool:
    """False only for a live target nothing has been published to yet."""
    latest = getattr(desired, "latest", None)
    return latest is None or latest.segment[0] != -math.inf


def guarded_limits(guard: GuardLimits) -> tuple:
    """Per-joint controller limits (iiwa data sheet) tightened to the FRI guard's torque and
    torque-rate limits, so the guard never alters a controller's command."""
    rate = guard.max_torque_rate
    rates = rate if isinstance(rate, tuple) else (float(rate),) * N_JOINTS
    return tuple(
        replace(lim, torque=min(lim.torque, tmax), torque_rate=min(lim.torque_rate, r))
        for lim, tmax, r in zip(IIWA14_LIMITS, guard.max_torque, rates, strict=True)
    )


def build_controllers(
    name: str,
    params: Sequence[JointParams],
    guard: GuardLimits | None = None,
    *,
    ripple: RippleModel | None = None,
    ripple_compensation: str = "none",
    **kwargs: object,
) -> tuple[TrackingController, ...]:
    """``make_controller(name, params[i])`` for the seven joints (``kwargs``: fields of
    :class:`~lbrtrack.control.runtime.ControllerSettings`), limits from the guard; A1
    (``params[0]``) with the ripple model and compensation (the ripple is A1's, identified on
    it), A2-A7 uncompensated. The PD controllers (``pd``, ``pd-stiffness``) run the paper's
    gains on A1 and, unless ``pd_gains`` is given, the same gains carried over to each of
    A2-A7 by its motor inertia (:func:`lbrtrack.control.runtime.joint_pd_gains`: the A1
    gains drive the wrist unstable)."""
    if len(params) != N_JOINTS:
        raise ParameterError(f"need {N_JOINTS} joint parameter sets, got {len(params)}")
    limits = guarded_limits(guard or GuardLimits())
    base = DEFAULT_CONTROLLER_SETTINGS.updated(kwargs)
    a1 = replace(base, ripple=ripple, ripple_compensation=ripple_compensation)
    out = []
    for i, (p, lim) in enumerate(zip(params, limits, strict=True)):
        settings = replace(a1 if i == 0 else base, limits=lim)
        if i > 0 and "pd_gains" not in kwargs:
            settings = replace(settings, pd_gains=joint_pd_gains(p))
        out.append(make_controller(name, p, settings))
    return tuple(out)


class TrackingClient(LBRClient):
    """A1 follows ``desired``, A2-A7 hold; bumpless re-anchoring on resync (module doc).

    Args:
        controllers: seven controller descriptions (``controllers[0]`` drives A1).
        desired: :class:`AnchoredTrajectory` or :class:`LiveTarget` for A1.
        log_capacity: rows preallocated (beyond it rows are dropped and counted).
        blend: the re-anchoring blend (default :class:`ReanchorBlend`).
        clock: the local monotonic clock (``t_local`` column, live targets).
        watchdog: the saturation watchdog (:mod:`lbrtrack.control.runtime.watchdog`; default
            :data:`~lbrtrack.control.runtime.watchdog.DEFAULT_WATCHDOG`). Once it trips,
            :attr:`halted` names the reason and the session stops replying (the robot holds).
    """

    def __init__(
        self,
        controllers: Sequence[TrackingController],
        desired: AnchoredTrajectory | LiveTarget,
        *,
        log_capacity: int = 600_000,
        blend: ReanchorBlend | None = None,
        clock: Callable[[], float] = time.monotonic,
        watchdog: WatchdogConfig | None = None,
    ) -> None:
        if len(controllers) != N_JOINTS:
            raise ParameterError(f"TrackingClient: need {N_JOINTS} controllers")
        self.controllers = tuple(controllers)
        self.states = tuple(c.new_state() for c in self.controllers)
        self._setup(
            [1.0 / c.params.K for c in self.controllers], desired, log_capacity, blend, clock
        )
        if watchdog is not None:
            if not isinstance(watchdog, WatchdogConfig):
                raise ParameterError(
                    f"TrackingClient: 'watchdog' must be WatchdogConfig, got {watchdog!r}"
                )
            self.watchdog = watchdog

    def _setup(
        self,
        inv_K: Sequence[float],
        desired: AnchoredTrajectory | LiveTarget,
        log_capacity: int,
        blend: ReanchorBlend | None,
        clock: Callable[[], float],
    ) -> None:
        self.desired = desired
        self.watchdog = DEFAULT_WATCHDOG
        self.watch = WatchdogState()
        self.blend = blend or ReanchorBlend()
        self.clock = clock
        self.log = LogBuffer(log_capacity, extra=LOG_EXTRA)
        self._ref = Reference()
        self._holds = tuple(Reference() for _ in range(N_JOINTS))
        self._inv_K = tuple(inv_K)
        self._need_anchor = True
        self._last_t = -1.0
        self._last_q = [0.0] * N_JOINTS
        self._prev_t = -1.0
        self._prev_q = [0.0] * N_JOINTS
        self._last_tau_J = [0.0] * N_JOINTS
        # the last sample held unconfirmed (not remembered) and the span the re-anchor's
        # rates are taken over when it comes one period after it (else 0)
        self._held_t = -1.0
        self._held_q = [0.0] * N_JOINTS
        self._held_tau_J = [0.0] * N_JOINTS
        self._held_span = 0.0
        self._last_error = 0.0
        self._tau_sent = 0.0
        self._row_open = False
        self._awaiting_target = False
        self._prev_pos = 0.0
        self._prev_vel = 0.0
        self._prev_acc = 0.0
        self.anchors = 0
        self.active_cycles = 0
        self.errors = 0
        self.t_active: float | None = None
        self.last_error_repr = ""
        # live snapshot for the status line (plain floats, written once per cycle)
        self.t = 0.0
        self.theta_l_est = 0.0
        self.theta_l_des = 0.0
        self.tau_d = 0.0
        self.state = 0
        self.quality = 0
        self.fault = 0
        self.target_status = desired.status

    # --- hooks ---------------------------------------------------------------------------
    def resync(self, state: RobotState) -> None:
        """Session start, gap, entry into COMMANDING_*: re-anchor at the next active cycle."""
        self._need_anchor = True

    def on_state_change(self, old: SessionState, new: SessionState, state: RobotState) -> None:
        if new == _ACTIVE:
            self._need_anchor = True

    def monitor(self, state: RobotState, command: RobotCommand) -> None:
        self._record_idle(state)

    def wait_for_command(self, state: RobotState, command: RobotCommand) -> None:
        self._record_idle(state)

    def command(self, state: RobotState, command: RobotCommand) -> None:
        if state.client_command_mode != _TORQUE:
            self._record_idle(state)
            return
        tau = command.joint_torque
        try:
            self._command(state, tau)
        except Exception as exc:  # the loop must never raise: repeat, re-anchor next cycle
            self.errors += 1
            self.last_error_repr = repr(exc)
            self._need_anchor = True
            for i in range(N_JOINTS):
                tau[i] = self.states[i].tau_d

    def sent(self, state: RobotState, command: RobotCommand) -> None:
        """The command as it went out (after the guard), on every cycle that replies: A1's
        torque into the log's ``tau_sent``; in COMMANDING_ACTIVE in torque mode each controller
        then learns the torque that went out (anti-windup) and the watchdog judges the cycle
        (saturation, A1's tracking error, faults)."""
        torque = state.client_command_mode == _TORQUE
        x = command.joint_torque[0] if torque else 0.0
        self._tau_sent = x
        if self._row_open:
            self._row_open = False
            self.log.amend(SENT_COLUMN, x)
        if not torque or state.session_state != _ACTIVE:
            return
        tau = command.joint_torque
        ctrls = self.controllers
        states = self.states
        saturated = 0  # bit i: joint i's command was limited (each joint's own run)
        fault = 0
        for i in range(N_JOINTS):
            s = states[i]
            ctrls[i].sent(s, tau[i])
            if s.saturated:
                saturated |= 1 << i
            fault |= s.fault
        watch(self.watchdog, self.watch, state.t, saturated, self._last_error, fault)

    @property
    def halted(self) -> str | None:
        """The watchdog's reason once it tripped (the session stops replying), else None."""
        r = self.watch.reason
        return WatchdogReason(r).label if r else None

    def halted_reason(self) -> str | None:
        """:attr:`halted` as a call (the session loop's check after each cycle)."""
        return self.halted

    def watchdog_summary(self) -> dict[str, object]:
        """The watchdog's counters (:meth:`WatchdogState.summary`)."""
        return self.watch.summary()

    # --- the cycle -----------------------------------------------------------------------
    def _anchor(self, st: RobotState) -> None:
        t = st.t
        q = st.theta_m
        tj = st.tau_J
        anchor = st.torque_anchor
        inv_K = self._inv_K
        span = t - self._last_t
        dt = st.send_period_s
        bridge = self._last_t >= 0.0 and 0.0 < span <= MAX_BRIDGE_S
        # after samples held unconfirmed (a counter jump is confirmed only by the samples
        # after it) the rates come from the last held sample and the confirmed one, so that
        # neither the jump's sample (possibly a stale copy) nor its robot time enters them
        hs = t - self._held_t if self._held_t >= 0.0 else 0.0
        self._held_span = hs if 0.0 < hs <= 1.5 * dt else 0.0
        ctrls = self.controllers
        for i in range(N_JOINTS):
            s = self.states[i]
            s.reset()
            lim = ctrls[i].limits if ctrls else None
            x = anchor[i] if anchor is not None else 0.0
            m = lim.torque if lim is not None else math.inf
            s.tau_d = m if x > m else (-m if x < -m else x)  # the guard's anchor, clamped
            if bridge:  # prime the rate filters with the mean rates across the gap
                omega = self.gap_rate(i, q[i], span, dt)
                if self._held_span > 0.0:
                    rate = (tj[i] - self._held_tau_J[i]) / self._held_span
                else:
                    rate = (tj[i] - self._last_tau_J[i]) / span
                rate = _clamp(rate, lim.torque_rate if lim else math.inf)
                s.primed = True
                s.omega_m = omega
                s.tau_J_dot = rate
                # the previous samples one period back on those rates, so that the first
                # backward difference continues them
                s.theta_m_prev = q[i] - omega * dt
                s.tau_J_prev = tj[i] - rate * dt
            self._holds[i].set(q[i] - tj[i] * inv_K[i])
        theta_l = q[0] - tj[0] * inv_K[0]
        # across a short gap in COMMANDING_ACTIVE keep the tracking error the controller was
        # correcting (its Cp term continues; a step of Cp * error otherwise), else none
        carried = self._last_error if bridge else 0.0
        # the arm's link velocity: the mean rate across a short gap (within the joint's speed
        # limit), else at rest
        omega_l = self.gap_rate(0, q[0], span, dt) if bridge else 0.0
        desired = self.desired
        started = desired.started
        if not started:
            desired.anchor(t, theta_l)
        ref = self._ref
        desired.sample(t, ref)
        if desired.relative and not started:  # the start: where the trajectory starts
            carried = 0.0
            theta_l = ref.pos
        blend = self.blend
        join = not started or (blend.active and blend.joining)  # a start, or during one
        # the arm's acceleration: across a short gap in commanding the desired motion's (it
        # was following it); at the start from the monitoring cycles (a "gap" of one period,
        # bridged for the rates) the arm is held by the robot: at rest, not at the target's
        blend.start(
            t,
            theta_l + carried - ref.pos,
            omega_l - ref.vel,
            0.0 if bridge and started else -ref.acc,
            join,
            self._join_limits(),
        )
        self._awaiting_target = not _published(desired)
        if self.t_active is None:
            self.t_active = t
        self.anchors += 1
        self._need_anchor = False

    def gap_rate(self, i: int, q: float, span: float, dt: float) -> float:
        """Joint ``i``'s velocity across a short gap ending at the measured position ``q``
        (rad) ``span`` s after the last sample, rad/s: the mean rate across the gap, within
        the speed limit; when cycles were missed (``span`` above the send period ``dt``, s)
        also within ``limits.acceleration * span`` of the rate over the period before the gap
        (no arm changes its speed faster: a stale sample at the gap's end, e.g. a forged copy
        of the last one, would otherwise read as the arm stopping at once)."""
        lim = self.controllers[i].limits if self.controllers else None
        if self._held_span > 0.0:  # the rate over the last period (see _anchor)
            omega = (q - self._held_q[i]) / self._held_span
        else:
            omega = (q - self._last_q[i]) / span
        period = self._last_t - self._prev_t
        if lim is not None and span > 1.5 * dt and self._prev_t >= 0.0 and period > 0.0:
            before = (self._last_q[i] - self._prev_q[i]) / period
            dv = lim.acceleration * span
            lo = before - dv
            hi = before + dv
            omega = hi if omega > hi else (lo if omega < lo else omega)
        return _clamp(omega, lim.velocity if lim is not None else math.inf)

    def _remember(self, st: RobotState) -> None:
        self._held_t = -1.0
        self._held_span = 0.0
        self._prev_t = self._last_t
        self._prev_q[:] = self._last_q
        self._last_t = st.t
        self._last_q[:] = st.theta_m
        self._last_tau_J[:] = st.tau_J

    def _hold_sample(self, st: RobotState) -> None:
        """Keep the unconfirmed sample ``st`` as the last held one (not in the rate history)."""
        self._held_t = st.t
        self._held_q[:] = st.theta_m
        self._held_tau_J[:] = st.tau_J

    def _opened_row(self) -> None:
        """The row just recorded gets the last torque sent until :meth:`sent` amends it."""
        self.log.amend(SENT_COLUMN, self._tau_sent)
        self._row_open = True

    def _hold_unconfirmed(self, st: RobotState, tau: list[float]) -> None:
        """A re-anchor is due but the measured state is not confirmed yet: hold the last
        commands (each controller's last output) and log the cycle. The sample is not
        remembered, only kept as the last held one (the re-anchor's rates, :meth:`_anchor`)."""
        for i in range(N_JOINTS):
            tau[i] = self.states[i].tau_d
        self._hold_sample(st)
        est = st.theta_m[0] - st.tau_J[0] * self._inv_K[0]
        status = self.desired.status
        fault = self.states[0].fault
        self._snapshot(st, tau[0], est, est, fault, status)
        self._record_arm(st.theta_m, st.tau_J, tau)
        row = held_row(st, est, fault, status, 1.0, self.clock())
        self.log.record(st.t, tau[0], st.theta_m[0], st.tau_J[0], *row)
        self._opened_row()

    def _join_target(self, t: float, ref: Reference) -> None:
        """A live target published for the first time since the anchor: blend from the
        desired motion of the last cycle onto it (no step in position or velocity)."""
        if self._awaiting_target and _published(self.desired):
            self._awaiting_target = False
            self.blend.start(
                t,
                self._prev_pos - ref.pos,
                self._prev_vel - ref.vel,
                self._prev_acc - ref.acc,
                True,
                self._join_limits(),
            )

    def _join_limits(self) -> tuple[float, float, float]:
        """A1's speed, acceleration and jerk limits (rad/s, rad/s^2, rad/s^3) for the join
        follower (unbounded without controllers)."""
        lim = self.controllers[0].limits if self.controllers else None
        if lim is None:
            return (math.inf, math.inf, math.inf)
        return (lim.velocity, lim.acceleration, lim.jerk)

    def _command(self, st: RobotState, tau: list[float]) -> None:
        if self._need_anchor:
            if not st.confirmed:
                self._hold_unconfirmed(st, tau)
                return
            self._anchor(st)
        self._remember(st)
        t = st.t
        q = st.theta_m
        tj = st.tau_J
        ref = self._ref
        desired = self.desired
        desired.sample(t, ref)
        self._join_target(t, ref)
        base = ref.pos
        self.blend.apply(t, ref)
        self._prev_pos, self._prev_vel, self._prev_acc = ref.pos, ref.vel, ref.acc
        ctrls = self.controllers
        states = self.states
        holds = self._holds
        u = t - self.t_active  # type: ignore[operator]
        s0 = states[0]
        tau[0] = ctrls[0].step(s0, u, q[0], tj[0], ref)
        other = 0
        for i in range(1, N_JOINTS):
            s = states[i]
            tau[i] = ctrls[i].step(s, u, q[i], tj[i], holds[i])
            other |= s.fault
        self.active_cycles += 1
        status = desired.status
        offset = ref.pos - base
        des = s0.hold.pos if s0.fault else ref.pos
        self._last_error = des - s0.theta_l_est
        self._snapshot(st, tau[0], s0.theta_l_est, des, s0.fault, status)
        self._record_arm(q, tj, tau)
        self.log.record(
            t,
            tau[0],
            q[0],
            tj[0],
            s0.theta_l_est,
            des,
            0.0 if s0.fault else ref.vel,
            float(s0.fault),
            float(other),
            float(st.session_state),
            float(st.quality),
            1.0,
            float(target_code(status)),
            offset if offset == offset else 0.0,
            self.clock(),
        )
        self._opened_row()

    def _record_idle(self, st: RobotState) -> None:
        self._remember(st)
        self._last_error = 0.0
        q0 = st.theta_m[0]
        tj0 = st.tau_J[0]
        est = q0 - tj0 * self._inv_K[0]
        status = self.desired.status
        fault = self.states[0].fault
        self._snapshot(st, 0.0, est, est, fault, status)
        self._record_arm(st.theta_m, st.tau_J, _ZEROS)
        self.log.record(st.t, 0.0, q0, tj0, *held_row(st, est, fault, status, 0.0, self.clock()))
        self._opened_row()

    def _record_arm(self, q: Sequence[float], tj: Sequence[float], tau: Sequence[float]) -> None:
        """A2-A7's columns of the row :meth:`LogBuffer.record` stores next (no allocation)."""
        log = self.log
        log.fill(_ARM, q, 1)
        log.fill(_ARM + 6, tj, 1)
        log.fill(_ARM + 12, tau, 1)

    def _snapshot(
        self, st: RobotState, tau: float, est: float, des: float, fault: int, status: str
    ) -> None:
        self.t = st.t
        self.tau_d = tau
        self.theta_l_est = est
        self.theta_l_des = des
        self.state = st.session_state
        self.quality = st.quality
        self.fault = fault
        self.target_status = status

    # --- after the run -------------------------------------------------------------------
    @property
    def faults(self) -> list[int]:
        """Each joint's latched fault bits (0 = none)."""
        return [s.fault for s in self.states]

    @property
    def elapsed(self) -> float:
        """Robot time since the first COMMANDING_ACTIVE cycle, s (0 before)."""
        return 0.0 if self.t_active is None else self.t - self.t_active


class PositionClient(TrackingClient):
    """The built-in position mode through FRI (the paper's baseline, Fig. 2 and Sec. V).

    In COMMANDING_ACTIVE with the robot in position mode, A1's commanded joint position is the
    desired link position (as a user of FRI's position mode would send it; the robot's
    interpolator and stiff motor loop do the rest), A2-A7 keep the robot's interpolated
    position (their hold). Anchoring as :class:`TrackingClient`, at the robot's interpolated
    (commanded) position so that the command never steps; a non-finite desired position holds
    the last command and latches ``FAULT_REF_NONFINITE``. The log is the same (``tau_d`` is 0:
    nothing is commanded in torque).

    Args:
        params: seven joints' parameters (only ``K``, for the eq. 3 estimate).
        desired, log_capacity, blend, clock: as :class:`TrackingClient`.
    """

    def __init__(
        self,
        params: Sequence[JointParams],
        desired: AnchoredTrajectory | LiveTarget,
        *,
        log_capacity: int = 600_000,
        blend: ReanchorBlend | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if len(params) != N_JOINTS:
            raise ParameterError(f"PositionClient: need {N_JOINTS} joint parameter sets")
        self.controllers = ()
        self.states = tuple(ControllerState() for _ in range(N_JOINTS))
        self._setup([1.0 / p.K for p in params], desired, log_capacity, blend, clock)
        self._q_last = 0.0
        # a command went out in this COMMANDING_ACTIVE period: a re-anchor after a gap within
        # it starts from that command (what the robot holds), not from the motion's base
        self._continuing = False

    def on_state_change(self, old: SessionState, new: SessionState, state: RobotState) -> None:
        super().on_state_change(old, new, state)
        self._continuing = False  # a new commanding period (or none): anchor at the base

    def command(self, state: RobotState, command: RobotCommand) -> None:
        if state.client_command_mode != _POSITION:
            self._record_idle(state)
            return
        try:
            self._command_position(state, command.joint_position)
        except Exception as exc:  # never raise: the pre-filled hold command is sent
            self.errors += 1
            self.last_error_repr = repr(exc)
            self._need_anchor = True

    def _command_position(self, st: RobotState, q_cmd: list[float]) -> None:
        t = st.t
        desired = self.desired
        ref = self._ref
        if self._need_anchor:
            ipo = st.ipo_joint_position
            if self._continuing:
                anchor = self._q_last
            else:
                anchor = ipo[0] if ipo is not None else st.theta_m[0]
            if desired.relative and not desired.started:
                desired.anchor(t, anchor)
                self.blend.active = False
            else:
                if not desired.started:
                    desired.anchor(t, anchor)
                desired.sample(t, ref)
                self.blend.start(t, anchor - ref.pos, -ref.vel, -ref.acc)  # from rest
            self._q_last = anchor
            if self.t_active is None:
                self.t_active = t
            self.anchors += 1
            self._need_anchor = False
        self._remember(st)
        desired.sample(t, ref)
        base = ref.pos
        self.blend.apply(t, ref)
        s0 = self.states[0]
        pos = ref.pos
        if not (isfinite(pos) and isfinite(ref.vel)):
            s0.fault |= FAULT_REF_NONFINITE
        if s0.fault:  # latched: hold the last command
            pos = self._q_last
            vel = 0.0
        else:
            vel = ref.vel
        q_cmd[0] = pos
        self._q_last = pos
        self._continuing = True
        self.active_cycles += 1
        est = st.theta_m[0] - st.tau_J[0] * self._inv_K[0]
        self._last_error = pos - est
        status = desired.status
        offset = pos - base
        self._snapshot(st, 0.0, est, pos, s0.fault, status)
        self._record_arm(st.theta_m, st.tau_J, _ZEROS)
        self.log.record(
            t,
            0.0,
            st.theta_m[0],
            st.tau_J[0],
            est,
            pos,
            vel,
            float(s0.fault),
            0.0,
            float(st.session_state),
            float(st.quality),
            1.0,
            float(target_code(status)),
            offset if isfinite(offset) else 0.0,
            self.clock(),
        )
        self._opened_row()
