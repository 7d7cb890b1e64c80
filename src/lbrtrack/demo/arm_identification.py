"""``demo --arm``: A2-A7 identified on the coupled emulated arm, each at its chosen pose.

Each joint is chirped through FRI in torque mode (the other six motors held by the scaled PD of
:func:`identification_hold`) at the pose :func:`lbrtrack.identification.arm.
choose_pose` found for it (:data:`~lbrtrack.identification.arm.ARM_IDENTIFICATION_POSES`: the
other links decoupled from it, gravity light), with the identification tool on the flange
(:data:`~lbrtrack.identification.arm.IDENTIFICATION_TOOL`, in the emulator and in ``M(q)``).
The fit (:func:`identify_joint_log`) starts from a guess that knows only the drive sizes (the
torque limits) and the rigid model's ``M_jj`` as the link inertia. The identified parameters
are set against the emulated joints' (``Jc, bc, K`` of :data:`lbrtrack.simulation.ARM_PARAMS`,
``Jl`` = ``M_jj`` at the pose, ``bl`` the link friction's viscous slope when link friction is
on) and, moved to another pose through ``M(q)`` (:func:`at_pose`), are what the tracking
sessions design their controllers on.

Units SI: rad, kg m^2, N m, N m/rad, N m s/rad, s, Hz.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lbrtrack.model.params import PAPER_A1, JointParams

__all__ = [
    "IDENTIFICATION_HOLD_HZ",
    "ArmIdentification",
    "JointIdentification",
    "at_pose",
    "design_params",
    "drive_guess",
    "friction_summary",
    "friction_sweep",
    "identification_hold",
    "identification_link",
    "identify_arm",
    "identify_joint",
    "identify_joint_log",
    "true_params",
]

#: The other joints' hold during a joint's chirp: each motor held by a PD at this natural
#: frequency (Hz) and damping ratio on its own ``Jc`` (:meth:`~lbrtrack.identification.arm_pose.
#: ArmHold.scaled`; A1-A4: 5000 N m/rad, 150 N m s/rad as before). One gain pair for all seven
#: is unstable on the light wrist motors with a sample of sensor delay.
IDENTIFICATION_HOLD_HZ = (11.1, 1.04)


def identification_hold(robot_model: str = "iiwa14") -> Any:
    """The :class:`~lbrtrack.identification.arm_pose.ArmHold` of :data:`IDENTIFICATION_HOLD_HZ`
    on the emulated arm's joints (``robot_model``: the arm; its joints' ``Jc`` are the
    emulator's whatever the model)."""
    from lbrtrack.identification.arm_pose import ArmHold
    from lbrtrack.simulation import ARM_PARAMS

    return ArmHold.scaled(ARM_PARAMS, *IDENTIFICATION_HOLD_HZ)


def identification_link(template: Any) -> Any:
    """The lockstep link of an identification at a pose (``template``: the emulator's
    configuration): wall-clock silence is no gap.

    With the FRI client's default gap timeout (0.1 s of wall time) a stalled process on a loaded
    machine resyncs the client, which restarts the chirp at another robot time; the emulator's
    own reply timeout would likewise advance the physics without the command. Both are raised
    to :data:`lbrtrack.demo.runs.LOCKSTEP_GAP_TIMEOUT_S`, so that the run depends on robot
    time only and a repeated identification gives the identical log."""
    from lbrtrack.demo.runs import LOCKSTEP_GAP_TIMEOUT_S
    from lbrtrack.harness.emulated import EMULATED
    from lbrtrack.live.link import LinkSettings

    return LinkSettings(
        emulator=replace(template, lockstep_timeout_s=LOCKSTEP_GAP_TIMEOUT_S),
        harness=EMULATED,
        gap_timeout_s=LOCKSTEP_GAP_TIMEOUT_S,
    )


#: The compared parameters, in table order.
PARAMETERS = ("Jc", "bc", "Jl", "bl", "K")
#: Periods of each joint's chirp (40 s with 8 s periods: the refinement's 20 one-second
#: segments then do not overlap; with 16 s A4's linear Jc was 8-17 % off, with 40 s 3.6 %).
CHIRP_REPEATS = 5
#: The wrist's bias-velocity carrier (:class:`~lbrtrack.identification.excitation.
#: WeakPositionLoop`): speed rad/s, range rad (a 4 s triangle, two per chirp period), velocity
#: gain per kg m^2 of ``Jc + M_jj`` (N m s/rad per kg m^2: A1's 60 on its 6.6 kg m^2). It keeps
#: the wrist motor at 0.3 rad/s, far above its friction compensation's deadzone (0.01 rad/s),
#: where the chirp alone moves it at 0.016 rad/s at the torque loop's zero.
WRIST_CARRIER = (0.3, 0.3, 9.0)
#: A2-A7, 0-based.
ARM_JOINTS = (1, 2, 3, 4, 5, 6)


def drive_guess(robot: Any, joint: int, m_jj: float) -> JointParams:
    """The fit's start for ``joint``: the paper's A1 scaled by the drive's size as the robot
    model states it (``torque_limits[j] / torque_limits[0]``: ``Jc, bc, K``), the link inertia
    the rigid model's ``m_jj`` and ``bl`` A1's per kg m^2 of link. Knows nothing of the
    emulated joints (whose drives are scaled otherwise: A5 0.3, the guess 0.34; A7 0.15 / 0.125).
    """
    s = robot.torque_limits[joint] / robot.torque_limits[0]
    return replace(
        PAPER_A1,
        Jc=PAPER_A1.Jc * s,
        bc=PAPER_A1.bc * s,
        K=PAPER_A1.K * s,
        Jl=m_jj,
        bl=PAPER_A1.bl * m_jj / PAPER_A1.Jl,
        Jl_fixed=None,
        Ke=None,
        name=f"guess-A{joint + 1}",
    )


def true_params(joint: int, m_jj: float, ideal: bool = False) -> JointParams:
    """The emulated joint's parameters at a pose: ``Jc, bc, K`` its own, ``Jl = m_jj`` and
    ``bl`` its link friction's viscous slope (the linear ``bl`` when ``ideal``)."""
    from lbrtrack.simulation import ARM_PARAMS, default_arm_configs

    p = ARM_PARAMS[joint]
    bl = p.bl if ideal else default_arm_configs()[joint].nonideal.link_friction.viscous
    return replace(p, Jl=m_jj, bl=bl, name=f"emulated-A{joint + 1}")


@dataclass(frozen=True)
class JointIdentification:
    """One joint identified at its pose (SI units): what was run and what it found."""

    joint: int
    pose: tuple[float, ...]
    m_jj: float
    decoupling: float
    chirp: tuple[float, float, float, float, float]
    completed: bool
    params: JointParams
    truth: JointParams
    seconds: float
    choice: dict[str, Any] | None = None
    friction: dict[str, Any] | None = None

    @property
    def rows(self) -> list[Any]:
        from lbrtrack.identification.arm import compare_parameters

        return compare_parameters(self.joint, self.params, self.truth)

    def as_dict(self) -> dict[str, Any]:
        f0, f1, amp, rate, period = self.chirp
        return {
            "joint": f"A{self.joint + 1}",
            "q": list(self.pose),
            "M_jj": self.m_jj,
            "decoupling": self.decoupling,
            "chirp": {"f0_hz": f0, "f1_hz": f1, "amplitude_Nm": amp, "max_rate_Nm_s": rate,
                      "period_s": period},
            "completed": self.completed,
            "identified": {n: float(getattr(self.params, n)) for n in PARAMETERS},
            "true": {n: float(getattr(self.truth, n)) for n in PARAMETERS},
            "rows": [r.as_dict() for r in self.rows],
            "fit": self.choice,
            "link_friction": self.friction,
            "seconds": self.seconds,
        }  # fmt: skip


#: The drive-side nonlinear torques (motor friction and ripple, referred to ``tau_d``, from the
#: refinement) against the chirp's amplitude at the joint's antiresonance above which the
#: refined drive parameters are taken instead of the frequency-domain fit's.
NONLINEAR_SHARE = 0.3


def identify_joint_log(
    log: Any,
    start: JointParams,
    band_hz: tuple[float, float],
    chirp: tuple[float, float, float, float, float],
    *,
    greybox: bool = True,
    carrier: bool = False,
    link_friction: Any = None,
) -> tuple[JointParams, dict[str, Any]]:
    """Identify one joint's chirp ``log`` at its chosen pose: the frequency-domain Table I fit
    from ``start`` (the rigid model's ``M_jj`` its link inertia) on ``band_hz``, then the
    time-domain refinement through friction and ripple (``greybox``; at a decoupled pose the
    held arm is the single joint it models). ``chirp``: :func:`~lbrtrack.identification.arm.
    arm_chirp`'s ``(f0, f1, amplitude N m, rate N m/s, period s)``.

    Which fit gives the drive (``Jc, bc, Jl, K``): the frequency-domain one where the chirp at
    the antiresonance ``sqrt(K / Jl)`` (its amplitude there, after the rate taper) is large
    against the refinement's motor friction and ripple (their share below
    :data:`NONLINEAR_SHARE`: A2-A4, a 30 N m chirp against 1-3 N m, where the refinement's
    ``bc`` wanders by 10-15 % between logs while the linear fit's stays within 4 %); else the
    refined one (the wrist, whose chirp its slew limit holds to 1-2 N m there). ``bl`` is the
    refinement's link viscous slope either way (the linear ``bl`` carries the link's Coulomb
    friction as damping: +100-240 %). ``carrier``: the log rides on a bias-velocity carrier
    (the wrist, :data:`WRIST_CARRIER`), which keeps the motor out of its friction's deadzone:
    the drive is then the frequency-domain fit's (A6: ``K`` -0.9 % against -39 % refined
    without the carrier). ``link_friction``: the link's friction from steady-state velocities
    (:func:`friction_sweep`'s :class:`~lbrtrack.identification.friction.FrictionFit`); when
    given, ``bl`` is its viscous slope, not the refinement's (whose link Coulomb and viscous
    terms the chirp does not tell apart on A2, A6 and A7, ``docs/arm.md``), and the refinement's
    link terms are kept in the choice for comparison. Returns the parameters and what was
    chosen."""
    from lbrtrack.identification.pipeline import IdentificationOptions, identify_logs

    failed = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # low coherence at the chirp's edges
        try:
            options = IdentificationOptions(band_hz=band_hz, start=start, greybox=greybox)
            result = identify_logs(log, options=options)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            # a refinement that cannot succeed: the frequency-domain fit, and why
            failed = f"time-domain refinement failed: {type(exc).__name__}: {exc}"
            result = identify_logs(log, options=replace(options, greybox=False))
    linear = result.linear.params if result.linear is not None else result.params
    steady = None if link_friction is None else float(link_friction.curve.viscous)
    bl_from = "steady-state velocities" if steady is not None else None
    if result.greybox is None:
        choice = {"drive": "frequency-domain fit", "bl": bl_from or "frequency-domain fit"}
        params = linear if steady is None else replace(linear, bl=steady)
        return params, choice if failed is None else {**choice, "refinement": failed}
    refined = result.greybox.params
    e = result.greybox.estimates
    drive_nl = sum(abs(e[n].value) for n in ("motor_coulomb", "motor_stribeck", "ripple_amplitude"))
    _, _, amplitude, rate, _ = chirp
    w_anti = math.sqrt(linear.K / linear.Jl)
    at_anti = min(amplitude, rate / w_anti)
    share = drive_nl / at_anti
    drive = linear if share < NONLINEAR_SHARE or carrier else refined
    choice = {
        "drive": "frequency-domain fit" if drive is linear else "time-domain refinement",
        "carrier": carrier,
        "bl": bl_from or "time-domain refinement",
        "drive_nonlinear_Nm": drive_nl,
        "chirp_at_antiresonance_Nm": at_anti,
        "nonlinear_share": share,
        "refined_link": {
            "bl": refined.bl,
            "coulomb": e["link_coulomb"].value,
            "stribeck": e["link_stribeck"].value,
        },
    }
    return replace(drive, bl=refined.bl if steady is None else steady), choice


def friction_sweep(
    joint: int,
    template: Any,
    inertia: float,
    link_inertia: float,
    robot_model: str = "iiwa14",
    sweep: Any = None,
) -> tuple[Any, str, tuple[float, ...]]:
    """The link friction of ``joint`` (0-based) from steady-state velocities at its pose
    (:class:`~lbrtrack.identification.arm.FrictionSweep`, default :data:`~lbrtrack.
    identification.arm.FRICTION_SWEEP`): one session per speed through FRI on the emulator of
    ``template`` (the pose its initial position), the other motors held, the carrier's gain on
    ``inertia`` (``Jc + M_jj`` of the guess, kg m^2), the inertial correction on
    ``link_inertia`` (the model's ``M_jj``), ``robot_model`` the arm, ``sweep`` the speeds
    and legs (None: the default). Returns
    ``(FrictionFit, completed, speeds)``: the fit of :func:`~lbrtrack.identification.arm.
    fit_link_friction` (None when the sessions gave too few steady points, ``completed`` then
    says why), whether every session ran whole (``"yes"`` or the first one's
    reason) and the carrier speeds run (rad/s). A pose that leaves less than 0.05 rad between
    the sweep's travel and the joint's range is refused (:class:`~lbrtrack.errors.
    ParameterError`) before any session."""
    from lbrtrack.errors import LogError, ParameterError
    from lbrtrack.identification.arm import FRICTION_SWEEP, fit_link_friction
    from lbrtrack.identification.excitation import SafetyBounds
    from lbrtrack.live.session import run_excitation_session
    from lbrtrack.model.robot import load_robot_model

    sweep = sweep or FRICTION_SWEEP
    robot = load_robot_model(robot_model)
    runs: list[tuple[Any, float]] = []
    completed = "yes"
    bounds = SafetyBounds()
    q = float(template.arm.initial_position[joint])
    lo, hi = robot.position_min[joint], robot.position_max[joint]
    if not (lo + 0.05 <= q - sweep.travel and q + sweep.travel <= hi - 0.05):
        raise ParameterError(
            f"friction sweep: A{joint + 1} at {q:.3f} rad +- {sweep.travel} rad leaves less than"
            f" 0.05 rad to its range [{lo:.3f}, {hi:.3f}] rad"
        )
    speeds = sweep.speeds_for(robot.velocity_limits[joint], inertia, bounds.max_torque)
    for speed in speeds:
        log = run_excitation_session(
            np.zeros(round(sweep.seconds(speed) / 1e-3)),
            link=identification_link(template),
            bounds=bounds,
            loop=sweep.loop(speed, inertia),
            joint=joint,
            handle_sigint=False,
            hold=identification_hold(robot_model).pair(),
        )
        done = log.metadata.get("completed", "no")
        if done != "yes" and completed == "yes":
            completed = f"{speed} rad/s: {done}"
        runs.append((log, speed))
    try:
        fit = fit_link_friction(sweep.points(runs, link_inertia))
    except LogError as exc:  # too few steady points: no fit, and why
        return None, f"no: {exc}" if completed == "yes" else completed, speeds
    return fit, completed, speeds


def identify_joint(
    joint: int,
    robot_model: str = "iiwa14",
    *,
    quick: bool = False,
    ideal: bool = False,
    repeats: int = CHIRP_REPEATS,
    refine: bool = True,
    sweep: Any = None,
) -> JointIdentification:
    """Chirp ``joint`` (1..6: A2-A7) at its chosen pose through FRI on the coupled emulated arm
    (module doc), sweep its carrier's speeds for the link friction (:func:`friction_sweep`,
    ``sweep`` a :class:`~lbrtrack.identification.arm.FrictionSweep`, default :data:`~lbrtrack.
    identification.arm.FRICTION_SWEEP`) and fit it. ``robot_model``: the arm; ``quick``: the
    chirp's shorter period (:func:`~lbrtrack.identification.arm.arm_chirp`); ``ideal``: the
    emulated joints without their non-idealities (the frequency-domain fit alone, no sweep, the
    truth's ``bl`` the linear one); ``repeats``: chirp periods (8 s each); ``refine``: the
    time-domain refinement after the frequency-domain fit (it decides the drive only when the
    drive's nonlinear torques are large against the chirp, and gives ``bl`` only without the
    sweep; off, the drive is the frequency-domain fit's)."""
    from lbrtrack.harness.emulated import default_emulator
    from lbrtrack.identification.arm import (
        ARM_IDENTIFICATION_POSES,
        IDENTIFICATION_TOOL,
        arm_chirp,
        decoupling,
    )
    from lbrtrack.identification.excitation import ChirpSpec, SafetyBounds, WeakPositionLoop
    from lbrtrack.live.session import run_excitation_session
    from lbrtrack.model.rigid import ArmDynamics, Payload
    from lbrtrack.model.robot import load_robot_model

    t0 = time.perf_counter()
    robot = load_robot_model(robot_model)
    mass, com = IDENTIFICATION_TOOL
    pose = ARM_IDENTIFICATION_POSES[joint]
    M = ArmDynamics(robot, payload=Payload(mass, com)).mass_matrix(np.array(pose))
    m_jj = float(M[joint, joint])
    start = drive_guess(robot, joint, m_jj)
    template = default_emulator(
        arm_dynamics="coupled", robot_model=robot_model, ideal=ideal, payload_mass=mass,
        payload_com=com,
    )  # fmt: skip
    template = replace(template, arm=replace(template.arm, initial_position=pose))
    slew = template.arm.joints[joint].nonideal.slew.rate
    chirp_args = arm_chirp(joint, start.Jc, m_jj, slew, quick=quick)
    f0, f1, amplitude, rate, period = chirp_args
    chirp = ChirpSpec(
        f0_hz=f0, f1_hz=f1, duration=period, repeats=repeats, amplitude=amplitude,
        max_rate=rate,
    )  # fmt: skip
    carrier = joint >= 4
    if carrier:
        speed, travel, gain = WRIST_CARRIER
        loop = WeakPositionLoop(
            bias_velocity=speed, bias_range=travel, bias_gain=gain * (start.Jc + m_jj)
        )
    else:
        loop = WeakPositionLoop()
    log = run_excitation_session(
        chirp.signal(1e-3),
        link=identification_link(template),
        bounds=SafetyBounds(),
        loop=loop,
        joint=joint,
        handle_sigint=False,
        hold=identification_hold(robot_model).pair(),
    )
    completed = log.metadata.get("completed") == "yes"
    fit, friction = None, None
    if not ideal:  # the linear joints' bl is the frequency-domain fit's
        fit, swept, speeds = friction_sweep(
            joint, template, start.Jc + m_jj, m_jj, robot_model, sweep
        )
        completed = completed and swept == "yes" and fit is not None
        friction = friction_summary(joint, fit, swept, speeds)
    params, choice = identify_joint_log(
        log,
        start,
        (f0, f1),
        chirp_args,
        greybox=refine and not ideal,
        carrier=carrier,
        link_friction=fit,
    )
    return JointIdentification(
        joint, pose, m_jj, decoupling(M, joint), chirp_args, completed,
        replace(params, name=f"identified-A{joint + 1}"), true_params(joint, m_jj, ideal),
        time.perf_counter() - t0, choice, friction,
    )  # fmt: skip


def friction_summary(
    joint: int, fit: Any, completed: str, speeds: tuple[float, ...]
) -> dict[str, Any]:
    """What :func:`friction_sweep` found for ``joint`` (0-based) at ``speeds`` (rad/s), its
    ``fit`` (None: no fitted terms) and whether its sessions ``completed`` (``"yes"`` or the
    reason), beside the emulated
    link's friction (its Coulomb, viscous and static levels; for the report only, never for the
    fit): N m, N m s/rad, rad/s."""
    from lbrtrack.simulation import default_arm_configs

    true = default_arm_configs()[joint].nonideal.link_friction
    head = {
        "method": "steady-state velocities",
        "completed": completed,
        "speeds": list(speeds),
        "true": {"coulomb": true.coulomb, "viscous": true.viscous, "static": true.static},
    }
    if fit is None:
        return head
    return {
        **head,
        "points": len(fit.points),
        "coulomb": float(fit.curve.coulomb),
        "viscous": float(fit.curve.viscous),
        "offset": fit.torque_offset,
        "rms_residual": fit.rms_residual,
    }


def at_pose(identified: JointIdentification, mass_matrix: Any) -> JointParams:
    """The identified joint at another pose whose ``M(q)`` is ``mass_matrix`` (kg m^2, with the
    tool there): ``Jl`` that pose's ``M_jj`` scaled by what the fit found against the model at
    the identification pose; ``Jc, bc, bl, K`` as identified (the drive does not change with
    the pose)."""
    j = identified.joint
    m_jj = float(np.asarray(mass_matrix, dtype=float)[j, j])
    return replace(identified.params, Jl=identified.params.Jl * m_jj / identified.m_jj)


def design_params(
    params: JointParams, controllers: tuple[str, ...] = ("fsf", "model-based")
) -> JointParams:
    """``params`` (identified, ``Jl`` at the tracking pose) as a joint's controllers are
    designed on them: a link at least as heavy as its motor as it is (the live schedule places
    the gains on ``M(q)`` then); a lighter one (the wrist) on ``Jl = Jc``, its own motor's
    inertia from the data, raised by 25 % steps until every one of ``controllers`` can be
    designed there (by its default design and by the live schedule's, ``filter-aware``).
    Placing the poles on a link lighter than its motor needs positive torque feedback
    (``1 + Ct < 0``), which an inertia error destabilises (docs/arm.md, the wrist's design);
    the emulator's preset kept the wrist on a heavier ``Jl`` (0.34, 0.22, 0.056 kg m^2) for
    the same reason, scaled from A1 rather than from the joint's data."""
    from lbrtrack.control.runtime import ControllerSettings, make_controller
    from lbrtrack.errors import DesignError, ParameterError

    if params.Jl >= params.Jc:
        return params
    jl = params.Jc
    for _ in range(12):
        candidate = replace(params, Jl=jl, name=f"{params.name}@Jc")
        try:
            for c in controllers:  # the default design and the live schedule's
                make_controller(c, candidate)
                make_controller(c, candidate, ControllerSettings(design_method="filter-aware"))
        except (DesignError, ParameterError):
            jl *= 1.25
            continue
        return candidate
    return replace(params, Jl=jl, name=f"{params.name}@Jc")


@dataclass(frozen=True)
class ArmIdentification:
    """A2-A7 identified (:func:`identify_arm`)."""

    joints: tuple[JointIdentification, ...]

    @property
    def rows(self) -> list[Any]:
        return [r for j in self.joints for r in j.rows]

    @property
    def all_within_goal(self) -> bool:
        return all(r.ok for r in self.rows) and all(j.completed for j in self.joints)

    @property
    def worst_error(self) -> float:
        return max((abs(r.error) for r in self.rows), default=math.nan)

    def params_at(self, mass_matrix: Any) -> tuple[JointParams, ...]:
        """The identified joints at the pose of ``mass_matrix`` (:func:`at_pose`) as the
        tracking sessions' designs take them (:func:`design_params`)."""
        return tuple(design_params(at_pose(j, mass_matrix)) for j in self.joints)

    def as_dict(self) -> dict[str, Any]:
        return {
            "joints": [j.as_dict() for j in self.joints],
            "all_within_goal": self.all_within_goal,
            "worst_error": self.worst_error,
        }


def identify_arm(
    robot_model: str = "iiwa14",
    joints: tuple[int, ...] = ARM_JOINTS,
    *,
    quick: bool = False,
    ideal: bool = False,
) -> ArmIdentification:
    """A2-A7 (``joints``, 0-based) identified one after the other on ``robot_model``
    (:func:`identify_joint`, with its ``quick`` and ``ideal``)."""
    return ArmIdentification(
        tuple(identify_joint(j, robot_model, quick=quick, ideal=ideal) for j in joints)
    )


def report_section(summary: dict[str, Any]) -> Any:
    """The report's section on A2-A7 identified (``summary``: :meth:`ArmIdentification.
    as_dict`): one row per joint and parameter, true against identified."""
    from lbrtrack.demo.report import Section, Table

    rows = [
        [r["joint"], r["parameter"], r["true"], r["identified"], f"{100 * r['error']:+.1f} %",
         f"{100 * r['goal']:.0f} %" + ("" if r["ok"] else " (missed)")]
        for j in summary["joints"]
        for r in j["rows"]
    ]  # fmt: skip
    poses = "; ".join(
        f"{j['joint']} at q = ({', '.join(f'{q:.2f}' for q in j['q'])}), decoupling"
        f" {j['decoupling']:.4f}, M_jj {j['M_jj']:.4g} kg m^2"
        for j in summary["joints"]
    )
    friction = [
        [j["joint"], name, f["true"][key], f[key], f"{100 * (f[key] / f['true'][key] - 1):+.1f} %",
         "-" if ref is None else f"{ref:.4g} ({100 * (ref / f['true'][key] - 1):+.1f} %)"]
        for j in summary["joints"]
        if (f := j.get("link_friction")) and "coulomb" in f
        for name, key in (("Coulomb", "coulomb"), ("viscous", "viscous"))
        for ref in [((j.get("fit") or {}).get("refined_link") or {}).get(
            "bl" if key == "viscous" else key)]
    ]  # fmt: skip
    tables = [
        Table(
            "Identified against the emulator's parameters",
            ["joint", "parameter", "true", "identified", "error", "goal"],
            rows,
        )
    ]
    if friction:
        tables.append(
            Table(
                "The link friction from steady-state velocities (bl above) and from the chirp",
                ["joint", "term", "true", "steady velocities", "error", "chirp refinement"],
                friction,
            )
        )
    return Section(
        "A2-A7 identified at their chosen poses",
        "Each joint chirped through FRI on the coupled emulated arm (the other motors held),"
        " at a pose where no other joint shares its link (decoupling 1/(M_jj (M^-1)_jj) near 1)"
        " and gravity is light, with a 2 kg tool 0.1 m off the flange axis; the fit starts"
        " from the drive sizes and the rigid model's M_jj, then the time-domain refinement."
        " The link's viscous slope bl from steady-state velocities (paper Fig. 4): the joint"
        " moved back and forth at several constant speeds, the friction the measured torque"
        " there with gravity's position dependence fitted out."
        " True: the emulated joint's Jc, bc, K, Jl = M_jj at the pose, bl its link friction's"
        f" viscous slope. Poses: {poses}. The tracking sessions design A2-A7 on these.",
        tables=tables,
    )
