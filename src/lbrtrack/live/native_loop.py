"""A live tracking session on the native core: the configured loop thread and its Python view.

:class:`NativeTrackingSession` is the native counterpart of an :class:`~lbrtrack.fri.client.
FriSession` with a :class:`~lbrtrack.live.client.TrackingClient` (or ``PositionClient``)
behind its hooks. Python builds it from the same descriptions, starts the loop thread, then
only reads the loop's snapshot, publishes live targets into the lock-free slot and drains the
log ring; statistics are read once the loop has ended. What crosses the boundary per cycle:
nothing (the loop writes atomics and ring rows; Python reads them when it likes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from lbrtrack.control.runtime import describe_fault
from lbrtrack.control.runtime.controller import TrackingController
from lbrtrack.control.runtime.watchdog import (
    DEFAULT_WATCHDOG,
    WatchdogConfig,
    WatchdogReason,
    joint_label,
)
from lbrtrack.core.vocabulary import (
    LOG_A1,
    LOG_ARM,
    LOG_REQUIRED,
    LOG_SENT,
    CycleMode,
    EndReason,
)
from lbrtrack.errors import ParameterError
from lbrtrack.fri.client import ClientConfig, implausible_reason
from lbrtrack.fri.stats import SessionStats
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget, ReanchorBlend
from lbrtrack.model.params import JointParams
from lbrtrack.native import core
from lbrtrack.native.build import controller_config, session_config
from lbrtrack.targets.handoff import PUBLISHER_LATE, LatestTarget
from lbrtrack.targets.status import TARGET_CODES, target_code
from lbrtrack.trajectories.sampled import SampledTrajectory

__all__ = [
    "NativeArmPositionSession",
    "NativeArmTrackingSession",
    "NativeExcitationSession",
    "NativeLatestTarget",
    "NativeTrackingSession",
    "stats_from_core",
]

#: Columns of the native log ring (the Python client's log columns).
LOG_NAMES = LOG_REQUIRED + LOG_A1 + LOG_ARM + LOG_SENT
#: Extra robot time tabulated past a trajectory's run (s), so the table never runs out.
TABLE_MARGIN_S = 2.0
_TARGET_LABELS = {code: name for name, code in reversed(list(TARGET_CODES.items()))}
_END_REASONS = {int(reason): reason.label for reason in EndReason}


def _snapshot_field(key: str, cast: type, doc: str) -> property:
    """A read-only attribute that reads ``key`` of the loop's snapshot."""
    return property(lambda self: cast(self._s.snapshot()[key]), doc=doc)


class NativeLatestTarget(LatestTarget):
    """A :class:`LatestTarget` whose publications also reach the native loop's slot."""

    __slots__ = ("_joint", "_session")

    def __init__(self, theta0: float = math.nan, max_age: float = 0.05) -> None:
        super().__init__(theta0, max_age)
        self._session: Any = None
        self._joint = 0

    def bind(self, session: Any, joint: int = 0) -> None:
        """Forward every later publication to ``session`` (a core ``Session``): A1's slot, or
        joint ``joint``'s (0-based) when the whole arm tracks."""
        self._session = session
        self._joint = int(joint)
        t0, th, om, al, je, status = self.segment
        if t0 != -math.inf:
            self._forward(t0, th, om, al, je, status)

    def _forward(self, t0: float, th: float, om: float, al: float, je: float, status: str) -> None:
        s = self._session
        if self._joint:
            s.publish_arm_target(self._joint, t0, th, om, al, je, target_code(status))
        else:
            s.publish_target(t0, th, om, al, je, target_code(status))

    def publish(self, segment: tuple) -> None:
        super().publish(segment)
        if self._session is not None:
            self._forward(*segment)


def stats_from_core(d: dict[str, Any]) -> SessionStats:
    """A :class:`SessionStats` filled from the core's statistics ``d`` (same fields, same
    bins)."""
    stats = SessionStats()
    for key in (
        "received",
        "accepted",
        "sent",
        "late",
        "missed",
        "skipped_stale",
        "resyncs",
        "foreign",
        "hook_errors",
        "encode_errors",
        "send_errors",
        "mode_mismatch",
        "implausible",
        "measurement_held",
    ):
        setattr(stats, key, int(d[key]))
    for reason, n in d["rejected"].items():
        stats.rejected[reason] = int(n)
    stats.quality = [int(x) for x in d["quality"]]
    stats.state = [int(x) for x in d["state"]]
    for name in ("period", "latency"):
        h = getattr(stats, name)
        src = d[name]
        h.counts = [int(x) for x in src["counts"]]
        h.count = int(src["count"])
        h.total_ns = int(src["total_ns"])
        h.max_ns = int(src["max_ns"])
        h.min_ns = int(src["min_ns"])
    return stats


class _LogView:
    """The drained native log with the :class:`~lbrtrack.recording.LogBuffer` interface."""

    def __init__(self) -> None:
        self.names = LOG_NAMES
        self._chunks: list[np.ndarray] = []
        self.count = 0
        self.dropped = 0

    def add(self, rows: np.ndarray) -> None:
        if len(rows):
            self._chunks.append(rows)
            self.count += len(rows)

    def rows(self, start: int = 0) -> np.ndarray:
        """Drained rows ``start`` onwards, row-major (the live view reads these)."""
        skip, out = start, []
        for chunk in self._chunks:
            if skip >= len(chunk):
                skip -= len(chunk)
                continue
            out.append(chunk[skip:])
            skip = 0
        return np.concatenate(out) if out else np.zeros((0, len(self.names)))

    def columns(self) -> dict[str, np.ndarray]:
        data = np.concatenate(self._chunks) if self._chunks else np.zeros((0, len(self.names)))
        return {name: data[:, j].copy() for j, name in enumerate(self.names)}


class _NativeLoop:
    """What every native session shares: the core session, its socket, thread and figures."""

    _s: Any
    config: ClientConfig

    def _init_loop(self, config: ClientConfig, session: Any) -> None:
        self.config = config
        self._s = session
        self._stats: SessionStats | None = None
        self.realtime_report: dict[str, Any] | None = None

    def drain(self) -> int:
        """Move the rows the loop logged so far to Python; returns how many."""
        raise NotImplementedError

    # --- the loop ---------------------------------------------------------------------
    def open(self) -> _NativeLoop:
        """Bind (and connect) the socket; raises ParameterError naming the address."""
        try:
            self._s.open()
        except RuntimeError as exc:
            raise ParameterError(str(exc)) from None
        return self

    @property
    def local_address(self) -> tuple[str, int]:
        return (self.config.bind_host, int(self._s.local_port))

    def start(self) -> None:
        """Start the loop thread (it applies the real-time options to itself)."""
        self.open()
        self._s.start()

    def stop(self) -> None:
        """Ask the loop to end after the current cycle; :meth:`join` waits for it."""
        self._s.stop()

    def join(self) -> None:
        self._s.join()
        self.drain()
        self.realtime_report = dict(self._s.realtime_report())

    def close(self) -> None:
        self.stop()
        self.join()
        self._s.close()

    @property
    def running(self) -> bool:
        return bool(self._s.running)

    @property
    def end_reason(self) -> str:
        m = self._s.measurement()
        if m["ended"]:  # the Python session's words (FriSession.end_reason)
            run = int(m["implausible_run"]) if int(m["kind"]) == 1 else 0
            return implausible_reason(run, int(m["worst_joint"]), int(m["unconfirmed_run"]))
        return _END_REASONS.get(int(self._s.end_reason), "socket error")

    @property
    def ended_implausible(self) -> bool:
        """True once too many implausible measurements in a row ended commanding."""
        return bool(self._s.measurement()["ended"])

    def step(self, timeout_s: float) -> int:
        """One cycle from the socket on the calling thread, instead of the loop thread (a
        lockstep run driving its targets from robot time): -1 when no datagram came within
        ``timeout_s``, 0 after a cycle, else the loop's end code (:meth:`end_reason_of`)."""
        return int(self._s.step(float(timeout_s)))

    @staticmethod
    def end_reason_of(code: int) -> str:
        """The words of a loop end code (:meth:`step`)."""
        return _END_REASONS.get(int(code), "socket error")

    def process(self, datagram: bytes, t_recv_ns: int) -> bytes | None:
        """Run one cycle on ``datagram`` without the socket (lockstep tests); the reply."""
        return self._s.process(datagram, int(t_recv_ns))

    # --- what the loop reports --------------------------------------------------------
    @property
    def stats(self) -> SessionStats:
        """The session statistics (after the loop; a snapshot view while it runs)."""
        if self._s.running:
            snap = self._s.snapshot()
            live = SessionStats()
            live.accepted = int(snap["accepted"])
            # running totals only: no histogram bins (percentiles after the loop)
            for key in ("sent", "late", "missed"):
                setattr(live, key, int(snap.get(key, 0)))
            live.latency.count = int(snap.get("latency_count", 0))
            live.latency.total_ns = int(snap.get("latency_total_ns", 0))
            live.latency.max_ns = int(snap.get("latency_max_ns", 0))
            return live
        if self._stats is None or self._stats.accepted != self._s.snapshot()["accepted"]:
            self._stats = stats_from_core(self._s.stats())
        return self._stats

    def guard_counts(self) -> dict[str, int]:
        return {k: int(v) for k, v in self._s.stats()["guard"].items()}

    def snapshot(self) -> dict[str, Any]:
        return dict(self._s.snapshot())


class NativeTrackingSession(_NativeLoop):
    """A1 follows ``desired`` on the native loop (A2-A7 hold), configured once.

    Parameters
    ----------
    config : ClientConfig
        Where the robot is, version, mode, guard, real-time options.
    desired : AnchoredTrajectory or LiveTarget
        A1's desired motion; a trajectory is tabulated at the send period over ``run_s`` +
        :data:`TABLE_MARGIN_S`; a live target must read a :class:`NativeLatestTarget`.
    controllers : seven TrackingController, optional
        Torque mode. Omit for the position mode (then ``params`` gives each joint's ``K``).
    params : seven JointParams, optional
        Position mode: the joints (``K`` for the eq. 3 link estimate).
    blend : ReanchorBlend, optional
        The re-anchoring blend (default :class:`ReanchorBlend`).
    run_s : float
        Robot time of commanding after which the loop ends itself (s).
    pace : bool
        Keep robot time at the wall clock (a lockstep emulator with a live target).
    robot_clock_offset : float, optional
        Live target clock = robot time + offset (lockstep tests); default the monotonic clock.
    log_rows : int
        Capacity of the log ring (rounded up to a power of two); Python drains it while the
        loop runs, rows beyond it are dropped and counted.
    watchdog : WatchdogConfig, optional
        The saturation watchdog (``native/include/lbrtrack/watchdog.hpp``; default
        :data:`~lbrtrack.control.runtime.watchdog.DEFAULT_WATCHDOG`): once it trips the loop
        ends (``"watchdog"``) without replying again.
    socket : bool
        The socket options of :func:`lbrtrack.native.build.session_config` by name (flags):
        ``connect_robot`` (default True: the socket connected to the robot's address),
        ``mlock`` and ``busy_poll`` (default False).
    """

    def __init__(
        self,
        config: ClientConfig,
        desired: AnchoredTrajectory | LiveTarget,
        *,
        controllers: Sequence[TrackingController] | None = None,
        params: Sequence[JointParams] | None = None,
        blend: ReanchorBlend | None = None,
        run_s: float = math.inf,
        pace: bool = False,
        robot_clock_offset: float | None = None,
        log_rows: int = 1 << 16,
        watchdog: WatchdogConfig | None = None,
        **socket: bool,
    ) -> None:
        self.desired = desired
        mod = core()
        sc = session_config(
            config,
            pace=pace,
            run_s=run_s if math.isfinite(run_s) else None,
            robot_clock_offset=robot_clock_offset,
            **socket,
        )
        pow2 = 1 << max(10, int(log_rows - 1).bit_length())
        position = controllers is None
        if position and (params is None or len(params) != 7):
            raise ParameterError("position mode: need seven joint parameter sets")
        self.cycle_mode = self._cycle_mode(position)
        self._init_loop(config, mod.Session(sc, pow2, int(self.cycle_mode)))
        if position:
            assert params is not None
            self._s.set_inv_K([1.0 / p.K for p in params])
            self.controllers: tuple[TrackingController, ...] = ()
        else:
            if len(controllers) != 7:
                raise ParameterError("need seven controllers (A1 follows, A2-A7 hold)")
            self.controllers = tuple(controllers)
            for i, c in enumerate(self.controllers):
                self._s.set_controller(i, controller_config(c))
        b = blend or ReanchorBlend()
        self._s.set_blend(b.min_time, b.max_velocity, b.max_acceleration, b.start_acceleration)
        self.watchdog = watchdog or DEFAULT_WATCHDOG
        w = self.watchdog
        self._s.set_watchdog(w.saturation_time, w.error_bound, w.trip_on_fault, w.enabled)
        if isinstance(desired, LiveTarget):
            latest = desired.latest
            if not isinstance(latest, NativeLatestTarget):
                raise ParameterError("a native live target must read a NativeLatestTarget")
            self._s.set_live(latest.max_age)
            latest.bind(self._s)
        elif isinstance(desired, AnchoredTrajectory):
            traj = desired.trajectory
            dt = config.default_send_period_s
            if not isinstance(traj, SampledTrajectory):
                span = (run_s if math.isfinite(run_s) else traj.duration) + TABLE_MARGIN_S
                traj = SampledTrajectory.from_trajectory(traj, dt, span)
            self._s.set_table(traj.table, traj.dt, float(getattr(desired, "duration", 0.0)))
        else:
            raise ParameterError("desired must be an AnchoredTrajectory or a LiveTarget")
        self.log = _LogView()

    @staticmethod
    def _cycle_mode(position: bool) -> CycleMode:
        """The native cycle type of this session (A1 in position or torque mode)."""
        return CycleMode.A1_POSITION if position else CycleMode.A1_TORQUE

    def drain(self) -> int:
        """Move the rows the loop logged so far into :attr:`log`; returns how many."""
        rows = self._s.drain_log()
        width = len(self.log.names)
        self.log.add(rows if rows.shape[1] == width else np.ascontiguousarray(rows[:, :width]))
        self.log.dropped = int(self._s.log_dropped)
        return len(rows)

    # the TrackingClient view (summaries and the status line read these)
    @property
    def t(self) -> float:
        return float(self._s.snapshot()["t"])

    @property
    def t_active(self) -> float | None:
        v = float(self._s.snapshot()["t_active"])
        return None if math.isnan(v) else v

    @property
    def elapsed(self) -> float:
        snap = self._s.snapshot()
        ta = snap["t_active"]
        return 0.0 if math.isnan(ta) else snap["t"] - ta

    theta_l_est = _snapshot_field("theta_l_est", float, "A1's eq. 3 link estimate, rad.")
    theta_l_des = _snapshot_field("theta_l_des", float, "A1's desired link position, rad.")
    tau_d = _snapshot_field("tau_d", float, "A1's last command, N m.")
    state = _snapshot_field("state", int, "FRI session state number.")
    quality = _snapshot_field("quality", int, "Connection quality number.")
    fault = _snapshot_field("fault", int, "A1's latched fault bits.")
    anchors = _snapshot_field("anchors", int, "Re-anchorings so far.")
    active_cycles = _snapshot_field("active_cycles", int, "COMMANDING_ACTIVE cycles so far.")

    @property
    def target_status(self) -> str:
        """The desired motion's status as the Python client words it (the loop logs codes)."""
        code = int(self._s.snapshot()["target"])
        desired = self.desired
        if isinstance(desired, LiveTarget):
            status = desired.latest.segment[5]
            if target_code(status) == code:
                return status
            if code == TARGET_CODES["publisher"]:
                return PUBLISHER_LATE
        elif code == TARGET_CODES["ok"]:
            return "done" if self.elapsed >= desired.duration else "ok"
        return _TARGET_LABELS.get(code, "stale")

    @property
    def faults(self) -> list[int]:
        return [int(f) for f in self._s.controller_faults()]

    @property
    def halted(self) -> str | None:
        """The watchdog's reason once it tripped (the loop then ended), else None."""
        r = int(self._s.snapshot()["watchdog_reason"])
        return WatchdogReason(r).label if r else None

    def watchdog_summary(self) -> dict[str, object]:
        """The watchdog's counters, as :meth:`TrackingClient.watchdog_summary` (after the loop)."""
        w = self._s.watchdog()
        r = int(w["reason"])
        return {
            "saturated_cycles": int(w["saturated_cycles"]),
            "longest_saturation_cycles": int(w["longest_run"]),
            "longest_saturation_joint": joint_label(int(w["longest_joint"])),
            "trips": int(w["trips"]),
            "reason": WatchdogReason(r).label if r else None,
            "t_trip": float(w["t_trip"]) if r else None,
            "value": float(w["value"]) if r else None,
        }

    @property
    def errors(self) -> int:
        return 0

    def describe_faults(self) -> list[str]:
        return describe_fault(self.fault)


class _NativeArmSession(NativeTrackingSession):
    """What the two seven-joint sessions share: seven live targets, each read from its own
    seqlock slot (a :class:`NativeLatestTarget` each, A1 first, one ``max_age``), the arm
    client's log columns and the eq. 3 link estimates of the seven joints.

    ``loop`` is :class:`NativeTrackingSession`'s keyword arguments. A subclass with
    ``_torque`` set needs seven ``controllers`` (checked before the loop is built).
    """

    _torque = False

    def __init__(self, config: ClientConfig, desired: Sequence[LiveTarget], **loop: Any) -> None:
        from lbrtrack.live.arm import ARM_LOG_EXTRA

        desired = tuple(desired)
        if len(desired) != 7 or not all(isinstance(d, LiveTarget) for d in desired):
            raise ParameterError("the native arm session needs seven live targets (A1 first)")
        latest = [d.latest for d in desired]
        if not all(isinstance(x, NativeLatestTarget) for x in latest):
            raise ParameterError("a native live target must read a NativeLatestTarget")
        if len({x.max_age for x in latest}) != 1:
            raise ParameterError("the seven live targets must share one max_age")
        if self._torque:
            controllers = loop.get("controllers")
            if controllers is None or len(controllers) != 7:
                raise ParameterError("the native arm session needs seven controllers")
        super().__init__(config, desired[0], **loop)
        self.desired_all = desired
        self._s.set_arm(latest[0].max_age)
        for i in range(1, 7):
            latest[i].bind(self._s, i)
        self.log = _LogView()
        self.log.names = LOG_NAMES + ARM_LOG_EXTRA

    @staticmethod
    def _cycle_mode(position: bool) -> CycleMode:
        """The whole arm in position or torque mode."""
        return CycleMode.ARM_POSITION if position else CycleMode.ARM_TORQUE

    @property
    def link_estimates(self) -> list[float]:
        """The last cycle's eq. 3 link estimates of the seven joints, rad."""
        return [float(x) for x in self._s.arm_state()["est"]]


class NativeArmTrackingSession(_NativeArmSession):
    """Seven joints follow seven live targets on the native loop
    (:class:`~lbrtrack.live.arm.ArmTrackingClient`'s cycle, torque mode).

    Each joint's reference is read from its own seqlock slot (the seven
    :class:`NativeLatestTarget` the arm conditioner publishes), each joint is re-anchored onto
    its eq. 3 link estimate with its own blend, and with ``gravity_rows`` the controllers see
    the gravity-free joint (``tau_J - g(theta_l)``, ``theta_m - g(theta_l)/K``) with ``g``
    computed in the loop from those links (:meth:`lbrtrack.model.rigid.ArmDynamics.link_rows`
    of the load data the Python client's ``gravity`` uses). The log has the arm client's
    columns (:data:`~lbrtrack.live.arm.ARM_LOG_EXTRA` after the A1 session's).

    Parameters
    ----------
    config : ClientConfig
        As :class:`NativeTrackingSession` (torque mode).
    desired : seven LiveTarget
        Each reads a :class:`NativeLatestTarget` (A1 first); all with the same ``max_age``.
    controllers : seven TrackingController
        The frozen descriptions (the scheduled gains included) the Python client would run.
    gravity_rows : (7, 28) array, optional
        The links the gravity view uses (None: no gravity view).
    gravity : float
        m/s^2 along ``-z`` of the base.
    schedule : ArmGainSchedule, optional
        Gain scheduling on M(q) in the loop (``native/include/lbrtrack/schedule.hpp``, the
        arithmetic of :class:`~lbrtrack.control.runtime.schedule.LiveSchedule`): the
        scheduled joints' gains and ``Jl`` set every commanding cycle from ``M_ii`` at the eq. 3
        link estimates, computed from ``schedule_rows``.
    schedule_rows : (7, 28) array, optional
        The links ``M(q)`` is computed from (the load data's; default ``gravity_rows``).
    blend, run_s, pace, robot_clock_offset, log_rows, connect_robot, mlock, busy_poll, watchdog
        As :class:`NativeTrackingSession`.
    """

    _torque = True

    def __init__(
        self,
        config: ClientConfig,
        desired: Sequence[LiveTarget],
        *,
        controllers: Sequence[TrackingController],
        gravity_rows: Any = None,
        gravity: float = 9.81,
        schedule: Any = None,
        schedule_rows: Any = None,
        **loop: Any,
    ) -> None:
        # ``loop``: NativeTrackingSession's loop options (blend, run_s, pace, ...), checked there
        super().__init__(config, desired, controllers=controllers, **loop)
        if gravity_rows is not None:
            rows = np.asarray(gravity_rows, dtype=float)
            if rows.shape != (7, 28):
                raise ParameterError(f"gravity_rows: expected shape (7, 28), got {rows.shape}")
            self._s.set_gravity(rows.ravel().tolist(), float(gravity))
        self.schedule = schedule
        if schedule is not None:
            self._set_schedule(schedule, gravity_rows if schedule_rows is None else schedule_rows)

    def _set_schedule(self, schedule: Any, rows: Any) -> None:
        from lbrtrack.control.runtime.schedule import ArmGainSchedule

        if not isinstance(schedule, ArmGainSchedule):
            raise ParameterError(f"schedule: expected an ArmGainSchedule, got {schedule!r}")
        if rows is None:
            raise ParameterError("schedule: needs the links of M(q) (schedule_rows)")
        rows = np.asarray(rows, dtype=float)
        if rows.shape != (7, 28):
            raise ParameterError(f"schedule_rows: expected shape (7, 28), got {rows.shape}")
        self._s.set_schedule_links(rows.ravel().tolist(), float(schedule.lead_s))
        for table in schedule.tables:
            if table is not None:
                self._s.set_joint_schedule(
                    table.joint,
                    table.gains,
                    table.ff_inertial,
                    list(table.grid),
                    list(table.log_grid),
                    list(table.coefficients),
                )

    def schedule_state(self) -> dict[str, Any]:
        """The gains in use per joint (``gains``: ``[Cp, Cd, Ct, Cu]``), the ``Jl`` in use
        (``jl``, kg m^2; 0 for a joint not scheduled) and the counts of cycles that set
        (``updates``) or kept (``held``) the gains; empty without a schedule. Between stepped
        cycles or after the run (the loop thread writes them)."""
        return dict(self._s.schedule_state())


class NativeExcitationSession(_NativeLoop):
    """An identification experiment (chirp or steps on one joint) on the native loop.

    The core plays ``controller``'s excitation table with its weak position loop and safety
    bounds (:class:`~lbrtrack.identification.excitation.ExperimentRun`, the Python reference),
    0 N m on the other joints; a resync restarts the experiment from the measured position, as
    on the Python path. :meth:`result` is the last run's :class:`ExperimentResult`.
    """

    def __init__(self, config: ClientConfig, controller: Any, *, end_on_dropout: bool = True):
        from lbrtrack.identification.excitation import ExcitationController

        if not isinstance(controller, ExcitationController):
            raise ParameterError("NativeExcitationSession needs an ExcitationController")
        self.controller = controller
        run = controller.run
        sc = session_config(config)
        sc.end_on_dropout = bool(end_on_dropout)
        rows = len(run.excitation) + run.n_ramp
        pow2 = 1 << max(10, int(min(rows, 1 << 16) - 1).bit_length())
        self.cycle_mode = CycleMode.EXCITATION
        self._init_loop(config, core().Session(sc, pow2, int(self.cycle_mode)))
        self._s.set_excitation(
            list(run.excitation),
            controller.joint,
            run.dt,
            run.bounds.max_position,
            run.bounds.max_velocity,
            run.bounds.max_torque,
            run.kp,
            run.kd,
            run.alpha,
            run.n_ramp,
            run.bias_v,
            run.bias_a,
            run.kv,
        )
        self._chunks: list[np.ndarray] = []

    def drain(self) -> int:
        rows = self._s.drain_log()
        if len(rows):
            self._chunks.append(rows[:, :6].copy())
        return len(rows)

    @property
    def done(self) -> bool:
        return bool(self._s.excitation_state()["done"])

    def result(self) -> Any:
        """The last run's recording and outcome (an ``ExperimentResult``)."""
        from lbrtrack.identification.excitation import ExperimentResult

        state = self._s.excitation_state()
        data = np.concatenate(self._chunks) if self._chunks else np.zeros((0, 6))
        data = data[data[:, 5] == state["runs"]] if len(data) else data
        columns = {
            name: data[:, j].copy()
            for j, name in enumerate(("t", "tau_d", "theta_m", "tau_J", "tau_exc"))
        }
        b = self.controller.run.bounds
        reason = ""
        if state["reason"] == 1:
            reason = (
                f"position {state['reason_value']:+.3f} rad from start exceeds"
                f" {b.max_position} rad at t = {state['reason_t']:.3f} s"
            )
        elif state["reason"] == 2:
            reason = (
                f"velocity {state['reason_value']:+.3f} rad/s exceeds {b.max_velocity} rad/s"
                f" at t = {state['reason_t']:.3f} s"
            )
        return ExperimentResult(
            columns=columns, completed=bool(state["done"]) and not reason, reason=reason
        )


class NativeArmPositionSession(_NativeArmSession):
    """The built-in position mode streaming seven live joint targets on the native loop
    (:class:`~lbrtrack.live.arm.ArmPositionClient`'s cycle).

    Each joint's commanded position is read from its own seqlock slot (the seven
    :class:`NativeLatestTarget` the arm conditioner publishes); at every re-anchor each joint's
    target is moved onto the robot's interpolated position with its own blend, from rest; a
    non-finite target on any joint latches ``FAULT_REF_NONFINITE`` and every joint holds its
    last command; the session's guard limits each joint's step per cycle
    (``max_joint_velocity``). The log has the arm client's columns
    (:data:`~lbrtrack.live.arm.ARM_LOG_EXTRA` after the A1 session's; ``tau_d`` is 0).

    Parameters
    ----------
    config : ClientConfig
        As :class:`NativeTrackingSession` (position mode).
    desired : seven LiveTarget
        Each reads a :class:`NativeLatestTarget` (A1 first); all with the same ``max_age``.
    params : seven JointParams
        The joints (``K`` for the eq. 3 link estimates).
    blend, run_s, pace, robot_clock_offset, log_rows, connect_robot, mlock, busy_poll
        As :class:`NativeTrackingSession`.
    """

    def __init__(
        self,
        config: ClientConfig,
        desired: Sequence[LiveTarget],
        *,
        params: Sequence[JointParams],
        blend: ReanchorBlend | None = None,
        run_s: float = math.inf,
        pace: bool = False,
        robot_clock_offset: float | None = None,
        log_rows: int = 1 << 16,
        connect_robot: bool = True,
        mlock: bool = False,
        busy_poll: bool = False,
    ) -> None:
        super().__init__(
            config,
            desired,
            params=params,
            blend=blend,
            run_s=run_s,
            pace=pace,
            robot_clock_offset=robot_clock_offset,
            log_rows=log_rows,
            connect_robot=connect_robot,
            mlock=mlock,
            busy_poll=busy_poll,
        )
