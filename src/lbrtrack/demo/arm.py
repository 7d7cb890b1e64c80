"""``lbrtrack demo --arm``: the whole arm follows a 3D hand on the emulated coupled arm.

The chain: the coupled seven-joint emulated arm (rigid-body links, the robot's gravity
compensation, a tool), the 3D synthetic hand through the emulated tracker's latency, the arm's
conditioner and differential IK, and one live session per controller (seven tracking joints,
each joint's gains placed on ``M(q)`` at the start pose) and for the built-in position mode
streaming the same joint targets; then the best torque controller again with the robot's load
data 20 % off. The flange is measured against the hand's offset point (the path the synthetic
hand really took), from the emulator's ground truth of the seven link positions. Beside it the
pole spread of A1, A2, A4 over a grid of poses with and without gain scheduling
(:func:`lbrtrack.control.scheduling.arm_pole_spread`).

First A2-A7 are identified, each at its chosen pose (:mod:`lbrtrack.demo.arm_identification`:
the rigid model's ``M(q)`` the prior of the link inertia), against the emulator's own
parameters, and the tracking sessions design A2-A7 on the identified ones.

Writes ``OUT/arm/index.html`` (3D paths of hand and flange, flange error over time per
controller, the tables) and returns the JSON-ready summary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lbrtrack.core.modes import POSITION_MODE, is_position_mode
from lbrtrack.demo.arm_identification import (
    IDENTIFICATION_HOLD_HZ,
    identification_hold,
    identification_link,
)
from lbrtrack.errors import ParameterError
from lbrtrack.fri.link import SessionError

if TYPE_CHECKING:
    from lbrtrack.live.result import SessionSummary

__all__ = [
    "ARM_DEMO_CONTROLLERS",
    "ArmDemoConfig",
    "ArmRun",
    "best_torque_run",
    "pose_grid",
    "run_arm_demo",
]

#: Controllers of ``demo --arm`` (torque mode) and the baseline.
ARM_DEMO_CONTROLLERS = ("pd", "pd-stiffness", "fsf", "model-based", POSITION_MODE)
#: The FSF poles of the pole-spread table (the paper's, Hz).
SPREAD_POLES_HZ = (9.5, 9.0, 7.5, 7.0)


@dataclass(frozen=True)
class ArmDemoConfig:
    """Settings of :func:`run_arm_demo` (SI units).

    Attributes:
        out_dir: report folder (the page goes to ``out_dir/arm``).
        quick: lockstep targets (deterministic, as fast as the emulator) instead of real time.
        seed: synthetic hand and emulator seed.
        controllers: torque controllers and/or ``position-mode``.
        hand_s: seconds of hand motion per controller.
        payload_mass, payload_com: the tool at the flange (kg; m, flange frame).
        load_error: the load-data error of the robustness run (0.2: 20 %).
        robot_model: the arm.
        report: write the HTML report.
        schedule: the gains on M(q), ``"live"``, ``"start"`` or ``"off"``
            (:class:`~lbrtrack.live.arm_session.ArmTargetSettings`).
        acceleration_feedforward: ``auto``, ``on`` or ``off``: the joint targets carry their
            acceleration, the hand prediction's corrections smoothed at 5 Hz
            (:func:`~lbrtrack.live.arm_session.arm_conditioning`; auto: fsf and model-based).
        identify: ``(joint, pose name)`` pairs identified at a pose (0-based joints,
            :data:`IDENTIFICATION_POSES`); empty: none.
        feedforward: every torque controller's reference feedforward (``"law"``: each law's
            own; else a :class:`lbrtrack.control.runtime.Feedforward` name).
        identify_arm: A2-A7 identified, each at its chosen pose
            (:func:`lbrtrack.demo.arm_identification.identify_arm`), and every tracking
            session's A2-A7 designed on the identified parameters (else on the emulator's).
        arm_joints: the joints of ``identify_arm`` (0-based, of 1..6); the others keep the
            emulator's parameters in the designs.
    """

    out_dir: Path = Path("lbrtrack-report")
    quick: bool = True
    seed: int = 0
    controllers: tuple[str, ...] = ARM_DEMO_CONTROLLERS
    hand_s: float = 10.0
    payload_mass: float = 2.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.06)
    load_error: float = 0.2
    schedule: str = "live"
    robot_model: str = "iiwa14"
    report: bool = True
    acceleration_feedforward: str = "auto"
    feedforward: str = "law"
    identify: tuple[tuple[int, str], ...] = ((0, "start"), (0, "stretched"), (3, "start"))
    identify_arm: bool = True
    arm_joints: tuple[int, ...] = (1, 2, 3, 4, 5, 6)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.hand_s) and self.hand_s > 1.0):
            raise ParameterError(f"demo --arm: hand seconds must be > 1 s, got {self.hand_s}")
        if not self.controllers:
            raise ParameterError("demo --arm: no controllers")
        if not all(isinstance(j, int) and 1 <= j <= 6 for j in self.arm_joints):
            raise ParameterError(f"demo --arm: arm joints must be of 1..6, got {self.arm_joints}")


@dataclass
class ArmRun:
    """One controller's session: its summary's arm figures and the paths (base frame, m)."""

    name: str
    load_error: float
    summary: SessionSummary
    t: np.ndarray
    hand: np.ndarray
    flange: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """Flange distance to the hand's offset point, m."""
        return np.linalg.norm(self.flange - self.hand, axis=1)

    def figures(self) -> dict[str, Any]:
        s = self.summary
        arm = s.arm
        if arm is None:
            raise SessionError(f"{self.name}: the arm never reached COMMANDING_ACTIVE")
        hand = arm.hand
        return {
            "max_flange_m": hand.max_flange_m if hand is not None else math.nan,
            "rms_flange_m": hand.rms_flange_m if hand is not None else math.nan,
            "max_flange_target_m": arm.max_flange_target_m,
            "rms_flange_target_m": arm.rms_flange_target_m,
            "limited_share": arm.limited_share,
            "peak_torque_Nm": s.peak_tau_d,
            "tracking_error_est": s.tracking_error_est.as_dict(),
            "commanding_s": s.active_s,
            "late": s.late,
            "ended": s.ended_text,
            "loop": s.loop.value,
            "load_error": self.load_error,
        }


def pose_grid(robot_model: str = "iiwa14", points: int = 5) -> list[np.ndarray]:
    """A grid of poses over A2 and A4 (each over 80 % of its range; A3 at 0 and 0.8 rad)."""
    from lbrtrack.model.robot import load_robot_model

    robot = load_robot_model(robot_model)
    a2 = np.linspace(0.8 * robot.position_min[1], 0.8 * robot.position_max[1], points)
    a4 = np.linspace(0.8 * robot.position_min[3], 0.8 * robot.position_max[3], points)
    return [
        np.array([0.0, q2, q3, q4, 0.0, 0.5, 0.0]) for q2 in a2 for q4 in a4 for q3 in (0.0, 0.8)
    ]


#: Poses of the per-joint identification (rad): the tracking start pose, the arm stretched
#: forward, and the elbow folded.
IDENTIFICATION_POSES = {
    "start": (0.0, 0.6201, 0.0, -1.4767, 0.0, 1.0449, 0.0),
    "stretched": (0.0, 1.2, 0.0, -0.3, 0.0, 0.5, 0.0),
    "folded": (0.0, 0.3, 0.0, -2.0, 0.0, 0.9, 0.0),
    "wrist-straight": (0.0, 0.6201, 0.0, -1.4767, 0.0, 0.0, 0.0),
    "wrist-bent": (0.0, 0.6201, 0.0, -1.4767, 0.0, 2.0, 0.0),
    "flange-turned": (0.0, 0.6201, 0.0, -1.4767, 0.0, 1.0449, 1.5708),
}
#: The wrist joints' chirp: lowest and top frequency (Hz), amplitude per unit of motor plus link
#: inertia (N m per kg m^2 of ``Jc + M_ii``: 3.3 N m on A5, 1.4 N m on A7), rate taper (N m/s,
#: below the wrist drives' slew limits, 600 and 300 N m/s): from 2 Hz, so that the light wrist
#: stays inside the safety bounds.
WRIST_CHIRP = (2.0, 150.0, 8.0, 250.0)
#: The tool of the wrist joints' identification (kg; m, flange frame): 0.1 m off the flange
#: axis, so that A6's inertia depends on A7 (without a tool, or with one on the axis, M_66 is
#: the same at every pose; M_77 is at every pose whatever the tool).
IDENTIFICATION_WRIST_TOOL = (2.0, (0.1, 0.0, 0.06))


@dataclass(frozen=True)
class PoseIdentification:
    """One joint identified at one pose through FRI on the coupled emulated arm, beside the
    linear prediction of what that identification should find
    (:func:`lbrtrack.identification.arm_pose.predict_pose_identification`)."""

    joint: int
    pose_name: str
    pose: tuple[float, ...]
    jl_identified: float
    m_ii: float
    jl_expected: float
    jl_others_free: float
    params: dict[str, float]
    completed: bool
    payload_mass: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "joint": f"A{self.joint + 1}",
            "pose": self.pose_name,
            "payload_mass_kg": self.payload_mass,
            "q": list(self.pose),
            "Jl_identified": self.jl_identified,
            "Jl_expected": self.jl_expected,
            "M_ii": self.m_ii,
            "Jl_others_free": self.jl_others_free,
            "ratio": self.jl_identified / self.m_ii,
            "ratio_to_expected": self.jl_identified / self.jl_expected,
            "params": self.params,
            "completed": self.completed,
        }


def identify_at_pose(
    joint: int,
    pose_name: str,
    robot_model: str = "iiwa14",
    chirp_repeats: int = 2,
    hold: Any = None,
    *,
    ideal: bool = False,
    payload_mass: float = 0.0,
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> PoseIdentification:
    """Chirp ``joint`` through FRI on the coupled emulated arm at a pose (the other joints held
    by a PD on their motor positions, ``hold``: an :class:`~lbrtrack.identification.arm_pose.
    ArmHold`, default :func:`identification_hold`), fit Table I (:func:`lbrtrack.identification.
    pipeline.identify_logs`) and compare the identified ``Jl`` with ``M(q)[joint, joint]`` and
    with the linear prediction of the held arm (fitted on the measured bins with their
    coherence weights). ``ideal``: the emulated joints without their non-idealities (the linear
    arm the prediction models). ``payload_mass``, ``payload_com``: a tool on the emulated arm
    (kg; m, flange frame), in ``M(q)`` too, with the right load data.

    The chirp's amplitude is A1's 30 N m scaled by ``M_ii / 2.2 kg m^2`` (5-30 N m), so that a
    lighter link moves about as far as A1 does and stays inside the safety bounds. The wrist
    joints (A5-A7), whose antiresonances ``sqrt(K / M_ii)`` lie at 35-120 Hz, are chirped with
    :data:`WRIST_CHIRP` and fitted on its band instead."""
    import warnings

    from lbrtrack.harness.emulated import default_emulator
    from lbrtrack.identification.arm_pose import predict_pose_identification
    from lbrtrack.identification.excitation import ChirpSpec, SafetyBounds, WeakPositionLoop
    from lbrtrack.identification.pipeline import IdentificationOptions, identify_logs
    from lbrtrack.live.session import run_excitation_session
    from lbrtrack.model.rigid import ArmDynamics, Payload
    from lbrtrack.model.robot import load_robot_model
    from lbrtrack.simulation import ARM_PARAMS

    hold = identification_hold(robot_model) if hold is None else hold
    pose = IDENTIFICATION_POSES[pose_name]
    tool = Payload(payload_mass, tuple(payload_com))
    mass = ArmDynamics(load_robot_model(robot_model), payload=tool).mass_matrix(np.array(pose))
    m_ii = float(mass[joint, joint])
    if joint >= 4:
        f0, f1, per_inertia, max_rate = WRIST_CHIRP
        amplitude = per_inertia * (ARM_PARAMS[joint].Jc + m_ii)
    else:
        f0, f1, amplitude, max_rate = 0.5, 50.0, min(max(30.0 * m_ii / 2.2, 5.0), 30.0), 1500.0
    # the fit's start: the identification's default (the paper's A1) for A1-A4; for the wrist,
    # far from it, the emulated joint's parameters with Jl = M_ii
    start = replace(ARM_PARAMS[joint], Jl=m_ii) if joint >= 4 else None
    chirp = ChirpSpec(
        f0_hz=f0, f1_hz=f1, repeats=chirp_repeats, amplitude=amplitude, max_rate=max_rate
    )
    template = default_emulator(
        arm_dynamics="coupled",
        robot_model=robot_model,
        ideal=ideal,
        payload_mass=payload_mass,
        payload_com=tuple(payload_com),
    )
    template = replace(template, arm=replace(template.arm, initial_position=pose))
    log = run_excitation_session(
        chirp.signal(1e-3),
        link=identification_link(template),
        bounds=SafetyBounds(),
        loop=WeakPositionLoop(),
        joint=joint,
        handle_sigint=False,
        hold=hold.pair(),
    )
    completed = log.metadata.get("completed") == "yes"
    if not completed:
        warnings.warn(f"A{joint + 1} at {pose_name}: {log.metadata.get('completed')}", stacklevel=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # low coherence at the chirp's edges
        # the frequency-domain Table I fit; the time-domain refinement is left out: on the
        # coupled arm its friction terms absorb the other joints' modes (docs/arm.md)
        options = IdentificationOptions(band_hz=(chirp.f0_hz, f1), start=start, greybox=False)
        result = identify_logs(log, options=options)
    params = result.params
    sensors = template.arm.joints[joint].nonideal.sensors
    delay = sensors.delay_samples if sensors.enabled else 0
    predicted = predict_pose_identification(
        ARM_PARAMS, mass, joint, hold, measured=result.free, delay=delay, start=start
    )
    return PoseIdentification(
        joint, pose_name, pose, params.Jl, m_ii, predicted.jl_expected,
        predicted.jl_others_free,
        {k: v for k, v in params.to_dict().items() if isinstance(v, float)}, completed,
        payload_mass,
    )  # fmt: skip


def _session(
    config: ArmDemoConfig, controller: str, load_error: float, other_params: Any = None
) -> ArmRun:
    from lbrtrack.demo.runs import CLIENT_FIFO_PRIORITY, LOCKSTEP_GAP_TIMEOUT_S
    from lbrtrack.fri.rt import RealtimeOptions
    from lbrtrack.harness.emulated import EMULATED
    from lbrtrack.live.arm_session import (
        ArmTargetSettings,
        arm_columns,
        arm_conditioning,
        run_arm_session,
    )
    from lbrtrack.live.link import LinkSettings
    from lbrtrack.live.settings import RunSettings, TargetSettings
    from lbrtrack.model.rigid import ArmDynamics
    from lbrtrack.model.robot import load_robot_model

    arm = ArmTargetSettings(
        robot_model=config.robot_model,
        payload_mass=config.payload_mass,
        payload_com=config.payload_com,
        load_error=load_error,
        schedule=config.schedule,
        lockstep=config.quick,
        conditioning=arm_conditioning(controller, config.acceleration_feedforward),
    )
    settings = RunSettings(
        controller,
        TargetSettings(source=f"synthetic3d:{config.seed}"),
        # lockstep: wall-clock silence (a stalled process) is no gap, as in the identification
        # real time: SCHED_FIFO for the loop and the session's Python threads where permitted
        # (a stalled in-process emulator stops the arm while the hand moves on; docs/arm.md)
        link=LinkSettings(gap_timeout_s=LOCKSTEP_GAP_TIMEOUT_S, harness=EMULATED)
        if config.quick
        else LinkSettings(
            realtime=RealtimeOptions(fifo_priority=CLIENT_FIFO_PRIORITY), harness=EMULATED
        ),
        duration=config.hand_s,
        other_params=other_params,  # None: the emulator's own joints
        native=None,  # the native loop when built; LBRTRACK_PYTHON_PATH=1: the Python path
        handle_sigint=False,
        controller_options=(
            {"feedforward": config.feedforward}
            if config.feedforward != "law" and not is_position_mode(controller)
            else None
        ),
    )
    result = run_arm_session(settings, arm)
    log = result.log
    active = log.column("active") > 0.5
    est, _ = arm_columns(log)
    dyn = ArmDynamics(load_robot_model(config.robot_model))
    step = 10  # 100 Hz for the figures
    rows = np.where(active)[0][::step]
    if "theta_l_true_1" in log.columns:  # the emulator's ground truth
        est = np.column_stack([log.column(f"theta_l_true_{i}") for i in range(1, 8)])
    flange = np.array([dyn.flange_pose(q)[:3, 3] for q in est[rows]])
    from lbrtrack.targets.sources.synthetic3d import SyntheticHand3D, SyntheticHand3DConfig

    # the hand's path: the source's own (same seed; its start is the first active row's time
    # less the time since the source started, recorded in the summary's t_local column)
    t_local = log.column("t_local")[rows]
    figures = result.summary.arm
    if figures is None:
        raise SessionError(f"{controller}: the arm never reached COMMANDING_ACTIVE")
    t0 = float(figures.hand.source_t_start if figures.hand is not None else t_local[0])
    hand_path = SyntheticHand3D(SyntheticHand3DConfig(seed=config.seed, duration=60.0))
    offset = np.array(figures.offset_m)
    hand = hand_path.base_positions(t_local - t0, tremor=False) + offset
    return ArmRun(controller, load_error, result.summary, log.t[rows], hand, flange)


def run_arm_demo(config: ArmDemoConfig) -> dict[str, Any]:
    """Run the arm demo (module doc); returns the summary (JSON-ready)."""
    from lbrtrack.control.scheduling import arm_pole_spread
    from lbrtrack.model.rigid import ArmDynamics
    from lbrtrack.model.robot import load_robot_model
    from lbrtrack.simulation import ARM_PARAMS

    mass, com = IDENTIFICATION_WRIST_TOOL
    identified = [
        identify_at_pose(
            j,
            name,
            config.robot_model,
            payload_mass=mass if j >= 4 else 0.0,
            payload_com=com if j >= 4 else (0.0, 0.0, 0.0),
        )
        for j, name in config.identify
    ]
    from lbrtrack.live.arm_session import ARM_START_POSE

    arm_id, other = _identify_arm(config)
    runs = [_session(config, c, 0.0, other) for c in config.controllers]
    best = best_torque_run(runs)
    robust = _session(config, best.name, config.load_error, other) if best is not None else None
    dyn = ArmDynamics(load_robot_model(config.robot_model))

    spread = arm_pole_spread(
        ARM_PARAMS, dyn.mass_matrix, pose_grid(config.robot_model), ARM_START_POSE,
        SPREAD_POLES_HZ,
    )  # fmt: skip
    summary: dict[str, Any] = {
        "mode": "lockstep" if config.quick else "real time",
        "robot_model": config.robot_model,
        "payload": {"mass_kg": config.payload_mass, "com_m": list(config.payload_com)},
        "acceleration_feedforward": config.acceleration_feedforward,
        "controllers": {r.name: r.figures() for r in runs},
        "best": best.name if best is not None else None,
        "pole_spread": [s.as_dict() for s in spread],
        "identification": [i.as_dict() for i in identified],
    }
    if arm_id is not None:
        summary["arm_identification"] = arm_id.as_dict()
        summary["designed_on"] = "identified A2-A7"
    if best is not None:
        b = best.figures()
        goals: dict[str, Any] = {
            "rms_flange_m": b["rms_flange_m"],
            "max_flange_m": b["max_flange_m"],
            "rms_goal_m": 0.005,
            "max_goal_m": 0.015,
        }
        if any(is_position_mode(r.name) for r in runs):
            p = next(r for r in runs if is_position_mode(r.name)).figures()
            goals["rms_ratio_to_position_mode"] = b["rms_flange_m"] / p["rms_flange_m"]
            goals["max_ratio_to_position_mode"] = b["max_flange_m"] / p["max_flange_m"]
        if robust is not None:
            r = robust.figures()
            summary["load_error_run"] = r
            goals["load_error"] = config.load_error
            goals["rms_growth_with_load_error"] = r["rms_flange_m"] / b["rms_flange_m"] - 1.0
            goals["max_growth_with_load_error"] = r["max_flange_m"] / b["max_flange_m"] - 1.0
        summary["goals"] = goals
    if config.report:
        summary["report"] = str(_write_report(config, runs, robust, spread, summary, identified))
    return summary


def best_torque_run(runs: list[ArmRun]) -> ArmRun | None:
    """The torque law with the least RMS flange error among ``runs`` (the demo's sessions, the
    position mode's too) that ran to the end (None: none did). A session the watchdog stopped
    has figures over its commanded part only, which say nothing of the law over the hand's
    whole path: it is left out (``demo --arm`` still exits 1 naming it)."""
    done = [r for r in runs if not is_position_mode(r.name) and r.summary.done]
    return min(done, key=lambda r: r.figures()["rms_flange_m"]) if done else None


def _identify_arm(config: ArmDemoConfig) -> tuple[Any, Any]:
    """A2-A7 identified (``config.identify_arm``) and moved to the tracking start pose with the
    demo's tool: ``(ArmIdentification, the six JointParams)``, or ``(None, None)``."""
    if not config.identify_arm:
        return None, None
    from lbrtrack.demo.arm_identification import identify_arm
    from lbrtrack.live.arm_session import ARM_START_POSE
    from lbrtrack.model.rigid import ArmDynamics, Payload
    from lbrtrack.model.robot import load_robot_model
    from lbrtrack.simulation import ARM_PARAMS

    arm_id = identify_arm(config.robot_model, config.arm_joints, quick=config.quick)
    tool = Payload(config.payload_mass, tuple(config.payload_com))
    mass = ArmDynamics(load_robot_model(config.robot_model), payload=tool).mass_matrix(
        np.array(ARM_START_POSE)
    )
    found = dict(zip(config.arm_joints, arm_id.params_at(mass), strict=True))
    return arm_id, tuple(found.get(j, ARM_PARAMS[j]) for j in range(1, 7))


def _fmt(value: float | None, percent: bool = False) -> str:
    if value is None:
        return "-"
    return f"{100 * value:+.1f} %" if percent else f"{value:.2f}"


def _arm_figures(out: Path, first: Any, shown: list[Any]) -> None:
    """The report's two figures in ``out``: hand and flange paths (3D), flange error over time
    (``first``'s hand; every run in ``shown``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(10, 8))
    ax = fig.add_subplot(111, projection="3d")
    ax.plot(*first.hand.T, "k", lw=1.5, label="hand + offset")
    for run in shown:
        label = run.name + (f" (load data {100 * run.load_error:+.0f} %)" if run.load_error else "")
        ax.plot(*run.flange.T, lw=1.0, label=label)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "arm-paths.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for run in shown:
        label = run.name + (f" (load data {100 * run.load_error:+.0f} %)" if run.load_error else "")
        ax.plot(run.t, 1e3 * run.error, lw=1.0, label=label)
    ax.set_xlabel("robot time [s]")
    ax.set_ylabel("flange error [mm]")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "arm-error.png", dpi=110)
    plt.close(fig)


def _identification_section(identified: list[Any]) -> Any:
    """The report's section on the per-joint identification at a pose (``identified``)."""
    from lbrtrack.demo.report import Section, Table

    return Section(
        "Per-joint identification at a pose",
        "A periodic chirp on one joint through FRI in torque mode on the coupled emulated"
        " arm, the other joints held by a PD on their motor positions"
        f" (each motor at {IDENTIFICATION_HOLD_HZ[0]:g} Hz, damping ratio"
        f" {IDENTIFICATION_HOLD_HZ[1]:g}),"
        " the Table I fit of the single-joint identification (frequency domain); Jl"
        " against the rigid-body model's M(q)[i, i] (other links rigid), 1/(M^-1)_ii"
        " (other links free) and the linearised held arm's prediction fitted the same"
        " way (lbrtrack.identification.arm_pose). The wrist joints carry a tool 0.1 m"
        " off the flange axis and are chirped 1-150 Hz.",
        tables=[
            Table(
                "Identified link inertia against M(q)",
                [
                    "joint",
                    "pose",
                    "Jl identified",
                    "Jl predicted",
                    "M_ii",
                    "1/(M^-1)_ii",
                    "identified/M_ii",
                    "identified/predicted",
                    "K identified",
                ],
                [
                    [
                        f"A{i.joint + 1}",
                        i.pose_name + (f" ({i.payload_mass:g} kg tool)" if i.payload_mass else ""),
                        i.jl_identified,
                        i.jl_expected,
                        i.m_ii,
                        i.jl_others_free,
                        i.jl_identified / i.m_ii,
                        i.jl_identified / i.jl_expected,
                        i.params.get("K", math.nan),
                    ]
                    for i in identified
                ],
            )
        ],
    )


def _write_report(config, runs, robust, spread, summary, identified) -> Path:
    from lbrtrack.demo.report import Figure, Section, Table, write_report

    out = Path(config.out_dir) / "arm"
    out.mkdir(parents=True, exist_ok=True)
    shown = [*runs, *([robust] if robust is not None else [])]
    _arm_figures(out, runs[0], shown)
    rows = []
    for run in shown:
        f = run.figures()
        rows.append(
            [
                run.name,
                f"{100 * run.load_error:+.0f} %",
                1e3 * f["max_flange_m"],
                1e3 * f["rms_flange_m"],
                1e3 * f["max_flange_target_m"],
                1e3 * f["rms_flange_target_m"],
                100 * f["limited_share"],
                f["peak_torque_Nm"],
            ]
        )
    spread_rows = [
        [s.joint, min(s.jl), max(s.jl), s.jl_design, 100 * s.max_fixed, 100 * s.max_scheduled]
        for s in spread
    ]
    goals = summary.get("goals", {})
    text = (
        f"The coupled emulated {config.robot_model} ({'lockstep' if config.quick else 'real time'})"
        f" with a {config.payload_mass:g} kg tool follows the 3D synthetic hand (seed"
        f" {config.seed}, reaches up to 1 m/s, pauses, tremor) with its flange 0.10 m above the"
        " hand, orientation held. Flange errors are against the hand's offset point, after the"
        " first second, from the emulated arm's true link positions (ground truth)."
    )
    sections = [
        Section(
            "The whole arm follows the hand",
            text,
            tables=[
                Table(
                    "Flange error per controller",
                    [
                        "controller",
                        "load data",
                        "max [mm]",
                        "RMS [mm]",
                        "max vs target [mm]",
                        "RMS vs target [mm]",
                        "limited [%]",
                        "peak tau_d A1 [N m]",
                    ],
                    rows,
                    note=f"goals: RMS < 5 mm, max < 15 mm, at most 1/3 of the position mode,"
                    f" < 50 % growth with the load error; best {summary.get('best')};"
                    " ratio to position mode (RMS)"
                    f" {_fmt(goals.get('rms_ratio_to_position_mode'))};"
                    f" growth with load error (RMS)"
                    f" {_fmt(goals.get('rms_growth_with_load_error'), percent=True)}",
                )
            ],
            figures=[
                Figure("Hand and flange paths", "arm-paths.png"),
                Figure("Flange error over time", "arm-error.png"),
            ],
        ),
        Section(
            "Pose dependence of the FSF poles",
            "Each joint's link inertia is M(q)[i, i]; the fixed gains are placed at the start"
            " pose, the scheduled ones on a grid in Jl (cubic spline in log Jl). Spread: the"
            " largest relative distance of an asked pole to the nearest closed-loop pole over"
            " the pose grid (A2, A4 over 80 % of their ranges, A3 at 0 and 0.8 rad).",
            tables=[
                Table(
                    "Pole spread over the pose grid",
                    ["joint", "Jl min", "Jl max", "Jl design", "fixed [%]", "scheduled [%]"],
                    spread_rows,
                )
            ],
        ),
    ]
    if identified:
        sections.append(_identification_section(identified))
    if "arm_identification" in summary:
        from lbrtrack.demo.arm_identification import report_section

        sections.append(report_section(summary["arm_identification"]))
    return write_report(out, "lbrtrack: the whole arm", text, sections)
