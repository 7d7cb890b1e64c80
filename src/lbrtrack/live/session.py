"""Live FRI sessions: connect, wait for COMMANDING_ACTIVE, run, log, summarise.

Robots: a real one at ``HOST[:PORT]`` (the FRI port, 30200 by default; the client binds the
same local port unless told otherwise) or an in-process :class:`lbrtrack.emulator.Emulator`
on 127.0.0.1 ephemeral ports with the **lockstep** clock (the physics advances one period per
reply; the same UDP code as a robot). With the emulator the session also gets the ground
truth (the emulator's ``trace`` of A1's true link angle, recorded offline by the emulator, not
read from the loop) and reports the *true* link error an external tracker would measure.

- :func:`run_tracking_session`: a step-4 controller on A1 following a trajectory (``run``) or
  a live target (``track``: source -> mapping -> conditioner in a :class:`TargetPump` thread ->
  :class:`LatestTarget` read by the loop), A2-A7 holding; returns a :class:`SessionResult`.
- :func:`run_excitation_session`: a chirp or torque steps through FRI with
  :class:`lbrtrack.identification.ExcitationController`; returns the experiment's
  :class:`lbrtrack.recording.Log`.

Time: the log's ``t`` is robot time (sequence counter x send period). A lockstep emulator runs
as fast as the client answers; with a live target the loop paces itself to the wall clock
(``pace``) so that robot time and the target's local clock advance together.
"""

from __future__ import annotations

import contextlib
import math
import signal
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.control.design import FSFDesign
from lbrtrack.control.runtime import (
    IIWA14_LIMITS,
    TrackingController,
    describe_fault,
    make_controller,
)
from lbrtrack.control.runtime.factory import DESIGN_CONTROLLERS as _DESIGN_CONTROLLERS
from lbrtrack.emulator import Emulator, EmulatorConfig, EmulatorError, arm_config
from lbrtrack.errors import LbrtrackError, ParameterError
from lbrtrack.fri.address import parse_address
from lbrtrack.fri.client import ClientConfig, ControllerClient, FriSession, LBRClient
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.fri.rt import RealtimeOptions, realtime
from lbrtrack.fri.schema import ConnectionQuality, SessionState
from lbrtrack.live.client import (
    TARGET_CODES,
    PositionClient,
    TrackingClient,
    build_controllers,
    guarded_limits,
)
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget, ReanchorBlend
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.params import JointParams, resolve_params
from lbrtrack.recording import Log, make_log, write_log
from lbrtrack.simulation import ARM_PARAMS
from lbrtrack.trajectories import Trajectory

#: What ``--robot`` accepts for the in-process emulator.
EMULATOR_NAMES = ("emulator", "emulate")
#: Ground-truth columns added to an emulated session's log (aligned to the log's rows).
TRUTH_COLUMNS = ("theta_l_true", "omega_l_true", "theta_m_true", "tau_J_true")
DEFAULT_PORT = 30200
#: The ``controller`` name of the built-in position mode (:class:`PositionClient`).
POSITION_MODE = "position-mode"
#: The controllers an FSF design (``design=``) applies to (``fsf-aggressive`` is its own pole
#: set).
DESIGN_CONTROLLERS = _DESIGN_CONTROLLERS
#: With a live target the emulated robot program starts commanding this many cycles after
#: MONITORING_READY: the conditioner's Kalman filter has converged by then (at 120 Hz about
#: 50 frames; its first few predictions jump by tenths of a mrad per cycle).
LIVE_COMMAND_DELAY_CYCLES = 400


class SessionError(LbrtrackError):
    """The session could not run: no COMMANDING_ACTIVE in time, robot silent, bad setup."""


# --- where the robot is ----------------------------------------------------------------


def parse_robot(text: str, default_port: int = DEFAULT_PORT) -> tuple[str, int]:
    """``HOST`` or ``HOST:PORT`` -> (host, port); errors name the argument."""
    host, port = parse_address(text, default_port, "--robot")
    return host, int(port)  # type: ignore[arg-type]


def is_emulator(robot: str | None) -> bool:
    """True for ``None`` or ``"emulator"``: run against the in-process emulator."""
    return robot is None or robot.strip().lower() in EMULATOR_NAMES


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def default_emulator(
    *, ideal: bool = False, seed: int = 0, command_delay_cycles: int = 50, **kwargs: Any
) -> EmulatorConfig:
    """The emulator template of ``--emulate``: torque mode, lockstep, A1 the paper's joint."""
    return EmulatorConfig(
        port=DEFAULT_PORT,
        clock="lockstep",
        arm=arm_config("torque", ideal=ideal, seed=seed),
        command_delay_cycles=command_delay_cycles,
        **kwargs,
    )


@dataclass(frozen=True)
class LinkSettings:
    """How to reach the robot (immutable). ``robot``: ``HOST[:PORT]`` or None/"emulator".
    ``emulator``: the emulator template (ports and clock are filled in), default
    :func:`default_emulator`. ``local_port``: the client's UDP port (default: the robot's FRI
    port number, the vendor convention; 0 with the emulator). ``fri_version``; ``guard``;
    ``realtime``: SCHED_FIFO/affinity/GC options for the loop; ``connect_timeout``: wall
    seconds to reach COMMANDING_ACTIVE; ``gap_timeout_s``: silence that counts as a gap;
    ``torque_sign``: +1 or -1, FRI's measured-torque sign (docs/conventions.md)."""

    robot: str | None = None
    emulator: EmulatorConfig | None = None
    local_port: int | None = None
    bind_host: str = "0.0.0.0"
    fri_version: str = "1.15"
    guard: GuardLimits = field(default_factory=GuardLimits)
    realtime: RealtimeOptions = field(default_factory=RealtimeOptions)
    connect_timeout: float = 30.0
    gap_timeout_s: float = 0.1
    torque_sign: float = 1.0

    @property
    def emulated(self) -> bool:
        return is_emulator(self.robot)


@dataclass
class _Link:
    """An open session (and the emulator behind it, if any)."""

    session: FriSession
    emulator: Emulator | None
    period_guess: float = 1e-3

    def close(self) -> dict[str, Any] | None:
        """Stop the emulator (if any), close the socket; the emulator's statistics or None."""
        try:
            if self.emulator is None:
                return None
            return self.emulator.stop().as_dict(self.emulator.config.period_s)
        finally:
            self.session.close()


def _open_link(
    link: LinkSettings,
    client: LBRClient,
    *,
    trace_seconds: float,
    mode: str = "torque",
    guard: GuardLimits | None = None,
) -> _Link:
    """Bind the client (and start the emulator, its arm in ``mode``); the session is open on
    return."""
    guard = link.guard if guard is None else guard

    def client_config(host: str, robot_port: int, local_port: int) -> ClientConfig:
        return ClientConfig(
            robot_host=host,
            robot_port=robot_port,
            port=local_port,
            bind_host="127.0.0.1",
            version=link.fri_version,
            mode=mode,
            guard=guard,
            realtime=link.realtime,
            gap_timeout_s=link.gap_timeout_s,
            torque_sign=link.torque_sign,
        )

    if not link.emulated:
        host, port = parse_robot(link.robot)  # type: ignore[arg-type]
        cfg = client_config(host, port, port if link.local_port is None else link.local_port)
        session = FriSession(replace(cfg, bind_host=link.bind_host), client).open()
        return _Link(session, None)
    template = link.emulator or default_emulator()
    if template.arm.mode != mode:
        template = replace(template, arm=replace(template.arm, mode=mode))
    last: Exception | None = None
    for _ in range(3):  # the robot port is picked free, then bound by the emulator: retry a race
        robot_port = _free_port()
        cfg = client_config("127.0.0.1", robot_port, link.local_port or 0)
        session = FriSession(cfg, client).open()
        capacity = max(1000, round(trace_seconds / template.period_s) + 1000)
        ecfg = replace(
            template,
            port=robot_port,
            bind_host="127.0.0.1",
            client_host="127.0.0.1",
            client_port=session.local_address[1],
            fri_version=link.fri_version,
            trace_joint=0,
            trace_capacity=capacity,
            max_cycles=None,
            duration_s=None,
        )
        emulator = Emulator(ecfg)
        try:
            emulator.start()
        except EmulatorError as exc:
            session.close()
            last = exc
            continue
        return _Link(session, emulator, template.period_s)
    raise SessionError(f"could not start the in-process emulator: {last}")


# --- the loop --------------------------------------------------------------------------


@dataclass
class LoopOutcome:
    """Why and when the loop ended (wall seconds, reason string)."""

    reason: str
    wall_s: float
    cycles: int


def _run_loop(
    link: _Link,
    *,
    is_active: Callable[[], bool],
    done: Callable[[], bool],
    connect_timeout: float,
    wall_limit: float,
    pace: bool,
    silence_timeout: float = 2.0,
    on_cycle: Callable[[], None] | None = None,
    handle_sigint: bool = True,
    end_on_dropout: bool = False,
) -> LoopOutcome:
    """Step the session until ``done()``, the robot goes IDLE or silent, Ctrl-C or a timeout;
    with ``end_on_dropout`` also when the robot leaves COMMANDING_* after it was active (a
    safety stop: the robot program must queue a new motion, which an experiment cannot await)."""
    session = link.session
    stop = threading.Event()
    old = None
    if handle_sigint and threading.current_thread() is threading.main_thread():
        old = signal.signal(signal.SIGINT, lambda *_: stop.set())
    t0 = time.monotonic()
    last_rx = t0
    cycles = 0
    reason = "stopped"
    wall0 = None
    robot0 = 0.0
    st = session.state
    emulator = link.emulator
    ever_active = False
    try:
        with realtime(session.config.realtime) as report:
            session.realtime_report = report
            while True:
                if stop.is_set():
                    reason = "interrupted"
                    break
                ran = session.step(0.05)
                now = time.monotonic()
                if ran:
                    cycles += 1
                    last_rx = now
                    if pace:
                        if wall0 is None:
                            wall0, robot0 = time.perf_counter(), st.t
                        lead = (st.t - robot0) - (time.perf_counter() - wall0)
                        if lead > 2e-4:
                            time.sleep(lead)
                    if on_cycle is not None:
                        on_cycle()
                    if is_active():
                        ever_active = True
                    if done():
                        reason = "done"
                        break
                    if st.session_state == SessionState.IDLE and ever_active:
                        reason = "robot ended the session (IDLE)"
                        break
                    if (
                        end_on_dropout
                        and ever_active
                        and st.session_state < SessionState.COMMANDING_WAIT
                    ):
                        reason = f"robot left commanding ({SessionState(st.session_state).name})"
                        break
                else:
                    if emulator is not None and emulator.wait(0):
                        reason = "emulator stopped"
                        break
                    if now - last_rx > silence_timeout and cycles:
                        reason = f"robot silent for {now - last_rx:.1f} s"
                        break
                if not ever_active and now - t0 > connect_timeout:
                    reason = f"no COMMANDING_ACTIVE within {connect_timeout:g} s"
                    break
                if now - t0 > wall_limit:
                    reason = f"wall-clock limit {wall_limit:g} s reached"
                    break
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    return LoopOutcome(reason, time.monotonic() - t0, cycles)


# --- results ---------------------------------------------------------------------------


@dataclass
class SessionResult:
    """A live tracking session: the log, statistics, ground truth (emulator) and summary.

    ``log``: the session log (project CSV format; with the emulator it includes
    :data:`TRUTH_COLUMNS`); ``summary``: JSON-ready figures (see :func:`summarise`);
    ``client_stats``: :meth:`lbrtrack.fri.stats.SessionStats.summary`; ``emulator_stats``:
    the emulator's statistics or None; ``truth``: ground-truth arrays aligned to the log rows
    or None; ``target``: the conditioner's statistics (track) or None; ``target_stream``: the
    :class:`~lbrtrack.targets.sources.csv_source.SampleRecorder` (track) or None;
    ``outcome``: why the loop ended; ``log_path``/``stream_path``: files written.
    """

    log: Log
    summary: dict[str, Any]
    client_stats: dict[str, Any]
    emulator_stats: dict[str, Any] | None
    truth: dict[str, np.ndarray] | None
    target: dict[str, Any] | None
    target_stream: Any
    outcome: LoopOutcome
    log_path: Path | None = None
    stream_path: Path | None = None

    def column(self, name: str) -> np.ndarray:
        return self.log.column(name)

    @property
    def active(self) -> np.ndarray:
        """Boolean mask of the COMMANDING_ACTIVE rows."""
        return self.log.column("active") > 0.5


def align_truth(
    log_t: np.ndarray, log_theta_m: np.ndarray, trace: dict[str, np.ndarray], period: float
) -> tuple[dict[str, np.ndarray], float]:
    """Ground truth at the log's rows, and the fraction of the rows found in the trace whose
    sensed ``theta_m`` equals the trace's exactly (1.0 when aligned).

    The client's robot time of monitoring message ``k`` is ``(k + 1) x period`` (the session
    counts the first message as one period); message ``k`` carries the state the emulator
    reached after ``k`` periods of physics, which its trace stamps ``k x period``. So row
    ``t`` is the trace's ``t - period``. Message 0 (the initial state) is not traced; rows
    outside the trace take the nearest traced state.
    """
    tt = trace["t"]
    if tt.size == 0:
        raise SessionError("the emulator recorded no ground truth")
    target = log_t - period
    idx = np.clip(np.searchsorted(tt, target - 0.25 * period), 0, tt.size - 1)
    ok = np.abs(tt[idx] - target) < 0.25 * period
    same = trace["theta_m"][idx] == log_theta_m
    match = float(np.mean(same[ok])) if np.any(ok) else 0.0
    truth = {name: trace[name][idx].copy() for name in TRUTH_COLUMNS}
    return truth, match


def _stats(values: np.ndarray) -> dict[str, float | None]:
    if values.size == 0:
        return {"max": None, "rms": None}
    return {
        "max": float(np.max(np.abs(values))),
        "rms": float(np.sqrt(np.mean(values * values))),
    }


def summarise(
    log: Log,
    client: TrackingClient,
    client_stats: dict[str, Any],
    outcome: LoopOutcome,
    *,
    truth: dict[str, np.ndarray] | None = None,
    emulator_stats: dict[str, Any] | None = None,
    tip_radius: float | None = None,
) -> dict[str, Any]:
    """JSON-ready figures of a session (SI units: rad, N m, s, m)."""
    active = log.column("active") > 0.5
    des = log.column("theta_l_des")[active]
    est = log.column("theta_l_est")[active]
    fault_bits = int(np.bitwise_or.reduce(log.column("fault").astype(int))) if len(log) else 0
    other_bits = (
        int(np.bitwise_or.reduce(log.column("faults_other").astype(int))) if len(log) else 0
    )
    codes = log.column("target")[active].astype(int)
    names = {}
    for name, code in TARGET_CODES.items():
        names.setdefault(code, name)
    target_share = {names[c]: float(np.mean(codes == c)) for c in sorted(set(codes.tolist()))}
    out: dict[str, Any] = {
        "ended": outcome.reason,
        "wall_s": outcome.wall_s,
        "cycles": client_stats["accepted"],
        "active_cycles": int(np.sum(active)),
        "active_s": float(np.ptp(log.t[active])) if np.any(active) else 0.0,
        "late": client_stats["late"],
        "late_fraction": client_stats["late_fraction"],
        "missed": client_stats["missed"],
        "resyncs": client_stats["resyncs"],
        "anchors": client.anchors,
        "quality_seen": {k: v for k, v in client_stats["quality_seen"].items() if v},
        "state_seen": {k: v for k, v in client_stats["state_seen"].items() if v},
        "response_p50_s": client_stats["latency"]["p50_s"],
        "response_p99_s": client_stats["latency"]["p99_s"],
        "period_p99_s": client_stats["period"]["p99_s"],
        "tracking_error_est": _stats(des - est),
        "peak_tau_d": float(np.max(np.abs(log.tau_d[active]))) if np.any(active) else 0.0,
        "faults": describe_fault(fault_bits),
        "faults_other_joints": describe_fault(other_bits),
        "client_errors": client.errors,
        "hook_errors": client_stats["hook_errors"],
        "log_rows_dropped": client.log.dropped,
        "target_status_share": target_share,
    }
    if truth is not None:
        e = des - truth["theta_l_true"][active]
        out["tracking_error_true"] = _stats(e)
        if tip_radius is not None:
            out["tip_error_true_m"] = _stats(2.0 * tip_radius * np.sin(0.5 * e))
    if emulator_stats is not None:
        out["emulator"] = {
            k: emulator_stats.get(k)
            for k in (
                "cycles",
                "commands_applied",
                "replies_on_time",
                "lost_cycles",
                "malformed",
                "rejected",
                "safety_stops",
            )
        }
    return out


# --- tracking sessions -----------------------------------------------------------------


@dataclass(frozen=True)
class TargetSettings:
    """``track``'s target pipeline: source spec (``natnet:SERVER``, ``udp:PORT``, ``csv:PATH``,
    ``synthetic[:SEED]``) or a :class:`~lbrtrack.targets.TargetSource`, the NatNet body, the
    mapping (default :class:`~lbrtrack.targets.A1PointingMapping`), conditioning config,
    ``latency`` of the synthetic/CSV source (s) and ``local`` address for NatNet/UDP."""

    source: Any = "synthetic:0"
    body: str | None = None
    mapping: Any = None
    conditioning: Any = None
    latency: float = 0.012
    local: str = "0.0.0.0"


def _joint_params(params: JointParams | str | None, others: Sequence[JointParams] | None):
    a1 = params if isinstance(params, JointParams) else resolve_params(params)
    rest = tuple(others) if others is not None else tuple(ARM_PARAMS[1:])
    if len(rest) != 6:
        raise ParameterError(f"need 6 parameter sets for A2-A7, got {len(rest)}")
    return (a1, *rest)


def _a1_controller(
    controller: str,
    params: JointParams,
    guard: GuardLimits,
    options: dict[str, Any] | None,
    design: FSFDesign | None,
    friction: LinkFriction | None,
) -> TrackingController:
    """A1's controller running ``design`` (refused for controllers without FSF feedback) and,
    for the model-based one, the identified ``friction``."""
    extra: dict[str, Any] = dict(options or {})
    if friction is not None:
        extra["friction"] = friction
    if design is None:
        limits = guarded_limits(guard)[0]
        return make_controller(controller, params, limits=limits, **extra)
    if controller not in DESIGN_CONTROLLERS:
        raise ParameterError(
            f"an FSF design (--poles-hz or [design]) applies to {list(DESIGN_CONTROLLERS)},"
            f" not to {controller!r}"
        )
    if design.params is not None and design.params != params:
        raise ParameterError(
            f"the FSF design was placed on joint {design.params.name!r}, not on A1's"
            f" parameters {params.name!r}"
        )
    limits = guarded_limits(guard)[0]
    return make_controller(controller, params, limits=limits, design=design, **extra)


def controller_gains(controller: TrackingController) -> dict[str, float]:
    """The gains a built controller runs with (read back from it, SI units)."""
    gains = controller.describe()["gains"]
    assert isinstance(gains, dict)
    return {k: float(v) for k, v in gains.items()}


def run_tracking_session(
    controller: str,
    desired: Trajectory | TargetSettings,
    *,
    link: LinkSettings | None = None,
    params: JointParams | str | None = "paper-a1",
    other_params: Sequence[JointParams] | None = None,
    duration: float | None = None,
    settle: float = 0.5,
    log_path: str | Path | None = None,
    stream_path: str | Path | None = None,
    status: Callable[[TrackingClient, FriSession], None] | None = None,
    status_period: float = 0.2,
    blend: ReanchorBlend | None = None,
    pace: bool | None = None,
    handle_sigint: bool = True,
    controller_options: dict[str, Any] | None = None,
    on_cycle: Callable[[TrackingClient], None] | None = None,
    design: FSFDesign | None = None,
    friction: LinkFriction | None = None,
) -> SessionResult:
    """Run ``controller`` on A1 through FRI; A2-A7 hold (their params default to
    :data:`lbrtrack.simulation.ARM_PARAMS`, replace them by identified values on a real robot).
    ``controller`` is a step-4 name (torque mode) or ``"position-mode"`` (the robot's built-in
    position mode, :class:`~lbrtrack.live.client.PositionClient`; the emulator's arm then runs
    in position mode, the guard allows the data sheet's joint velocities).

    ``desired``: a :class:`~lbrtrack.trajectories.Trajectory` (played relative to where A1 is
    when commanding starts, for ``duration`` = its duration + ``settle`` s by default) or
    :class:`TargetSettings` (a live target; ``duration`` default 20 s). ``link``: where the
    robot is (default: the in-process lockstep emulator). ``status(client, session)`` is called
    from a separate thread every ``status_period`` s (the status line). ``pace`` (default: on
    for live targets) keeps robot time at the wall clock. ``on_cycle(client)`` is called after
    every cycle from the loop thread (tests use it to inject faults; keep it cheap).
    ``design``: the FSF design A1 runs with (``fsf`` and ``model-based``; default: each joint's
    :func:`~lbrtrack.control.fsf.fsf_design`). The summary's ``"gains"`` are read back from
    the A1 controller that ran. ``friction``: A1's identified link friction (a parameter file's
    ``[friction]``) for the model-based controller's feedforward (default: the linear ``bl``).
    """
    link = link or LinkSettings()
    params7 = _joint_params(params, other_params)
    position = controller == POSITION_MODE
    if position:
        controllers = ()
        guard = link.guard
        if guard == GuardLimits():  # the default 1 rad/s would clip A1's 85 deg/s
            guard = replace(guard, max_joint_velocity=tuple(v.velocity for v in IIWA14_LIMITS))
    else:
        controllers = build_controllers(
            controller, params7, link.guard, **(controller_options or {})
        )
        if design is not None or friction is not None:
            a1 = _a1_controller(
                controller, params7[0], link.guard, controller_options, design, friction
            )
            controllers = (a1, *controllers[1:])
        guard = link.guard
    live = isinstance(desired, TargetSettings)
    pump = None
    recorder = None
    conditioner = None
    mapping = None
    if live:
        from lbrtrack.targets import A1PointingMapping, LatestTarget
        from lbrtrack.targets.sources.csv_source import SampleRecorder

        run_s = 20.0 if duration is None else float(duration)
        latest = LatestTarget(math.nan)
        feed: AnchoredTrajectory | LiveTarget = LiveTarget(latest, time.monotonic)
        mapping = desired.mapping if desired.mapping is not None else A1PointingMapping()
        recorder = SampleRecorder()
    else:
        if not hasattr(desired, "sample"):
            raise ParameterError("desired must be a Trajectory or TargetSettings")
        run_s = float(getattr(desired, "duration", 0.0)) + settle if duration is None else duration
        feed = AnchoredTrajectory(desired)
    if not (run_s > 0.0 and math.isfinite(run_s)):
        raise ParameterError(f"session duration must be > 0 s, got {run_s!r}")
    pace = live if pace is None else pace
    if live and link.emulated and link.emulator is None:
        link = replace(
            link, emulator=default_emulator(command_delay_cycles=LIVE_COMMAND_DELAY_CYCLES)
        )
    capacity = round((run_s + link.connect_timeout + 5.0) / 1e-3) + 1000
    if position:
        client: TrackingClient = PositionClient(params7, feed, log_capacity=capacity, blend=blend)
    else:
        client = TrackingClient(controllers, feed, log_capacity=capacity, blend=blend)
    opened = _open_link(
        link,
        client,
        trace_seconds=run_s + link.connect_timeout + 5.0,
        mode="position" if position else "torque",
        guard=guard,
    )
    session = opened.session

    def start_pump() -> None:
        nonlocal pump, conditioner
        from lbrtrack.targets import TargetConditioner, TargetPump
        from lbrtrack.targets.sources.factory import open_source

        source = desired.source
        if isinstance(source, str):
            source = open_source(
                source,
                body=desired.body,
                local=desired.local,
                duration=run_s + link.connect_timeout + 5.0,
                latency=desired.latency,
            )
        conditioner = TargetConditioner(
            mapping, desired.conditioning, output=latest, theta0=client.theta_l_est
        )
        pump = TargetPump(source, conditioner, on_sample=recorder.add).start()

    status_stop = threading.Event()
    status_thread = None
    if status is not None:

        def status_loop() -> None:
            while not status_stop.wait(status_period):
                with contextlib.suppress(Exception):  # a status line never stops the session
                    status(client, session)

        status_thread = threading.Thread(target=status_loop, name="lbrtrack-status", daemon=True)
        status_thread.start()

    def cycle() -> None:
        if live and pump is None and client.t > 0.0:
            start_pump()
        if on_cycle is not None:
            on_cycle(client)

    wall_limit = link.connect_timeout + (run_s * 1.5 + 5.0 if pace else run_s * 20.0 + 10.0)
    try:
        outcome = _run_loop(
            opened,
            is_active=lambda: client.t_active is not None,
            done=lambda: client.t_active is not None and client.elapsed >= run_s,
            connect_timeout=link.connect_timeout,
            wall_limit=wall_limit,
            pace=pace,
            on_cycle=cycle,
            handle_sigint=handle_sigint,
        )
    finally:
        status_stop.set()
        if pump is not None:
            pump.stop()
        emulator_stats = None
        trace = None
        if opened.emulator is not None:
            emulator = opened.emulator
            emulator_stats = opened.close()
            trace = emulator.trace.columns() if emulator.trace is not None else None
        else:
            opened.close()
        if status_thread is not None:
            status_thread.join(1.0)
    client_stats = session.stats.summary()
    columns = client.log.columns()
    if client.log.count < 2:
        raise SessionError(
            f"session ended before anything was logged ({outcome.reason});"
            f" {client_stats['received']} datagrams received"
        )
    truth = None
    metadata = {
        "source": "lbrtrack track" if live else "lbrtrack run",
        "controller": controller,
        "params": params7[0].name,
        "robot": "emulator (lockstep)" if opened.emulator is not None else str(link.robot),
        "fri_version": link.fri_version,
        "ended": outcome.reason,
        "target_codes": " ".join(f"{k}={v}" for k, v in TARGET_CODES.items()),
    }
    if trace is not None:
        truth, match = align_truth(columns["t"], columns["theta_m"], trace, opened.period_guess)
        columns.update(truth)
        metadata["truth_alignment"] = f"{match:.4f}"
    log = make_log(columns, metadata, sampling_tolerance=math.inf)
    summary = summarise(
        log,
        client,
        client_stats,
        outcome,
        truth=truth,
        emulator_stats=emulator_stats,
        tip_radius=getattr(mapping, "tip_radius", None),
    )
    if position:
        summary["gains"] = None
    else:
        summary["gains"] = controller_gains(client.controllers[0])
        summary["gains_other_joints"] = [controller_gains(c) for c in client.controllers[1:]]
    summary["design"] = design.as_dict() if design is not None and not position else None
    a1_friction = getattr(client.controllers[0], "friction", None) if not position else None
    summary["friction"] = a1_friction.as_dict() if a1_friction is not None else None
    if truth is not None:
        summary["truth_alignment"] = float(metadata["truth_alignment"])
    if outcome.reason not in ("done",):
        summary["warning"] = outcome.reason
    target_stats = conditioner.stats() if conditioner is not None else None
    if target_stats is not None:
        summary["target"] = {
            "status": target_stats["status"],
            "latency": target_stats["latency"],
            "counters": target_stats["counters"],
        }
    out_log = Path(log_path) if log_path is not None else None
    if out_log is not None:
        log = write_log(out_log, log)
        summary["log"] = str(out_log)
    out_stream = None
    if recorder is not None and (stream_path is not None or out_log is not None):
        out_stream = (
            Path(stream_path)
            if stream_path is not None
            else out_log.with_name(out_log.stem + ".targets.csv")  # type: ignore[union-attr]
        )
        recorder.write(out_stream, comment=f"lbrtrack track target stream ({desired.source})")
        summary["target_stream"] = str(out_stream)
    return SessionResult(
        log=log,
        summary=summary,
        client_stats=client_stats,
        emulator_stats=emulator_stats,
        truth=truth,
        target=target_stats,
        target_stream=recorder,
        outcome=outcome,
        log_path=out_log,
        stream_path=out_stream,
    )


# --- excitation sessions ---------------------------------------------------------------


def run_excitation_session(
    excitation: np.ndarray,
    *,
    link: LinkSettings | None = None,
    bounds: Any = None,
    loop: Any = None,
    joint: int = 0,
    metadata: dict[str, str] | None = None,
    handle_sigint: bool = True,
) -> Log:
    """Play ``excitation`` (N m per 1 ms cycle) on ``joint`` through FRI and return the log.

    :class:`lbrtrack.identification.ExcitationController` runs in COMMANDING_ACTIVE (the
    other joints get 0 N m); a resync restarts the experiment from the measured position (a
    chirp log must be gap-free for the H1 estimate). The log's metadata says whether it
    completed (``completed = yes`` or ``no: <reason>``) and how the session ended.
    """
    from lbrtrack.identification.excitation import ExcitationController

    link = link or LinkSettings()
    controller = ExcitationController(excitation, joint=joint, bounds=bounds, loop=loop)
    client = ControllerClient(controller)
    seconds = len(controller.run.excitation) * 1e-3
    opened = _open_link(link, client, trace_seconds=seconds + link.connect_timeout + 5.0)
    session = opened.session
    try:
        outcome = _run_loop(
            opened,
            is_active=lambda: session.state.session_state == SessionState.COMMANDING_ACTIVE,
            done=lambda: controller.done,
            connect_timeout=link.connect_timeout,
            wall_limit=link.connect_timeout + seconds * 20.0 + 10.0,
            pace=False,
            handle_sigint=handle_sigint,
            end_on_dropout=True,
        )
    finally:
        opened.close()
    result = controller.result()
    stats = session.stats.summary()
    meta = dict(metadata or {})
    meta |= {
        "robot": "emulator (lockstep)" if opened.emulator is not None else str(link.robot),
        "fri_version": link.fri_version,
        "ended": outcome.reason,
        "resyncs": str(stats["resyncs"]),
        "missed": str(stats["missed"]),
    }
    if result.completed:
        meta["completed"] = "yes"
    else:
        why = result.reason or f"session ended early ({outcome.reason})"
        meta["completed"] = f"no: {why}"
    n = len(result.columns["t"])
    if n < 2:
        raise SessionError(
            f"the excitation recorded {n} rows ({outcome.reason}); no COMMANDING_ACTIVE?"
        )
    return make_log(result.columns, meta, sampling_tolerance=math.inf)


def quality_name(value: int) -> str:
    """Connection quality number -> name (status line)."""
    try:
        return ConnectionQuality(value).name
    except ValueError:
        return str(value)


def state_name(value: int) -> str:
    """Session state number -> name (status line)."""
    try:
        return SessionState(value).name
    except ValueError:
        return str(value)
