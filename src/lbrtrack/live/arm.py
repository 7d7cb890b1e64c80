"""The whole arm tracks: seven joints follow their own desired motion (the Python reference of
the native core's :class:`~lbrtrack.live.native_loop.NativeArmTrackingSession`).

:class:`ArmTrackingClient` is :class:`~lbrtrack.live.client.TrackingClient` with a desired
motion per joint (seven :class:`~lbrtrack.live.desired.LiveTarget` or
:class:`~lbrtrack.live.desired.AnchoredTrajectory`), each with its own
:class:`~lbrtrack.live.desired.ReanchorBlend`: at every re-anchor each joint's desired motion is
moved onto its measured link estimate ``theta_l,i = theta_m,i - tau_J,i / K_i`` (eq. 3) and the
offset decays, exactly as A1's does on the A1-only path. :class:`ArmPositionClient` streams the
same seven targets to the built-in position mode.

The log has the A1-only client's columns (:data:`~lbrtrack.live.client.LOG_EXTRA`, A1 in the
single-joint columns) plus :data:`ARM_LOG_EXTRA`: ``theta_l_est_i`` and ``theta_l_des_i`` for
A2..A7 (rad), so the flange's position can be computed from the estimates and the targets of
every joint after the run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

from lbrtrack.control.runtime import FAULT_REF_NONFINITE, TrackingController
from lbrtrack.control.runtime.schedule import ArmGainSchedule, LiveSchedule
from lbrtrack.core.reference import Reference
from lbrtrack.core.vocabulary import LOG_ARM_EXTRA
from lbrtrack.errors import ParameterError
from lbrtrack.fri.client import RobotCommand, RobotState
from lbrtrack.fri.schema import ClientCommandMode
from lbrtrack.live.client import (
    LOG_EXTRA,
    MAX_BRIDGE_S,
    N_JOINTS,
    PositionClient,
    TrackingClient,
    held_row,
)
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget, ReanchorBlend
from lbrtrack.model.params import JointParams
from lbrtrack.recording import LogBuffer
from lbrtrack.targets.status import target_code

__all__ = ["ARM_LOG_EXTRA", "ArmPositionClient", "ArmTrackingClient"]

#: Extra log columns of the arm clients after :data:`~lbrtrack.live.client.LOG_EXTRA`.
ARM_LOG_EXTRA = LOG_ARM_EXTRA

Desired = AnchoredTrajectory | LiveTarget
_TORQUE = ClientCommandMode.TORQUE
_ZEROS = (0.0,) * N_JOINTS


def _check_desired(desired: Sequence[Desired]) -> tuple[Desired, ...]:
    if len(desired) != N_JOINTS:
        raise ParameterError(f"arm client: need {N_JOINTS} desired motions, got {len(desired)}")
    return tuple(desired)


class _ArmMixin:
    """What both arm clients share: seven desired motions, seven blends, the wider log."""

    desired_all: tuple[Desired, ...]
    blends: tuple[ReanchorBlend, ...]
    refs: tuple[Reference, ...]

    def _arm_setup(self, desired: Sequence[Desired], blend: ReanchorBlend | None) -> None:
        self.desired_all = _check_desired(desired)
        b = blend or ReanchorBlend()
        self.blends = tuple(
            ReanchorBlend(b.min_time, b.max_velocity, b.max_acceleration, b.start_acceleration)
            for _ in range(N_JOINTS)
        )
        self.refs = tuple(Reference() for _ in range(N_JOINTS))
        self._des = [0.0] * N_JOINTS
        self._est = [0.0] * N_JOINTS

    def _anchor_all(self, t: float, anchors: Sequence[float], velocities: Sequence[float]) -> None:
        for i in range(N_JOINTS):
            d = self.desired_all[i]
            blend = self.blends[i]
            if d.relative and not d.started:
                d.anchor(t, anchors[i])
                blend.active = False
                continue
            if not d.started:
                d.anchor(t, anchors[i])
            ref = self.refs[i]
            d.sample(t, ref)
            blend.start(t, anchors[i] - ref.pos, velocities[i] - ref.vel, -ref.acc)

    def _sample_all(self, t: float) -> None:
        for i in range(N_JOINTS):
            ref = self.refs[i]
            self.desired_all[i].sample(t, ref)
            self.blends[i].apply(t, ref)

    def _record_row(
        self,
        measured: RobotState,
        tau: Sequence[float],
        t: float,
        tau0: float,
        q0: float,
        tj0: float,
        *a1: float,
    ) -> None:
        """One log row: A1's columns, A2-A7's measured ``theta_m``, ``tau_J`` and commanded
        ``tau_d`` (:data:`~lbrtrack.live.client.LOG_ARM`), ``tau_sent`` (the last sent until
        the session reports this cycle's), then :data:`ARM_LOG_EXTRA`."""
        est, des = self._est, self._des
        q, tj = measured.theta_m, measured.tau_J
        self.log.record(
            t, tau0, q0, tj0, *a1, *q[1:], *tj[1:], *tau[1:], self._tau_sent, *est[1:], *des[1:]
        )  # fmt: skip
        self._row_open = True


class ArmTrackingClient(_ArmMixin, TrackingClient):
    """Seven joints follow seven desired motions with tracking controllers (module doc).

    Gravity: in FRI torque mode the robot adds its own gravity compensation to the command,
    but the measured ``tau_J`` still carries the links' weight, which the FSF torque feedback
    (``Ct``) would fight. With ``gravity`` (``q -> g(q)``, N m, e.g.
    :meth:`lbrtrack.model.rigid.ArmDynamics.gravity` with the configured load) the controllers
    see the gravity-free joint: ``tau_J' = tau_J - g(theta_l)`` and
    ``theta_m' = theta_m - g(theta_l) / K``, at the eq. 3 link estimate ``theta_l``, which this
    view leaves unchanged (``theta_m' - tau_J'/K = theta_m - tau_J/K``). The log keeps the
    measured values.

    Args:
        controllers: seven controller descriptions.
        desired: seven desired motions (A1 first).
        gravity: the gravity torques of the link positions, or None (no gravity view).
        schedule: gain scheduling on M(q) during the run
            (:class:`~lbrtrack.control.runtime.schedule.ArmGainSchedule`), or None (the
            controllers' gains stay as built). Every commanding cycle, before the controllers
            step, the scheduled joints' gains and ``Jl`` are set from ``mass_diagonal`` at the
            eq. 3 link estimates of the measurement (``live_schedule``) in those joints' run
            states; the descriptions stay as built.
        mass_diagonal: ``theta_l (7, rad) -> M_ii`` (kg m^2), e.g. the diagonal of
            :meth:`lbrtrack.model.rigid.ArmDynamics.mass_matrix` with the load data; needed
            with ``schedule``.
        log_capacity, blend, clock: as :class:`~lbrtrack.live.client.TrackingClient`.
    """

    def __init__(
        self,
        controllers: Sequence[TrackingController],
        desired: Sequence[Desired],
        *,
        gravity: Callable[[list[float]], Sequence[float]] | None = None,
        schedule: ArmGainSchedule | None = None,
        mass_diagonal: Callable[[list[float]], Sequence[float]] | None = None,
        log_capacity: int = 600_000,
        blend: ReanchorBlend | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._arm_setup(desired, blend)
        self.live_schedule: LiveSchedule | None = None
        if schedule is not None:
            if mass_diagonal is None:
                raise ParameterError("arm client: a gain schedule needs mass_diagonal")
            self.live_schedule = LiveSchedule(schedule, controllers, mass_diagonal)
        super().__init__(
            controllers, self.desired_all[0], log_capacity=log_capacity, blend=blend, clock=clock
        )
        self.log = LogBuffer(log_capacity, extra=LOG_EXTRA + ARM_LOG_EXTRA)
        self.gravity = gravity
        self._view = RobotState()
        self._raw: RobotState = self._view
        self._q_l = [0.0] * N_JOINTS

    def command(self, state: RobotState, command: RobotCommand) -> None:
        self._raw = state
        if self.gravity is None or state.client_command_mode != _TORQUE:
            TrackingClient.command(self, state, command)
            return
        v = self._view
        inv_K = self._inv_K
        q, tj, q_l = state.theta_m, state.tau_J, self._q_l
        for i in range(N_JOINTS):
            q_l[i] = q[i] - tj[i] * inv_K[i]
        try:
            g = self.gravity(q_l)
        except Exception as exc:  # never raise: repeat the last command, re-anchor
            self.errors += 1
            self.last_error_repr = repr(exc)
            self._need_anchor = True
            for i in range(N_JOINTS):
                command.joint_torque[i] = self.states[i].tau_d
            return
        for i in range(N_JOINTS):
            v.theta_m[i] = q[i] - g[i] * inv_K[i]
            v.tau_J[i] = tj[i] - g[i]
        v.t = state.t
        v.session_state = state.session_state
        v.quality = state.quality
        v.send_period_s = state.send_period_s
        v.client_command_mode = state.client_command_mode
        v.commanded_torque = state.commanded_torque
        v.ipo_joint_position = state.ipo_joint_position
        v.torque_anchor = state.torque_anchor
        v.confirmed = state.confirmed
        v.measurement_held = state.measurement_held
        TrackingClient.command(self, v, command)

    def _anchor(self, st: RobotState) -> None:
        q, tj = st.theta_m, st.tau_J
        span = st.t - self._last_t
        bridge = self._last_t >= 0.0 and 0.0 < span <= MAX_BRIDGE_S
        super()._anchor(st)  # controller states, rate filters, holds, A1's blend
        anchors = [q[i] - tj[i] * self._inv_K[i] for i in range(N_JOINTS)]
        velocities = [
            self.gap_rate(i, q[i], span, st.send_period_s) if bridge else 0.0
            for i in range(N_JOINTS)
        ]
        self._anchor_all(st.t, anchors, velocities)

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
        self._sample_all(t)
        live = self.live_schedule
        if live is not None:  # the gains of this pose, before the controllers step
            raw = self._raw
            live.apply(raw.theta_m, raw.tau_J, self._inv_K, self.states)
        u = t - self.t_active  # type: ignore[operator]
        ctrls, states, refs = self.controllers, self.states, self.refs
        des, est = self._des, self._est
        other = 0
        for i in range(N_JOINTS):
            s = states[i]
            tau[i] = ctrls[i].step(s, u, q[i], tj[i], refs[i])
            des[i] = s.hold.pos if s.fault else refs[i].pos
            est[i] = s.theta_l_est
            if i:
                other |= s.fault
        self.active_cycles += 1
        s0 = states[0]
        status = self.desired_all[0].status
        self._last_error = des[0] - s0.theta_l_est
        self._snapshot(st, tau[0], s0.theta_l_est, des[0], s0.fault, status)
        raw = self._raw
        self._record_row(
            raw,
            tau,
            t,
            tau[0],
            raw.theta_m[0],
            raw.tau_J[0],
            s0.theta_l_est,
            des[0],
            0.0 if s0.fault else refs[0].vel,
            float(s0.fault),
            float(other),
            float(st.session_state),
            float(st.quality),
            1.0,
            float(target_code(status)),
            0.0,
            self.clock(),
        )

    def _hold_unconfirmed(self, st: RobotState, tau: list[float]) -> None:
        """As :meth:`TrackingClient._hold_unconfirmed`, in the arm's log (the joints' last
        estimates and targets kept)."""
        for i in range(N_JOINTS):
            tau[i] = self.states[i].tau_d
        self._hold_sample(st)
        raw = self._raw
        est = st.theta_m[0] - st.tau_J[0] * self._inv_K[0]
        status = self.desired_all[0].status
        fault = self.states[0].fault
        self._snapshot(st, tau[0], est, est, fault, status)
        row = held_row(st, est, fault, status, 1.0, self.clock())
        self._record_row(raw, tau, st.t, tau[0], raw.theta_m[0], raw.tau_J[0], *row)

    def _record_idle(self, st: RobotState) -> None:
        self._remember(st)
        gravity = getattr(self, "gravity", None)
        if gravity is not None:
            # remember the gravity-free view, as the commanding cycles do (rate priming)
            q, tj, inv_K = st.theta_m, st.tau_J, self._inv_K
            q_l = [q[i] - tj[i] * inv_K[i] for i in range(N_JOINTS)]
            try:
                g = gravity(q_l)
                for i in range(N_JOINTS):
                    self._last_q[i] = q[i] - g[i] * inv_K[i]
                    self._last_tau_J[i] = tj[i] - g[i]
            except Exception as exc:  # never raise; the next anchor starts the filters at rest
                self.errors += 1
                self.last_error_repr = repr(exc)
                self._last_t = -1.0
        self._last_error = 0.0
        for i in range(N_JOINTS):
            self._est[i] = self._des[i] = st.theta_m[i] - st.tau_J[i] * self._inv_K[i]
        est = self._est[0]
        status = self.desired_all[0].status
        fault = self.states[0].fault
        self._snapshot(st, 0.0, est, est, fault, status)
        row = held_row(st, est, fault, status, 0.0, self.clock())
        self._record_row(st, _ZEROS, st.t, 0.0, st.theta_m[0], st.tau_J[0], *row)

    @property
    def link_estimates(self) -> list[float]:
        """The last cycle's eq. 3 link estimates of the seven joints, rad."""
        return list(self._est)


class ArmPositionClient(_ArmMixin, PositionClient):
    """The built-in position mode streaming seven joint targets (the baseline of the arm).

    Anchoring at the robot's interpolated position per joint, as
    :class:`~lbrtrack.live.client.PositionClient` does for A1; a non-finite target on any
    joint holds every joint's last command and latches ``FAULT_REF_NONFINITE``.
    """

    def __init__(
        self,
        params: Sequence[JointParams],
        desired: Sequence[Desired],
        *,
        log_capacity: int = 600_000,
        blend: ReanchorBlend | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._arm_setup(desired, blend)
        super().__init__(
            params, self.desired_all[0], log_capacity=log_capacity, blend=blend, clock=clock
        )
        self.log = LogBuffer(log_capacity, extra=LOG_EXTRA + ARM_LOG_EXTRA)
        self._q_cmd = [0.0] * N_JOINTS

    def _command_position(self, st: RobotState, q_cmd: list[float]) -> None:
        t = st.t
        if self._need_anchor:
            ipo = st.ipo_joint_position
            if self._continuing:  # a gap within commanding: from the commands the robot holds
                anchors = list(self._q_cmd)
            else:
                anchors = [ipo[i] if ipo is not None else st.theta_m[i] for i in range(N_JOINTS)]
            self._anchor_all(t, anchors, [0.0] * N_JOINTS)
            self._q_cmd[:] = anchors
            if self.t_active is None:
                self.t_active = t
            self.anchors += 1
            self._need_anchor = False
        self._remember(st)
        self._sample_all(t)
        s0 = self.states[0]
        refs = self.refs
        if not all(math.isfinite(r.pos) and math.isfinite(r.vel) for r in refs):
            s0.fault |= FAULT_REF_NONFINITE
        for i in range(N_JOINTS):
            if not s0.fault:
                self._q_cmd[i] = refs[i].pos
            q_cmd[i] = self._q_cmd[i]
            self._des[i] = self._q_cmd[i]
            self._est[i] = st.theta_m[i] - st.tau_J[i] * self._inv_K[i]
        self._continuing = True
        self.active_cycles += 1
        est = self._est[0]
        pos = self._q_cmd[0]
        self._last_error = pos - est
        status = self.desired_all[0].status
        self._snapshot(st, 0.0, est, pos, s0.fault, status)
        self._record_row(
            st,
            _ZEROS,
            t,
            0.0,
            st.theta_m[0],
            st.tau_J[0],
            est,
            pos,
            0.0 if s0.fault else refs[0].vel,
            float(s0.fault),
            0.0,
            float(st.session_state),
            float(st.quality),
            1.0,
            float(target_code(status)),
            0.0,
            self.clock(),
        )

    _record_idle = ArmTrackingClient._record_idle

    @property
    def link_estimates(self) -> list[float]:
        """The last cycle's eq. 3 link estimates of the seven joints, rad."""
        return list(self._est)
