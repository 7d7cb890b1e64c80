"""Live FRI sessions: connect, wait for COMMANDING_ACTIVE, run, log, summarise.

- :func:`run_session` (``RunSettings`` -> :class:`~lbrtrack.live.summary.SessionResult`): a
  tracking controller on A1 following a trajectory (``run``) or a live target (``track``: source
  -> mapping -> conditioner in a :class:`TargetPump` thread -> :class:`LatestTarget` read by the
  loop), A2-A7 holding. :func:`run_tracking_session` is the same with the settings' fields as
  keyword arguments.
- :func:`run_excitation_session`: a chirp or torque steps through FRI with
  :class:`lbrtrack.identification.ExcitationController`; returns the experiment's
  :class:`lbrtrack.recording.Log`.

Connecting is :mod:`lbrtrack.live.link` (a robot at ``HOST[:PORT]``; the in-process emulator
through the harness passed in as ``LinkSettings(harness=...)``, which also supplies the ground
truth: the emulator's trace of A1's true link angle, and the *true* link error an external
tracker would measure); the settings are :mod:`lbrtrack.live.settings`; summaries
:mod:`lbrtrack.live.summary`.

Time: the log's ``t`` is robot time (sequence counter x send period). A lockstep emulator runs
as fast as the client answers; with a live target the loop paces itself to the wall clock
(``pace``) so that robot time and the target's local clock advance together.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.control.design import FSFDesign
from lbrtrack.control.runtime import (
    DEFAULT_CONTROLLER_SETTINGS,
    IIWA14_LIMITS,
    TrackingController,
    make_controller,
)
from lbrtrack.control.runtime.factory import DESIGN_CONTROLLERS
from lbrtrack.core.modes import (
    POSITION_MODE,
    SessionCommandMode,
    command_mode,
    is_position_mode,
)
from lbrtrack.core.vocabulary import EndReason
from lbrtrack.errors import ParameterError
from lbrtrack.fri.client import ClientConfig, ControllerClient, FriSession
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.live.client import (
    PositionClient,
    TrackingClient,
    build_controllers,
    guarded_limits,
)
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget
from lbrtrack.live.link import (
    DEFAULT_PORT,
    EMULATOR_NAMES,
    LinkSettings,
    SessionError,
    is_emulator,
    parse_robot,
)
from lbrtrack.live.loop import LIVE_SWITCH_INTERVAL_S as _LIVE_SWITCH_INTERVAL_S
from lbrtrack.live.loop import NativeBackend, PythonBackend, _use_native, choose_backend
from lbrtrack.live.outcome import LoopOutcome
from lbrtrack.live.plan import SessionPlan, run_plan, session_log, session_summary, write_outputs
from lbrtrack.live.result import A1Figures, SessionSummary, TargetFigures
from lbrtrack.live.settings import RunSettings, TargetSettings
from lbrtrack.live.summary import (
    SessionResult,
    controller_gains,
    quality_name,
    state_name,
    summarise,
)
from lbrtrack.live.version import version_used
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.params import JointParams
from lbrtrack.recording import Log, make_log
from lbrtrack.targets.status import TargetStatus

__all__ = [
    "DEFAULT_PORT",
    "DESIGN_CONTROLLERS",
    "EMULATOR_NAMES",
    "POSITION_MODE",
    "LinkSettings",
    "LoopOutcome",
    "RunSettings",
    "SessionError",
    "SessionResult",
    "TargetSettings",
    "is_emulator",
    "parse_robot",
    "quality_name",
    "run_excitation_session",
    "run_session",
    "run_tracking_session",
    "state_name",
    "summarise",
]

#: GIL switch interval (s) while a live target is pumped (kept here for callers).
LIVE_SWITCH_INTERVAL_S = _LIVE_SWITCH_INTERVAL_S


#: How a loop ends when the saturation watchdog tripped (the client stops replying).
WATCHDOG_END = EndReason.WATCHDOG.label


def _tabulated(trajectory: Any, run_s: float) -> Any:
    """The trajectory as both loops play it: tabulated at the 1 kHz send period over the run
    (:class:`~lbrtrack.trajectories.sampled.SampledTrajectory`, the native core's table), so
    that the Python path reads the same samples; evaluated at ``t - t_start`` instead, a sample
    that falls on a discontinuity of the jerk (a minimum-jerk start) would come out one cycle
    earlier or later with the last bit of the robot time."""
    from lbrtrack.live.native_loop import TABLE_MARGIN_S
    from lbrtrack.trajectories.sampled import SampledTrajectory

    if isinstance(trajectory, SampledTrajectory) or not hasattr(trajectory, "evaluate"):
        return trajectory
    period = ClientConfig.__dataclass_fields__["default_send_period_s"].default
    return SampledTrajectory.from_trajectory(trajectory, period, run_s + TABLE_MARGIN_S)


# --- tracking sessions -----------------------------------------------------------------


def _a1_controller(
    controller: str,
    params: JointParams,
    guard: GuardLimits,
    options: dict[str, Any] | None,
    design: FSFDesign | None,
    friction: LinkFriction | None,
    ripple: dict[str, Any] | None = None,
) -> TrackingController:
    """A1's controller running ``design`` (refused for controllers without FSF feedback) and,
    for the model-based one, the identified ``friction``; ``ripple`` holds its
    ``ripple``/``ripple_compensation`` arguments."""
    extra: dict[str, Any] = dict(options or {}) | dict(ripple or {})
    if friction is not None:
        extra["friction"] = friction
    settings = DEFAULT_CONTROLLER_SETTINGS.updated(extra)
    if design is None:
        limits = guarded_limits(guard)[0]
        return make_controller(controller, params, replace(settings, limits=limits))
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
    return make_controller(controller, params, replace(settings, limits=limits, design=design))


class _A1Feed:
    """The run state of A1's live target: the conditioner and its pump thread, started at the
    first cycle (from the measured link estimate), or with lockstep targets ticked on robot
    time between cycles, and the recorder of the received samples."""

    def __init__(self, desired: TargetSettings, latest: Any, open_s: float) -> None:
        from lbrtrack.targets import A1PointingMapping
        from lbrtrack.targets.sources.csv_source import SampleRecorder

        self.desired = desired
        self.latest = latest
        self.open_s = open_s
        self.mapping = desired.mapping if desired.mapping is not None else A1PointingMapping()
        self.recorder = SampleRecorder()
        self.pump: Any = None
        self.conditioner: Any = None
        self.source: Any = None
        self.next_tick = 0.0

    def cycle(self, client: Any) -> None:
        """Start the source, conditioner and pump once the robot is heard (``client.t > 0``);
        lockstep: then fold in the samples due and tick on robot time, every cycle."""
        conditioner = self.conditioner
        if conditioner is not None:
            if self.desired.lockstep:
                now = client.t
                for sample in self.source.pending(now):
                    self.recorder.add(sample, conditioner.add_sample(sample))
                if now >= self.next_tick - 1e-9:
                    conditioner.tick(now, self.source.status)
                    self.next_tick += conditioner.config.tick_period
            return
        if client.t > 0.0:
            from lbrtrack.targets import TargetConditioner, TargetPump

            self.source = source = self.desired.open(self.open_s)
            self.conditioner = TargetConditioner(
                self.mapping, self.desired.conditioning, output=self.latest,
                theta0=client.theta_l_est,
            )  # fmt: skip
            if self.desired.lockstep:
                if not hasattr(source, "pending"):
                    raise ParameterError("lockstep targets need a path source (synthetic, csv)")
                source.start(client.t)
                self.next_tick = client.t
                self.cycle(client)  # the first tick at once, as the pump's
                return
            self.pump = TargetPump(source, self.conditioner, on_sample=self.recorder.add).start()

    def stop(self) -> None:
        """Stop the pump thread."""
        if self.pump is not None:
            self.pump.stop()

    def stats(self) -> dict[str, Any] | None:
        """The conditioner's statistics (None if it never started)."""
        return self.conditioner.stats() if self.conditioner is not None else None


def _a1_controllers(
    settings: RunSettings, params7: tuple[JointParams, ...], position: bool
) -> tuple[tuple[TrackingController, ...], GuardLimits]:
    """The seven controllers of an A1 session (A1 follows with ``settings``' design and
    friction, A2-A7 hold; none in position mode) and the session's guard."""
    link = settings.link
    if position:
        guard = link.guard
        if guard == GuardLimits():  # the default 1 rad/s would clip A1's 85 deg/s
            guard = replace(guard, max_joint_velocity=tuple(v.velocity for v in IIWA14_LIMITS))
        return (), guard
    options = dict(settings.controller_options or {})
    ripple = {"ripple": settings.ripple, "ripple_compensation": settings.ripple_compensation}
    controllers = build_controllers(settings.controller, params7, link.guard, **ripple, **options)
    if settings.design is not None or settings.friction is not None:
        a1 = _a1_controller(
            settings.controller, params7[0], link.guard, options, settings.design,
            settings.friction, ripple,
        )  # fmt: skip
        controllers = (a1, *controllers[1:])
    return controllers, link.guard


def _a1_plan(
    settings: RunSettings,
    status: Callable[[TrackingClient, FriSession], None] | None,
    on_cycle: Callable[[TrackingClient], None] | None,
) -> tuple[SessionPlan, tuple[JointParams, ...], str, Any]:
    """The plan of an A1 session (module doc), A1's seven joint parameters, where A2-A7's came
    from, and the live target's feed (None for a trajectory)."""
    desired, link = settings.desired, settings.link
    lockstep = isinstance(desired, TargetSettings) and desired.lockstep
    if lockstep and not link.emulated:
        raise ParameterError("lockstep targets need the emulated link (--emulate)")
    backend = choose_backend(settings.native, on_cycle, stepped=lockstep)
    use_native = backend.native
    params7, other_source = settings.joint_params()
    position = is_position_mode(settings.controller)
    controllers, guard = _a1_controllers(settings, params7, position)
    live = isinstance(desired, TargetSettings)
    if live:
        run_s = 20.0 if settings.duration is None else float(settings.duration)
    elif not hasattr(desired, "sample"):
        raise ParameterError("desired must be a Trajectory or TargetSettings")
    elif settings.duration is None:
        run_s = float(getattr(desired, "duration", 0.0)) + settings.settle
    else:
        run_s = settings.duration
    if not (run_s > 0.0 and math.isfinite(run_s)):
        raise ParameterError(f"session duration must be > 0 s, got {run_s!r}")
    feed = None
    robot_clock: list[Any] = [None]  # lockstep targets: the client whose robot time they read
    if live:
        from lbrtrack.targets import LatestTarget

        if use_native:
            from lbrtrack.live.native_loop import NativeLatestTarget

            latest = NativeLatestTarget(math.nan)
        else:
            latest = LatestTarget(math.nan)
        clock = (lambda: robot_clock[0].t) if lockstep else time.monotonic
        desired_motion: AnchoredTrajectory | LiveTarget = LiveTarget(latest, clock)
    else:
        desired_motion = AnchoredTrajectory(_tabulated(desired, run_s))
    pace = (live and not lockstep) if settings.pace is None else settings.pace
    if live and link.emulated and link.emulator is None:
        harness = link.require_harness()
        template = harness.default_emulator(command_delay_cycles=harness.live_command_delay_cycles)
        link = replace(link, emulator=template)
    if live:
        feed = _A1Feed(desired, latest, run_s + link.connect_timeout + 5.0)
    capacity = round((run_s + link.connect_timeout + 5.0) / 1e-3) + 1000
    client: Any
    if use_native:
        from lbrtrack.live.native_loop import NativeTrackingSession

        def client(cfg: ClientConfig) -> Any:
            return NativeTrackingSession(
                cfg, desired_motion, controllers=None if position else controllers,
                params=params7 if position else None, blend=settings.blend, run_s=run_s,
                pace=pace, watchdog=settings.watchdog,
                robot_clock_offset=0.0 if lockstep else None,
            )  # fmt: skip

    elif position:
        client = PositionClient(
            params7, desired_motion, log_capacity=capacity, blend=settings.blend,
            **({"clock": clock} if lockstep else {}),
        )  # fmt: skip
    else:
        client = TrackingClient(
            controllers,
            desired_motion,
            log_capacity=capacity,
            blend=settings.blend,
            watchdog=settings.watchdog,
            **({"clock": clock} if lockstep else {}),
        )
    if not use_native:
        robot_clock[0] = client  # the Python client's robot time (the core reads its own)
    plan = SessionPlan(
        link=link,
        client=client,
        mode=command_mode(settings.controller),
        guard=guard,
        backend=backend,
        run_s=run_s,
        pace=pace,
        wall_limit=link.connect_timeout + (run_s * 1.5 + 5.0 if pace else run_s * 20.0 + 10.0),
        live=live,
        handle_sigint=settings.handle_sigint,
        feed=feed,
        on_cycle=on_cycle,
        status=status,
        status_period=settings.status_period,
        view=settings.view,
        view_description=_controller_description(settings.controller, params7, controllers),
        log_path=settings.log_path,
        log_header={
            "source": "lbrtrack track" if live else "lbrtrack run",
            "controller": settings.controller,
        },
    )
    return plan, params7, other_source, feed


def run_session(
    settings: RunSettings,
    *,
    status: Callable[[TrackingClient, FriSession], None] | None = None,
    on_cycle: Callable[[TrackingClient], None] | None = None,
) -> SessionResult:
    """Run ``settings.controller`` on A1 through FRI; A2-A7 hold.

    ``controller`` is a tracking controller name (torque mode) or ``"position-mode"`` (the
    robot's built-in position mode, :class:`~lbrtrack.live.client.PositionClient`; the
    emulator's arm then runs in position mode, the guard allows the data sheet's joint
    velocities). The session is a plan (:func:`_a1_plan`) run by the one loop
    (:func:`lbrtrack.live.plan.run_plan`).

    Parameters
    ----------
    settings : RunSettings
        What to run (:mod:`lbrtrack.live.settings`).
    status : callable, optional
        ``status(client, session)``, called from a separate thread every
        ``settings.status_period`` s (the status line).
    on_cycle : callable, optional
        ``on_cycle(client)``, called after every cycle from the loop thread (tests use it to
        inject faults; keep it cheap).

    Returns
    -------
    SessionResult
        The summary's ``"gains"`` are read back from the A1 controller that ran, ``"design"``
        is the design handed in, ``"friction"`` the model-based feedforward's friction and
        ``"other_params"`` where A2-A7 came from.
    """
    plan, params7, other_source, feed = _a1_plan(settings, status, on_cycle)
    run = run_plan(plan)
    client, controller, link = run.client, settings.controller, plan.link
    position = is_position_mode(controller)
    use_native = plan.backend.native
    metadata = {
        "source": "lbrtrack track" if plan.live else "lbrtrack run",
        "controller": controller,
        "params": params7[0].name,
        "other_params": other_source,
        "robot": "emulator (lockstep)" if run.opened.emulator is not None else str(link.robot),
        "fri_version": version_used(link.fri_version, run.session),
        "loop": "native" if use_native else "python",
        "ripple_compensation": "none" if position else settings.ripple_compensation,
        "target_codes": ", ".join(f"{int(c)}={c.label}" for c in TargetStatus),
    }
    emulator = run.opened.emulator
    if emulator is not None and emulator.config.pushes:
        metadata["pushes"] = "; ".join(
            f"{p.torque:g} N m on A{p.joint + 1} from {p.start:g} s for {p.duration:g} s"
            for p in emulator.config.pushes.pushes
        )
    log, _, truth = session_log(run, link, metadata)
    mapping = feed.mapping if feed is not None else None
    summary = session_summary(
        run, log, truth, native=use_native, tip_radius=getattr(mapping, "tip_radius", None)
    )
    target_stats = feed.stats() if feed is not None else None
    target = None
    if target_stats is not None:
        target = TargetFigures(
            target_stats["status"], target_stats["latency"], target_stats["counters"],
            run.pump_error,
        )  # fmt: skip
    elif plan.live and run.pump_error is not None:
        target = TargetFigures("no target", None, {}, run.pump_error)
    summary = replace(
        summary,
        a1=_a1_figures(client, settings, position, params7[0]),
        fri_version=metadata["fri_version"],
        target=target,
        other_params=other_source,
    )
    log, summary = write_outputs(
        log,
        summary,
        run,
        log_path=settings.log_path,
        stream_path=settings.stream_path,
        recorder=feed.recorder if feed is not None else None,
        controller=_controller_summary(controller, summary),
        target_stats=target_stats,
        stream_comment=f"lbrtrack track target stream ({getattr(settings.desired, 'source', '')})",
        mapping=mapping,
    )
    return SessionResult(
        log=log,
        summary=summary,
        client_stats=run.client_stats,
        emulator_stats=run.emulator_stats,
        truth=truth,
        target=target_stats,
        target_stream=feed.recorder if feed is not None else None,
        outcome=run.outcome,
        log_path=None if summary.log is None else Path(summary.log),
        stream_path=None if summary.target_stream is None else Path(summary.target_stream),
    )


def _a1_figures(
    client: Any,
    settings: RunSettings,
    position: bool,
    params7_a1: JointParams,
) -> A1Figures:
    """A1's controller: the gains read back, the design (on A1's joint ``params7_a1``) and its
    sampled loop, the friction and the ripple compensation that ran (none in position mode)."""
    if position:
        return A1Figures(None, None, None, None, None, "none", None)
    design = settings.design
    a1 = client.controllers[0]
    friction = getattr(a1, "friction", None)
    description = a1.describe()
    compensation = description.get("ripple_compensation", "none")
    return A1Figures(
        gains=controller_gains(a1),
        gains_other_joints=tuple(controller_gains(c) for c in client.controllers[1:]),
        design=_design_summary(design, params7_a1) if design else None,
        sampled_loop=_sampled_loop(a1),
        friction=friction.as_dict() if friction is not None else None,
        ripple_compensation=compensation,
        ripple=description.get("ripple") if compensation != "none" else None,
    )


def _controller_description(
    controller: str, params7: tuple[JointParams, ...], controllers: tuple
) -> dict[str, Any]:
    """What the live view's ``/controller`` channel says before the run: name, A1's joint and
    its gains (none in position mode)."""
    gains = controller_gains(controllers[0]) if controllers else None
    p = params7[0]
    joint = {"name": p.name, "Jc": p.Jc, "bc": p.bc, "Jl": p.Jl, "bl": p.bl, "K": p.K}
    return {"controller": controller, "params": joint, "gains": gains}


def _controller_summary(controller: str, summary: SessionSummary) -> dict[str, Any]:
    """The MCAP log's ``/controller`` message: the controller that ran, its gains and design."""
    a1 = summary.a1
    others = None if a1 is None or a1.gains_other_joints is None else list(a1.gains_other_joints)
    return {
        "controller": controller,
        "gains": summary.gains,
        "gains_other_joints": others,
        "design": None if a1 is None else a1.design,
        "friction": None if a1 is None else a1.friction,
        "other_params": summary.other_params,
    }


def run_tracking_session(
    controller: str,
    desired: Any,
    *,
    status: Callable[[TrackingClient, FriSession], None] | None = None,
    on_cycle: Callable[[TrackingClient], None] | None = None,
    **options: Any,
) -> SessionResult:
    """:func:`run_session` of ``RunSettings(controller, desired, **options)``.

    Parameters
    ----------
    controller, desired
        As :class:`RunSettings`.
    status, on_cycle
        As :func:`run_session`.
    **options
        Any other field of :class:`RunSettings` (``link``, ``params``, ``duration``, ...).

    Returns
    -------
    SessionResult
    """
    unknown = sorted(set(options) - set(RunSettings.__dataclass_fields__))
    if unknown:
        raise ParameterError(f"run_tracking_session: unknown option(s) {unknown}")
    return run_session(
        RunSettings(controller=controller, desired=desired, **options),
        status=status,
        on_cycle=on_cycle,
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
    native: bool | None = None,
    hold: tuple[float, float] | None = None,
) -> Log:
    """Play ``excitation`` (N m per 1 ms cycle) on ``joint`` through FRI and return the log.

    ``hold = (stiffness, damping)``: the other joints are held by a PD on their motor positions
    (:class:`~lbrtrack.identification.ExcitationController`; the Python loop). ``link``: where
    the robot is (an emulated link needs its harness); ``bounds``, ``loop``: the experiment's
    safety bounds and weak position loop; ``native``: the loop (None: the core when built);
    ``handle_sigint``: Ctrl-C ends the session cleanly.

    :class:`lbrtrack.identification.ExcitationController` runs in COMMANDING_ACTIVE (the
    other joints get 0 N m); a resync restarts the experiment from the measured position (a
    chirp log must be gap-free for the H1 estimate). The log's metadata says whether it
    completed (``completed = yes`` or ``no: <reason>``) and how the session ended.
    """
    from lbrtrack.identification.excitation import ExcitationController

    link = link or LinkSettings()
    controller = ExcitationController(excitation, joint=joint, bounds=bounds, loop=loop, hold=hold)
    seconds = len(controller.run.excitation) * 1e-3
    use_native = _use_native(native if hold is None else False, None)
    client: Any
    if use_native:
        from lbrtrack.live.native_loop import NativeExcitationSession

        def client(cfg: ClientConfig) -> Any:
            return NativeExcitationSession(cfg, controller)

        backend: Any = NativeBackend()
    else:
        client = ControllerClient(controller)
        backend = PythonBackend(finished=lambda: controller.done, end_on_dropout=True)
    plan = SessionPlan(
        link=link,
        client=client,
        mode=SessionCommandMode.TORQUE,
        guard=link.guard,
        backend=backend,
        run_s=seconds,
        pace=False,
        wall_limit=link.connect_timeout + seconds * 20.0 + 10.0,
        live=False,
        handle_sigint=handle_sigint,
    )
    run = run_plan(plan)
    session, outcome, opened = run.session, run.outcome, run.opened
    result = session.result() if use_native else controller.result()
    stats = run.client_stats
    meta = dict(metadata or {})
    meta |= {
        "robot": "emulator (lockstep)" if opened.emulator is not None else str(link.robot),
        "fri_version": version_used(link.fri_version, session),
        "ended": outcome.reason,
        "loop": "native" if use_native else "python",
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


def _sampled_loop(controller: Any) -> dict[str, Any]:
    """A1's sampled loop with the gains it ran: poles and margins (control.zdesign)."""
    from lbrtrack.control.gains import FSFGains
    from lbrtrack.control.zdesign import sampled_loop_report

    gains = FSFGains(controller.Cp, controller.Cd, controller.Ct, controller.Cu)
    return sampled_loop_report(controller.params, gains).as_dict()


def _design_summary(design: Any, params: Any) -> dict[str, Any]:
    """The design's name, poles, gains, sampled-loop poles and margins (control.fsf)."""
    from lbrtrack.control.fsf import design_summary

    return design_summary(design, params)
