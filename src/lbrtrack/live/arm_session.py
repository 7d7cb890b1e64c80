"""A live run in which the whole arm follows the hand (``lbrtrack track --arm``).

:func:`run_arm_session` is :func:`lbrtrack.live.session.run_session` for seven tracking joints:
the source and an :class:`~lbrtrack.targets.arm.ArmTargetConditioner` (task-space filter,
differential IK at the target rate) run in an :class:`~lbrtrack.targets.arm.ArmTargetPump`
thread and publish seven :class:`~lbrtrack.targets.LatestTarget`; the loop reads them without
waiting. The torque-mode controllers run on the native core when it is available
(:class:`~lbrtrack.live.native_loop.NativeArmTrackingSession`: seven seqlock slots, the gravity
view computed in the loop), else, with ``LBRTRACK_PYTHON_PATH=1`` or ``native=False``, on the
Python reference (:class:`~lbrtrack.live.arm.ArmTrackingClient`); ``position-mode`` likewise
(:class:`~lbrtrack.live.native_loop.NativeArmPositionSession`, or
:class:`~lbrtrack.live.arm.ArmPositionClient` on the Python path). With lockstep targets the
native session is stepped from the Python thread, one socket cycle at a time, so that the
conditioner ticks on robot time between cycles.

The summary adds ``"arm"``: the flange against the hand's offset point (``max_flange_m``,
``rms_flange_m``, after ``settle_s``) when the hand's path is known (the synthetic hands), the
flange against its own target (``*_flange_target_m``), the workspace clamp and the IK statuses.
On the emulator the flange is computed from its ground truth, the seven true link positions
(``flange_from``); against a robot from the eq. 3 link estimates of the seven joints
(``*_flange_est_m`` always).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.control.runtime import IIWA14_LIMITS
from lbrtrack.control.runtime.schedule import SCHEDULE_MODES
from lbrtrack.core.modes import command_mode, is_position_mode
from lbrtrack.core.vocabulary import TargetCode
from lbrtrack.errors import DesignError, ParameterError
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.fri.rt import RealtimeOptions
from lbrtrack.live.arm import ArmPositionClient, ArmTrackingClient
from lbrtrack.live.client import build_controllers
from lbrtrack.live.desired import LiveTarget
from lbrtrack.live.loop import choose_backend
from lbrtrack.live.plan import SessionPlan, run_plan, session_log, session_summary, write_outputs
from lbrtrack.live.result import ArmConditionerFigures, ArmFigures, ArmHandFigures, ArmSession
from lbrtrack.live.session import _controller_description
from lbrtrack.live.settings import RunSettings, TargetSettings
from lbrtrack.live.summary import SessionResult, controller_gains
from lbrtrack.model.params import JointParams
from lbrtrack.recording import make_log

__all__ = [
    "ACCELERATION_FEEDFORWARD_CONTROLLERS",
    "ACCELERATION_FEEDFORWARD_MODES",
    "ARM_START_POSE",
    "RATE_SMOOTHING_CONTROLLERS",
    "RATE_SMOOTHING_HZ",
    "ArmTargetSettings",
    "arm_conditioning",
    "flange_errors",
    "run_arm_session",
    "scheduled_params",
]

#: The emulated arm's start pose (rad): the flange pointing down at (0.59, 0, 0.375) m, 0.10 m
#: above the middle of the 3D synthetic hand's box.
ARM_START_POSE = (0.0, 0.6201, 0.0, -1.4767, 0.0, 1.0449, 0.0)


@dataclass(frozen=True)
class ArmTargetSettings:
    """What the arm's target pipeline needs beyond :class:`~lbrtrack.live.settings.TargetSettings`.

    Attributes:
        robot_model: ``--robot-model`` (kinematics, joint ranges, speeds).
        conditioning: :class:`~lbrtrack.targets.arm.ArmConditioningConfig` (default settings:
            the flange 0.10 m above the hand).
        ik: :class:`~lbrtrack.targets.ik.IKConfig` (default: the robot's ranges, 95 % of its
            rated speeds, the start pose as the null-space rest posture).
        workspace: :class:`~lbrtrack.targets.ik.Workspace` (default the iiwa's).
        start_pose: the emulated arm's initial joint positions, rad.
        settle_s: seconds after the start of commanding left out of the flange figures.
        dynamics: the emulated arm's link dynamics, ``"coupled"`` (rigid-body, with the
            robot's gravity compensation) or ``"independent"`` (seven single joints).
        payload_mass, payload_com: the tool on the emulated arm (kg; m, flange frame).
        load_error: relative error of the load data the emulated robot compensates with.
        schedule: the gains on the pose (``SCHEDULE_MODES``): ``"live"`` (default) each
            joint's FSF gains and feedforward inertia follow ``Jl = M(q)[i, i]`` every cycle
            of the run, at the pose of the coming sample from the eq. 3 link estimates
            (:mod:`lbrtrack.control.runtime.schedule`, in the native loop too); ``"start"``
            placed once on ``M(q)`` at the start pose; ``"off"`` the parameters' own design.
            A joint whose link is lighter than its motor, or whose poles cannot be placed,
            keeps its parameters' design in both (``True``/``False``: ``"start"``/``"off"``).
        gravity_view: the controllers see the gravity-free joint torques
            (:class:`~lbrtrack.live.arm.ArmTrackingClient`, the load data of
            ``payload_mass``/``payload_com`` with ``load_error``).
        lockstep: drive the source and the conditioner from the loop on the robot clock
            instead of a thread on the wall clock (an emulated link and a path source:
            deterministic, as fast as the lockstep emulator).
    """

    robot_model: str = "iiwa14"
    conditioning: Any = None
    ik: Any = None
    workspace: Any = None
    start_pose: tuple[float, ...] = ARM_START_POSE
    settle_s: float = 1.0
    dynamics: str = "coupled"
    payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    load_error: float = 0.0
    schedule: str | bool = "live"
    gravity_view: bool = True
    lockstep: bool = False


def scheduled_params(
    controller: str, params: Sequence[JointParams], mass_matrix: np.ndarray
) -> tuple[JointParams, ...]:
    """Each joint's ``params`` with ``Jl = M[i, i]`` (``mass_matrix``, kg m^2) where the link
    is at least as heavy as the controlled motor (``M[i, i] >= Jc``) and ``controller``'s
    design can be placed there.

    A wrist joint whose link is lighter than its motor needs positive torque feedback
    (``1 + Ct < 0``) to reach the default poles, and such a loop is fragile to an inertia
    error: with a 2 kg tool and 20 % load-data error, A6 placed on the load data's ``M[5, 5]``
    hunted by 0.5 rad RMS. Those joints keep their own parameters' (heavier, stabler) design.
    """
    from lbrtrack.control.runtime import make_controller

    out = []
    for i, p in enumerate(params):
        jl = float(mass_matrix[i, i])
        if jl < p.Jc:
            out.append(p)
            continue
        scheduled = replace(p, Jl=jl, name=f"{p.name}@M(q)")
        try:
            make_controller(controller, scheduled)
        except (DesignError, ParameterError):
            scheduled = p
        out.append(scheduled)
    return tuple(out)


#: ``--acceleration-feedforward`` values: ``auto`` turns it on for the controllers in
#: :data:`ACCELERATION_FEEDFORWARD_CONTROLLERS`, ``on`` and ``off`` for every controller.
ACCELERATION_FEEDFORWARD_MODES = ("auto", "on", "off")
#: The controllers the arm targets' acceleration helps (lockstep, 10 s of the hand: model-based
#: 9.87 / 3.19 -> 8.69 / 2.57 mm max / RMS flange, fsf 18.8 / 5.63 -> 16.5 / 5.23 mm). The two
#: PD laws feed ``Jl q''`` forward into a motor PD with no torque feedback (pd-stiffness also
#: into its motor set point), so the 4 ms steps of the acceleration reach the motor: 11.8 ->
#: 13.2 mm (pd-stiffness) and 12.3 -> 14.7 mm (pd) max; they run without it (``docs/arm.md``).
ACCELERATION_FEEDFORWARD_CONTROLLERS = frozenset({"fsf", "fsf-aggressive", "model-based"})
#: The smoothing of the hand prediction's per-sample corrections that goes with it, Hz.
ACCELERATION_SMOOTHING_HZ = 5.0
#: The triple pole of the jerk-limited follower between the IK and the loop that goes with
#: it, Hz (:attr:`lbrtrack.targets.arm.ArmConditioningConfig.follower_hz`).
ARM_FOLLOWER_HZ = 10.0
#: The PD laws' rate-only targets: the hand prediction's per-sample corrections smoothed at
#: this triple pole, Hz. Their joint targets' rate steps at each 4 ms tick reach the command
#: as ``Cd dv``; smoothed, ``demo --arm --quick`` pd (seed 0 / 1, native): slew-limited
#: cycles A2 1725 -> 824 / 1671 -> 730, A4 1789 -> 921 / 1200 -> 437, 15-32 Hz command
#: halved, flange RMS 3.75 -> 3.45 / 4.12 -> 3.88 mm (3 Hz: max 14.7 mm on seed 0, 10 Hz:
#: worse than none; ``docs/arm.md``). The position mode keeps its targets unsmoothed (its max
#: 29.0 -> 36.9 mm with it).
RATE_SMOOTHING_HZ = 5.0
#: The controllers that get :data:`RATE_SMOOTHING_HZ` when they run without the acceleration
#: feedforward.
RATE_SMOOTHING_CONTROLLERS = frozenset({"pd", "pd-stiffness"})


def arm_conditioning(controller: str, acceleration_feedforward: str = "auto", **fields: Any) -> Any:
    """The arm conditioner's settings for ``controller`` (``track --arm``, ``demo --arm``).

    Args:
        controller: the run's controller (or ``position-mode``).
        acceleration_feedforward: ``auto``, ``on`` or ``off``
            (:data:`ACCELERATION_FEEDFORWARD_MODES`); when on, the joint targets carry their
            acceleration, the hand prediction is smoothed at
            :data:`ACCELERATION_SMOOTHING_HZ` and the joint targets pass the jerk-limited
            follower at :data:`ARM_FOLLOWER_HZ` (bounded acceleration and jerk: the start of
            commanding on them stays within the controllers' reference bounds); when off,
            the PD laws' (:data:`RATE_SMOOTHING_CONTROLLERS`) hand prediction is smoothed
            at :data:`RATE_SMOOTHING_HZ` (rate-only targets).
        fields: other :class:`~lbrtrack.targets.arm.ArmConditioningConfig` fields (``offset``).
    """
    from lbrtrack.targets.arm import ArmConditioningConfig

    if acceleration_feedforward not in ACCELERATION_FEEDFORWARD_MODES:
        raise ParameterError(
            f"acceleration feedforward: expected one of {list(ACCELERATION_FEEDFORWARD_MODES)},"
            f" got {acceleration_feedforward!r}"
        )
    on = acceleration_feedforward == "on" or (
        acceleration_feedforward == "auto" and controller in ACCELERATION_FEEDFORWARD_CONTROLLERS
    )
    if on:
        fields = {
            "acceleration_feedforward": True,
            "smoothing_hz": ACCELERATION_SMOOTHING_HZ,
            "follower_hz": ARM_FOLLOWER_HZ,
        } | fields
    elif controller in RATE_SMOOTHING_CONTROLLERS:
        fields = {"smoothing_hz": RATE_SMOOTHING_HZ} | fields
    return ArmConditioningConfig(**fields)


def _schedule_mode(value: str | bool) -> str:
    if value is True:
        return "start"
    if value is False:
        return "off"
    if value not in SCHEDULE_MODES:
        raise ParameterError(
            f"ArmTargetSettings.schedule: expected one of {list(SCHEDULE_MODES)}, got {value!r}"
        )
    return str(value)


def _live_schedule(
    controller: str,
    params: Sequence[JointParams],
    controllers: Sequence[Any],
    dyn: Any,
    robot: Any,
    start_pose: Sequence[float],
    options: dict[str, Any],
) -> Any:
    """The live gain schedule of the run's controllers (their pole set and filter cut-off)."""
    from lbrtrack.control.fsf import DEFAULT_DESIGN_CUTOFF_HZ
    from lbrtrack.control.gains import PAPER_FSF_AGGRESSIVE_POLES_HZ, PAPER_FSF_POLES_HZ
    from lbrtrack.control.runtime.schedule import build_arm_schedule

    if controller == "fsf-aggressive":
        poles = options.get("aggressive_poles_hz", PAPER_FSF_AGGRESSIVE_POLES_HZ)
    else:
        poles = options.get("fsf_poles_hz", PAPER_FSF_POLES_HZ)
    return build_arm_schedule(
        controller,
        params,
        controllers,
        dyn.mass_matrix,
        start_pose,
        robot.position_max,
        poles_hz=poles,
        design_cutoff_hz=options.get("design_cutoff_hz", DEFAULT_DESIGN_CUTOFF_HZ),
    )


def _schedule_summary(mode: str, schedule: Any, client: Any, position: bool) -> dict[str, Any]:
    """The summary's ``"schedule"``: the mode, per joint what it ran, the cycles that set or
    kept the gains (live)."""
    if position:
        return {"mode": "none (position mode)"}
    out: dict[str, Any] = {"mode": mode}
    if schedule is None:
        return out
    out["joints"] = schedule.describe()
    live = getattr(client, "live_schedule", None)
    if live is not None:
        out["updates"], out["held"], jl = live.updates, live.held, live.jl
    else:
        state = client.schedule_state()
        out["updates"], out["held"], jl = state["updates"], state["held"], state["jl"]
    out["jl_last"] = [float(v) for v in jl]
    return out


def flange_errors(
    kinematics: Any, q: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Flange positions (n, 3) at joint rows ``q`` (n, 7, rad) and their distances to ``points``
    (m), by ``kinematics`` (an ``ArmDynamics``: ``flange_pose(q)``)."""
    flange = np.array([kinematics.flange_pose(row)[:3, 3] for row in q]).reshape(-1, 3)
    return flange, np.linalg.norm(flange - np.asarray(points).reshape(-1, 3), axis=1)


def _error_stats(err: np.ndarray) -> dict[str, float]:
    if err.size == 0:
        return {"max": math.nan, "rms": math.nan}
    return {"max": float(np.max(err)), "rms": float(np.sqrt(np.mean(err**2)))}


def python_thread_realtime(options: RealtimeOptions) -> RealtimeOptions | None:
    """Scheduling for a real-time arm session's Python threads (the hand's thread with the
    conditioner and the IK, the thread that polls the loop, the in-process emulator) when the
    loop asks for SCHED_FIFO: one priority below the loop's, no CPU pinning, the garbage
    collector left alone; None when the loop runs without SCHED_FIFO."""
    if options.fifo_priority is None:
        return None
    return RealtimeOptions(fifo_priority=max(1, int(options.fifo_priority) - 1), hold_gc=False)


def _thread_reports(pump: Any, main: Any, emulator: Any) -> dict[str, Any]:
    """What the Python threads' scheduling took (``RealtimeReport.as_dict`` each, or None)."""

    def as_dict(report: Any) -> dict[str, Any] | None:
        return report.as_dict() if report is not None else None

    return {
        "target_thread": as_dict(getattr(pump, "realtime_report", None)),
        "poll_thread": as_dict(main),
        "emulator": as_dict(getattr(emulator, "realtime_report", None)),
    }


class _ArmFeed:
    """The run state of the arm's live targets: the source, the arm conditioner (differential
    IK per tick) in its pump thread, or ticked on robot time between cycles with lockstep
    targets, and the recorder of the received hand samples (the target stream)."""

    def __init__(
        self,
        desired: TargetSettings,
        arm: ArmTargetSettings,
        dyn: Any,
        latest: tuple[Any, ...],
        ik: Any,
        open_s: float,
        thread_rt: RealtimeOptions | None,
    ) -> None:
        from lbrtrack.targets.arm import ArmConditioningConfig
        from lbrtrack.targets.sources.csv_source import SampleRecorder

        self.desired, self.arm, self.dyn, self.latest, self.ik = desired, arm, dyn, latest, ik
        self.open_s, self.thread_rt = open_s, thread_rt
        self.conditioning = arm.conditioning or ArmConditioningConfig()
        self.recorder = SampleRecorder()
        self.pump: Any = None
        self.conditioner: Any = None
        self.source: Any = None
        self.next_tick = 0.0

    def cycle(self, client: Any) -> None:
        """Lockstep: fold in the samples due and tick on robot time; else start the pump once
        the robot is heard (``client.t > 0``), from the measured link estimates."""
        from lbrtrack.targets.arm import ArmTargetConditioner, ArmTargetPump

        lockstep, conditioner = self.arm.lockstep, self.conditioner
        if lockstep and conditioner is not None:
            now = client.t
            for sample in self.source.pending(now):
                self.recorder.add(sample, conditioner.add_sample(sample))
            if now >= self.next_tick - 1e-9:
                conditioner.tick(now, self.source.status)
                self.next_tick += self.conditioning.tick_period
            return
        if conditioner is None and client.t > 0.0:
            self.source = source = self.desired.open(self.open_s)
            self.conditioner = ArmTargetConditioner(
                self.dyn, client.link_estimates, self.conditioning, ik=self.ik,
                workspace=self.arm.workspace, outputs=self.latest,
            )  # fmt: skip
            if lockstep:
                if not hasattr(source, "pending"):
                    raise ParameterError("lockstep targets need a path source (synthetic, csv)")
                source.start(client.t)
                self.next_tick = client.t
            else:
                self.pump = ArmTargetPump(
                    source, self.conditioner, realtime=self.thread_rt, on_sample=self.recorder.add
                ).start()

    def stop(self) -> None:
        """Stop the pump thread."""
        if self.pump is not None:
            self.pump.stop()

    def stats(self) -> dict[str, Any] | None:
        """The conditioner's statistics (None if it never started)."""
        return self.conditioner.stats() if self.conditioner is not None else None


def _arm_link(link: Any, arm: ArmTargetSettings, robot: Any, thread_rt: Any) -> Any:
    """An emulated link's emulator made the arm of these settings (its dynamics, tool and
    start pose), in the link's emulator template when it has one; a robot's link unchanged."""
    if not link.emulated:
        return link
    harness = link.require_harness()
    made = harness.default_emulator(
        command_delay_cycles=harness.live_command_delay_cycles,
        arm_dynamics=arm.dynamics,
        robot_model=robot.name,
        payload_mass=arm.payload_mass,
        payload_com=arm.payload_com,
        load_error=arm.load_error,
    )
    template = link.emulator or made
    arm_cfg = replace(made.arm, initial_position=arm.start_pose, seed=template.arm.seed)
    emulator_rt = template.realtime
    if emulator_rt is None and thread_rt is not None:
        # the in-process emulator is the robot: when it falls behind the wall clock the
        # emulated arm stops while the hand moves on (docs/arm.md, loaded machine)
        emulator_rt = replace(thread_rt, hold_gc=True)
    return replace(
        link, emulator=replace(template, arm=arm_cfg, trace_arm=True, realtime=emulator_rt)
    )


def _arm_client(
    settings: RunSettings,
    arm: ArmTargetSettings,
    dyn: Any,
    robot: Any,
    feeds: tuple[LiveTarget, ...],
    guard: GuardLimits,
    params7: tuple[JointParams, ...],
    *,
    native: bool,
    run_s: float,
    pace: bool,
    capacity: int,
    clock: Any,
) -> tuple[Any, tuple[Any, ...], Any, str, tuple[JointParams, ...]]:
    """The arm session's client (a native factory or the Python client), its controllers
    (none in position mode), the live gain schedule (or None), its mode and the joints."""
    controller, lockstep = settings.controller, arm.lockstep
    schedule_mode = _schedule_mode(arm.schedule)
    loop = {"blend": settings.blend, "run_s": run_s, "pace": pace and not lockstep}
    loop["robot_clock_offset"] = 0.0 if lockstep else None
    if is_position_mode(controller):
        if native:
            from lbrtrack.live.native_loop import NativeArmPositionSession

            def factory(cfg: Any) -> NativeArmPositionSession:
                return NativeArmPositionSession(cfg, feeds, params=params7, **loop)

            return factory, (), None, schedule_mode, params7
        client = ArmPositionClient(
            params7, feeds, log_capacity=capacity, blend=settings.blend, clock=clock
        )
        return client, (), None, schedule_mode, params7
    options = dict(settings.controller_options or {})
    if schedule_mode == "live" and options.get("design_method") is None:
        # a live schedule is placed in continuous time (lbrtrack.control.scheduling)
        options["design_method"] = "filter-aware"
    own_params = params7
    if schedule_mode != "off":
        params7 = scheduled_params(controller, params7, dyn.mass_matrix(arm.start_pose))
    controllers = build_controllers(controller, params7, guard, **options)
    schedule = None
    if schedule_mode == "live":
        schedule = _live_schedule(
            controller, own_params, controllers, dyn, robot, arm.start_pose, options
        )
    if native:
        from lbrtrack.live.native_loop import NativeArmTrackingSession

        def factory(cfg: Any) -> NativeArmTrackingSession:  # type: ignore[misc]
            return NativeArmTrackingSession(
                cfg, feeds, controllers=controllers,
                gravity_rows=dyn.link_rows() if arm.gravity_view else None,
                gravity=dyn.gravity_constant, schedule=schedule, schedule_rows=dyn.link_rows(),
                watchdog=settings.watchdog, **loop,
            )  # fmt: skip

        return factory, controllers, schedule, schedule_mode, params7
    client = ArmTrackingClient(
        controllers, feeds, gravity=dyn.gravity if arm.gravity_view else None,
        schedule=schedule, mass_diagonal=lambda q: np.diag(dyn.mass_matrix(np.asarray(q))),
        log_capacity=capacity, blend=settings.blend, clock=clock,
    )  # fmt: skip
    client.watchdog = settings.watchdog
    return client, controllers, schedule, schedule_mode, params7


def run_arm_session(
    settings: RunSettings,
    arm: ArmTargetSettings | None = None,
    *,
    status: Any = None,
) -> SessionResult:
    """Run ``settings.controller`` on all seven joints following ``settings.desired`` (a live
    target) through the arm's differential IK (module doc): a plan run by the one loop
    (:func:`lbrtrack.live.plan.run_plan`), with the live view (``settings.view``), the status
    line (``status(client, session)``) and the target stream as an A1 session has them."""
    from lbrtrack.model.rigid import ArmDynamics, Payload
    from lbrtrack.model.robot import load_robot_model
    from lbrtrack.targets import LatestTarget
    from lbrtrack.targets.ik import IKConfig

    arm = arm or ArmTargetSettings()
    desired = settings.desired
    if not isinstance(desired, TargetSettings):
        raise ParameterError("the arm follows a live target (--source), not a trajectory")
    if settings.design is not None or settings.friction is not None:
        raise ParameterError("an A1 design or friction does not apply to the arm's seven joints")
    robot = load_robot_model(arm.robot_model)
    # the load data the controllers hold: the tool as configured, off by the load error
    load = Payload(arm.payload_mass, tuple(arm.payload_com)).scaled(arm.load_error)
    dyn = ArmDynamics(robot, payload=load)
    controller, link, lockstep = settings.controller, settings.link, arm.lockstep
    run_s = 20.0 if settings.duration is None else float(settings.duration)
    if not (run_s > 0.0 and math.isfinite(run_s)):
        raise ParameterError(f"session duration must be > 0 s, got {run_s!r}")
    params7, other_source = settings.joint_params()
    _schedule_mode(arm.schedule)
    position = is_position_mode(controller)
    backend = choose_backend(settings.native, stepped=lockstep)
    guard = link.guard
    if position and guard == GuardLimits():
        guard = replace(guard, max_joint_velocity=tuple(v.velocity for v in IIWA14_LIMITS))
    if lockstep and not link.emulated:
        raise ParameterError("lockstep targets need the emulated link (--emulate)")
    robot_clock: list[Any] = [None]
    thread_rt = None if lockstep else python_thread_realtime(link.realtime)

    def clock() -> float:
        return robot_clock[0].t if lockstep else time.monotonic()

    if backend.native:
        from lbrtrack.live.native_loop import NativeLatestTarget

        latest = tuple(NativeLatestTarget(math.nan) for _ in range(7))
    else:
        latest = tuple(LatestTarget(math.nan) for _ in range(7))
    feeds = tuple(LiveTarget(x, clock) for x in latest)
    link = _arm_link(link, arm, robot, thread_rt)
    capacity = round((run_s + link.connect_timeout + 5.0) / 1e-3) + 1000
    pace = (not lockstep) if settings.pace is None else settings.pace
    client, controllers, schedule, schedule_mode, params7 = _arm_client(
        settings, arm, dyn, robot, feeds, guard, params7, native=backend.native, run_s=run_s,
        pace=pace, capacity=capacity, clock=clock,
    )  # fmt: skip
    if not backend.native:
        robot_clock[0] = client  # the Python client's robot time is the lockstep clock
    ik = arm.ik or IKConfig.for_robot(robot, q_rest=tuple(arm.start_pose))
    feed = _ArmFeed(desired, arm, dyn, latest, ik, run_s + link.connect_timeout + 5.0, thread_rt)
    plan = SessionPlan(
        link=link,
        client=client,
        mode=command_mode(controller),
        guard=guard,
        backend=backend,
        run_s=run_s,
        pace=pace,
        # paced: robot time is the wall clock; lockstep: as fast as the emulated arm steps
        wall_limit=link.connect_timeout + (run_s * 20.0 + 10.0 if lockstep else run_s * 1.5 + 5.0),
        live=True,
        handle_sigint=settings.handle_sigint
        and threading.current_thread() is threading.main_thread(),
        feed=feed,
        status=status,
        status_period=settings.status_period,
        view=settings.view,
        view_description=_controller_description(controller, params7, controllers),
        # this thread polls the loop and holds the GIL at times: below the hand's thread it
        # would stall it (and the in-process emulator) on a loaded machine
        thread_rt=thread_rt,
        log_path=settings.log_path,
        log_header={"source": "lbrtrack track --arm", "controller": controller},
    )
    run = run_plan(plan)
    return _arm_result(
        run, plan, settings, arm, dyn, feed, controllers, schedule, schedule_mode,
        params7, other_source, robot.name,
    )  # fmt: skip


def _arm_result(
    run: Any,
    plan: SessionPlan,
    settings: RunSettings,
    arm: ArmTargetSettings,
    dyn: Any,
    feed: _ArmFeed,
    controllers: tuple[Any, ...],
    schedule: Any,
    schedule_mode: str,
    params7: tuple[JointParams, ...],
    other_source: str,
    robot_name: str,
) -> SessionResult:
    """The arm session's log (with the emulator's seven true link positions), summary (the
    common figures, the gains, the schedule, the flange errors), outputs and result."""
    position = is_position_mode(settings.controller)
    client, link = run.client, plan.link
    metadata = {
        "source": "lbrtrack track --arm",
        "controller": settings.controller,
        "params": params7[0].name,
        "other_params": other_source,
        "robot": "emulator (lockstep)" if run.opened.emulator is not None else str(link.robot),
        "robot_model": robot_name,
        "fri_version": link.fri_version,
        "loop": "native" if plan.backend.native else "python",
    }
    log, columns, truth = session_log(run, link, metadata)
    true_q = (
        align_arm_truth(columns["t"], run.arm_trace, run.opened.period_guess)
        if run.arm_trace is not None
        else None
    )
    if true_q is not None:
        for i in range(7):
            columns[f"theta_l_true_{i + 1}"] = true_q[:, i]
        log = make_log(columns, log.metadata, sampling_tolerance=math.inf)
    summary = session_summary(run, log, truth, native=plan.backend.native)
    figures = _arm_summary(
        log, dyn, feed.source, feed.conditioner, feed.conditioning, arm, truth, true_q
    )
    reports = None
    if plan.thread_rt is not None:
        reports = _thread_reports(feed.pump, run.main_report, run.opened.emulator)
    gains = None if position else controller_gains(controllers[0])
    summary = replace(
        summary,
        arm_gains=gains,
        arm_session=ArmSession(
            _schedule_summary(schedule_mode, schedule, client, position), figures, reports
        ),
        other_params=other_source,
    )
    target_stats = feed.stats()
    log, summary = write_outputs(
        log,
        summary,
        run,
        log_path=settings.log_path,
        stream_path=settings.stream_path,
        recorder=feed.recorder,
        controller={"controller": settings.controller, "gains": gains},
        target_stats=target_stats,
        stream_comment=f"lbrtrack track --arm target stream ({settings.desired.source})",
    )
    return SessionResult(
        log=log,
        summary=summary,
        client_stats=run.client_stats,
        emulator_stats=run.emulator_stats,
        truth=truth,
        target=target_stats,
        target_stream=feed.recorder,
        outcome=run.outcome,
        log_path=None if summary.log is None else Path(summary.log),
        stream_path=None if summary.target_stream is None else Path(summary.target_stream),
    )


def arm_columns(log: Any) -> tuple[np.ndarray, np.ndarray]:
    """The seven joints' eq. 3 link estimates and targets (n, 7) of an arm session's log, rad."""
    est = np.column_stack(
        [log.column("theta_l_est")] + [log.column(f"theta_l_est_{i}") for i in range(2, 8)]
    )
    des = np.column_stack(
        [log.column("theta_l_des")] + [log.column(f"theta_l_des_{i}") for i in range(2, 8)]
    )
    return est, des


def align_arm_truth(
    log_t: np.ndarray, trace: dict[str, np.ndarray], period: float
) -> np.ndarray | None:
    """The emulator's seven true link positions (n, 7, rad) at the log's rows (robot time
    ``t`` is the trace's ``t - period``, as :meth:`lbrtrack.fri.link.EmulatorHarness.align_truth`);
    None when the trace is empty."""
    tt = trace["t"]
    if tt.size == 0:
        return None
    idx = np.clip(np.searchsorted(tt, log_t - period - 0.25 * period), 0, tt.size - 1)
    return np.column_stack([trace[f"theta_l_true_{i}"][idx] for i in range(1, 8)])


def _arm_summary(
    log: Any,
    dyn: Any,
    source: Any,
    conditioner: Any,
    conditioning: Any,
    arm: ArmTargetSettings,
    truth: dict[str, np.ndarray] | None,
    true_q: np.ndarray | None = None,
) -> ArmFigures | None:
    """The arm's flange figures after the settling time (None: the arm never commanded)."""
    active = log.column("active") > 0.5
    t = log.t
    if not np.any(active):
        return None
    t0 = t[active][0]
    keep = active & (t >= t0 + arm.settle_s)
    est, des = arm_columns(log)
    _, to_target = flange_errors(
        dyn, est[keep], np.array([dyn.flange_pose(q)[:3, 3] for q in des[keep]])
    )
    target_stats = _error_stats(to_target)
    hand = _hand_figures(log, dyn, source, conditioning, est, keep, true_q)
    a1_rms = None
    if truth is not None and np.any(keep):
        d = truth["theta_l_true"][keep] - est[keep, 0]
        a1_rms = float(np.sqrt(np.mean(d**2)))
    cond = None
    if conditioner is not None:
        st = conditioner.stats()
        cond = ArmConditionerFigures(
            st["clamped_ticks"], st["acceleration_limited_ticks"], st["max_clamped_by_m"],
            st["status"],
        )  # fmt: skip
    codes = log.column("target")[keep].astype(int)
    return ArmFigures(
        robot_model=dyn.robot.name,
        max_flange_target_m=target_stats["max"],
        rms_flange_target_m=target_stats["rms"],
        offset_m=tuple(conditioning.offset),
        acceleration_feedforward=conditioning.acceleration_feedforward,
        smoothing_hz=conditioning.smoothing_hz,
        hand=hand,
        a1_estimate_rms_rad=a1_rms,
        conditioner=cond,
        limited_share=float(np.mean(codes == TargetCode.LIMITED)) if codes.size else 0.0,
    )


def _hand_figures(
    log: Any,
    dyn: Any,
    source: Any,
    conditioning: Any,
    est: np.ndarray,
    keep: np.ndarray,
    true_q: np.ndarray | None,
) -> ArmHandFigures | None:
    """The flange against the hand's offset point when the source knows its path (the
    synthetic hand), from the eq. 3 estimates and, with the emulator, its truth; else None."""
    path = getattr(source, "path", None)
    t_start = getattr(source, "t_start", None)
    if path is None or t_start is None or not hasattr(path, "base_positions"):
        return None
    t_path = log.column("t_local")[keep] - t_start
    hand = path.base_positions(t_path, tremor=False) + np.array(conditioning.offset)
    _, err = flange_errors(dyn, est[keep], hand)
    est_stats = stats = _error_stats(err)
    flange_from = "eq. 3 link estimates"
    if true_q is not None:
        # the flange of the emulator's true link positions: what an external tracker sees
        _, err = flange_errors(dyn, true_q[keep], hand)
        stats = _error_stats(err)
        flange_from = "emulator ground truth"
    return ArmHandFigures(
        max_flange_est_m=est_stats["max"],
        rms_flange_est_m=est_stats["rms"],
        flange_from=flange_from,
        max_flange_m=stats["max"],
        rms_flange_m=stats["rms"],
        hand_peak_speed_m_s=float(getattr(path, "peak_speed", math.nan)),
        source_t_start=float(t_start),
    )
