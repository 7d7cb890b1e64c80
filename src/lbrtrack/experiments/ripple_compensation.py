"""The ripple study with compensation: identify the ripple on the simulator, then track with it.

Pure functions over :func:`~lbrtrack.experiments.runner.run_tracking`:

- :func:`simulated_ripple_ramp` plays slow constant-torque holds (the joint runs at the constant
  velocity where link friction balances the torque, Fig. 4/9) in torque mode on a fresh
  simulator and returns the log, as ``lbrtrack excite steps`` records it through FRI;
- :func:`identify_simulated_ripple` fits it (:mod:`lbrtrack.identification.ripple`);
- :func:`compensation_rows` runs controllers with and without compensation;
- :func:`pole_frequency_rows` / :func:`markdown_table` give the table of smoothness and link
  error against the FSF pole frequency that ``docs/controllers.md`` shows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from lbrtrack.errors import LbrtrackError
from lbrtrack.experiments.runner import run_tracking
from lbrtrack.identification.excitation import (
    SafetyBounds,
    SimulatorConnection,
    TorqueSteps,
    run_experiment,
)
from lbrtrack.identification.ripple import RippleFit, identify_ripple
from lbrtrack.model.params import PAPER_A1
from lbrtrack.model.ripple import RippleModel
from lbrtrack.recording import Log, make_log
from lbrtrack.simulation import JointSimConfig, JointSimulator
from lbrtrack.trajectories import AccelSquareWave, Trajectory

__all__ = [
    "RAMP_LEVELS",
    "RAMP_MAX_VELOCITY",
    "SPEED_LOOP_HZ",
    "compensation_rows",
    "identify_simulated_ripple",
    "joint_ramp_levels",
    "joint_ramp_speeds",
    "markdown_table",
    "perturbed",
    "pole_frequency_rows",
    "simulated_ripple_ramp",
]

#: Torque levels of the ramp on A1 (N m): A1 then runs at about 0.13 and 0.37 rad/s (the
#: ripple's fundamental at about 6.5 and 19 Hz).
RAMP_LEVELS = (4.0, 8.0)

#: Fastest link speed a scaled ramp asks (rad/s): half the ramp's safety bound (2 rad/s).
RAMP_MAX_VELOCITY = 1.0


def _coulomb_viscous(config: JointSimConfig) -> tuple[float, float, bool]:
    """The joint's link friction ``(coulomb N m, viscous N m s/rad, nonlinear)``: the
    simulator's nonlinear friction when on, else the linear ``bl`` (no Coulomb part)."""
    lf = config.nonideal.link_friction
    if lf.enabled:
        return lf.coulomb, lf.viscous, True
    return 0.0, config.params.bl, False


def joint_ramp_levels(
    config: JointSimConfig, levels: Sequence[float] = RAMP_LEVELS
) -> tuple[float, ...]:
    """The ramp's torque levels (N m) scaled to the joint of ``config``.

    A1's ``levels`` drive A1 at the speeds ``v_i = (L_i - c_A1) / b_A1`` (its link friction's
    Coulomb ``c`` and viscous ``b`` parts, Fig. 4); the joint is driven at the speeds that put
    the ripple at the same frequencies (``v_i`` times its ripple period over A1's, capped at
    :data:`RAMP_MAX_VELOCITY`) by the torque its own friction balances there,
    ``c + b v`` (``c + b v`` with ``c = 0, b = bl`` when the simulator's link friction is off).
    On A1 this returns ``levels`` exactly. With A1's levels a light link (sim-A6: ``b`` 0.6
    against 15 N m s/rad) runs at 5-12 rad/s, through and past the torque loop's resonance,
    and sim-A7 trips the ramp's 2 rad/s bound before 200 samples are fitted.
    """
    from lbrtrack.simulation.config import LinkFrictionSettings

    c, b, kind = _coulomb_viscous(config)
    ref = LinkFrictionSettings()
    c1, b1 = (ref.coulomb, ref.viscous) if kind else (0.0, PAPER_A1.bl)
    speed_scale = _ripple_speed_scale(config)
    out = []
    for level, v in zip(levels, _scaled_speeds(levels, c1, b1, speed_scale), strict=True):
        if c == c1 and b == b1 and speed_scale == 1.0 and v < RAMP_MAX_VELOCITY:
            out.append(float(level))  # A1 itself: its own levels, bit for bit
        else:
            out.append(c + b * v)
    return tuple(out)


def simulated_ripple_ramp(
    config: JointSimConfig,
    *,
    levels: Sequence[float] | None = None,
    hold: float = 2.0,
    seed: int = 0,
) -> Log:
    """Constant-torque holds ``+level, -level`` (``hold`` s each) in torque mode, as a log.

    ``levels`` N m; None: :func:`joint_ramp_levels` of the joint (A1's :data:`RAMP_LEVELS`
    on A1).
    """
    if levels is None:
        levels = joint_ramp_levels(config)
        static = config.nonideal.link_friction
        if static.enabled and min(levels) < static.static:
            # below the breakaway the link sticks (and the ripple stalls it): hold the speeds
            return _speed_ramp(config, joint_ramp_speeds(config), hold=hold, seed=seed)
    sim = JointSimulator(config, seed=seed)
    steps = TorqueSteps(levels=tuple(levels), hold=hold, rest=0.5)
    res = run_experiment(
        SimulatorConnection(sim), steps.signal(config.dt), SafetyBounds(max_position=3.0)
    )
    return make_log(res.columns, {"source": "simulated ripple ramp"}, source="simulated ramp")


def joint_ramp_speeds(config: JointSimConfig) -> tuple[float, ...]:
    """The link speeds (rad/s) of :func:`joint_ramp_levels` on the joint of ``config``: A1's
    ramp speeds times the joint's ripple period over A1's, capped at
    :data:`RAMP_MAX_VELOCITY`."""
    from lbrtrack.simulation.config import LinkFrictionSettings

    ref = LinkFrictionSettings()
    return _scaled_speeds(RAMP_LEVELS, ref.coulomb, ref.viscous, _ripple_speed_scale(config))


def _ripple_speed_scale(config: JointSimConfig) -> float:
    """The joint's ripple period over A1's (1 when the simulator's ripple is off): the factor
    that puts the joint's ripple at A1's ramp frequencies."""
    from lbrtrack.simulation.config import HARMONIC_DRIVE_PERIOD

    ripple = config.nonideal.ripple
    return ripple.period / HARMONIC_DRIVE_PERIOD if ripple.enabled else 1.0


def _scaled_speeds(
    levels: Sequence[float], coulomb: float, viscous: float, scale: float
) -> tuple[float, ...]:
    """A1's ramp speeds ``(L - coulomb) / viscous`` (rad/s) of the torque ``levels`` (N m),
    times ``scale``, capped at :data:`RAMP_MAX_VELOCITY`."""
    return tuple(min((float(lv) - coulomb) / viscous * scale, RAMP_MAX_VELOCITY) for lv in levels)


#: The speed loop of :func:`_speed_ramp`: bandwidth (Hz) and integral corner (Hz), below the
#: ripple's fundamental at the slow speed (6.5 Hz) so that the ripple passes into the residual.
SPEED_LOOP_HZ = (1.0, 0.3)


def _speed_ramp(config: JointSimConfig, speeds: Sequence[float], *, hold: float, seed: int) -> Log:
    """``+v, -v`` holds (``hold`` s each, 0.5 s rest before each pair) by a slow PI speed loop
    on the motor velocity with the joint's friction ``c + b v`` fed forward, as a log.

    The ripple fit's residual is the motor's (eq. 6, ``tau_d``, ``tau_J``, ``theta_m``), so a
    closed-loop ramp is fitted as an open-loop one; the loop only keeps a light link moving
    at a speed the constant torque cannot hold (static friction above the torque that balances
    the slow speed). Stops (zero torque) if the link leaves 3 rad or passes 2 rad/s.
    """
    dt = config.dt
    p = config.params
    lf = config.nonideal.link_friction
    c, b = (lf.coulomb, lf.viscous) if lf.enabled else (0.0, p.bl)
    inertia = p.Jc + p.Jl
    kv = 2.0 * math.pi * SPEED_LOOP_HZ[0] * inertia
    ki = 2.0 * math.pi * SPEED_LOOP_HZ[1] * kv
    n_hold, n_rest = round(hold / dt), round(0.5 / dt)
    ref = []
    for v in speeds:
        ref += [np.zeros(n_rest), np.full(n_hold, v), np.full(n_hold, -v)]
    ref.append(np.zeros(n_rest))
    v_ref = np.concatenate(ref)
    n = v_ref.size
    sim = JointSimulator(config, seed=seed)
    t = np.arange(n) * dt
    tau_d, theta, tau_j = np.zeros(n), np.zeros(n), np.zeros(n)
    a = math.exp(-2.0 * math.pi * 20.0 * dt)
    theta0 = prev = sim.theta_m
    w = integ = 0.0
    stopped = False
    for k in range(n):
        q = sim.theta_m
        theta[k], tau_j[k] = q, sim.tau_J
        w = a * w + (1.0 - a) * (q - prev) / dt
        prev = q
        stopped = stopped or abs(q - theta0) > 3.0 or abs(w) > 2.0
        vr = v_ref[k]
        if stopped or vr == 0.0:
            integ = 0.0
            cmd = 0.0
        else:
            err = vr - w
            integ += ki * err * dt
            cmd = math.copysign(c, vr) + b * vr + kv * err + integ
        tau_d[k] = cmd
        sim.step(cmd)
    cols = {"t": t, "tau_d": tau_d, "theta_m": theta, "tau_J": tau_j}
    return make_log(cols, {"source": "simulated ripple speed ramp"}, source="simulated ramp")


def identify_simulated_ripple(config: JointSimConfig, *, seed: int = 0, **kw: object) -> RippleFit:
    """:func:`simulated_ripple_ramp` then the harmonic fit with the joint's observable model."""
    log = simulated_ripple_ramp(config, seed=seed)
    return identify_ripple(log, config.observable_params(), **kw)  # type: ignore[arg-type]


def _row(run, label: str, mode: str, extra: dict[str, object] | None = None) -> dict[str, object]:
    m = run.metrics
    row: dict[str, object] = {
        "controller": label,
        "compensation": mode,
        "max_error": m.max_error,
        "velocity_oscillation": m.velocity_oscillation,
        "torque_ripple": m.torque_ripple,
        "feedback_ripple": m.feedback_ripple,
    }
    row.update(extra or {})
    return row


def compensation_rows(
    names: Sequence[str],
    config: JointSimConfig,
    ripple: RippleModel,
    *,
    modes: Sequence[str] = ("none", "feedforward", "spatial"),
    trajectory: Trajectory | None = None,
    seed: int = 0,
    **controller_options: object,
) -> list[dict[str, object]]:
    """One row per controller and compensation mode (SI units)."""
    traj = trajectory or AccelSquareWave(1.2, 0.5, start=0.2)
    rows = []
    for mode in modes:
        res = run_tracking(
            names,
            traj,
            config,
            seed=seed,
            ripple=ripple,
            ripple_compensation=mode,
            **controller_options,
        )
        rows += [_row(r, r.name, mode) for r in res.runs]
    return rows


def pole_frequency_rows(
    config: JointSimConfig,
    ripple: RippleModel,
    *,
    frequencies_hz: Sequence[float] = (9.5, 11.5, 12.0, 13.0, 14.0, 15.0),
    modes: Sequence[str] = ("none", "feedforward"),
    seed: int = 0,
) -> list[dict[str, object]]:
    """FSF with the pole set ``(f, f - 0.5, 7.5, 7)`` Hz for each ``f``, per mode.

    A pole set the design cannot place (or whose run faults) is a row with ``error`` set.
    """
    traj = AccelSquareWave(1.2, 0.5, start=0.2)
    rows = []
    for f in frequencies_hz:
        poles = (float(f), float(f) - 0.5, 7.5, 7.0)
        for mode in modes:
            try:
                res = run_tracking(
                    ["fsf"],
                    traj,
                    config,
                    seed=seed,
                    fsf_poles_hz=poles,
                    ripple=ripple,
                    ripple_compensation=mode,
                )
            except LbrtrackError as exc:
                rows.append({"poles_hz": poles, "compensation": mode, "error": str(exc)})
                continue
            run = res.runs[0]
            rows.append(_row(run, "fsf", mode, {"poles_hz": poles, "faults": run.metrics.faults}))
    return rows


def markdown_table(rows: Sequence[dict[str, object]]) -> str:
    """Rows of :func:`pole_frequency_rows` or :func:`compensation_rows` as a Markdown table
    (mrad, mrad/s, N m)."""
    head = (
        "| controller | poles [Hz] | compensation | max err [mrad] | vel osc [mrad/s] "
        "| τd ripple [N m] | feedback ripple [N m] |\n|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for r in rows:
        poles = r.get("poles_hz")
        ptxt = "—" if poles is None else ", ".join(f"{p:g}" for p in poles)  # type: ignore[union-attr]
        if "error" in r:
            lines.append(f"| fsf | {ptxt} | {r['compensation']} | {r['error']} | | | |")
            continue
        lines.append(
            f"| {r.get('controller', 'fsf')} | {ptxt} | {r['compensation']} "
            f"| {1e3 * r['max_error']:.2f} | {1e3 * r['velocity_oscillation']:.2f} "  # type: ignore[operator]
            f"| {r['torque_ripple']:.3f} | {r['feedback_ripple']:.3f} |"
        )
    return "\n".join(lines)


def perturbed(model: RippleModel, amplitude_scale: float, phase_shift: float) -> RippleModel:
    """``model`` with every amplitude scaled and every phase shifted (rad): a model error."""
    return replace(
        model,
        amplitude=tuple(a * amplitude_scale for a in model.amplitude),
        phase=tuple(p + phase_shift for p in model.phase),
    )
