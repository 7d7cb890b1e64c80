"""The demo: the whole system on the built-in emulated robot, end to end.

1. Start the emulated LBR iiwa (A1 the paper's joint with every non-ideality of the simulator):
   for ``--quick`` in-process with the lockstep clock; otherwise as its own process
   (``lbrtrack emulate``) on the 1 kHz wall clock, as a real controller is, so that client and
   robot do not share one interpreter; its ground-truth trace is read back from its CSV.
2. Play a periodic exponential chirp on A1 through FRI (torque mode) and record it; then torque
   steps (Fig. 4) for the friction curve.
3. Identify ``Jc, bc, Jl, bl, K`` from the chirp (Sec. IV) and the link friction from the steps;
   draw Fig. 7 and the friction figure.
4. Design the full-state-feedback gains for the identified joint (Sec. V.C); this design (poles
   ``DemoConfig.poles_hz`` and ``design_method``, by default the sampled design chosen by
   ``benchmarks/sweep_design.py``) is the one the ``fsf`` and
   ``model-based`` runs use.
5. Condition a synthetic hand (human-like reaches, pauses, tremor, seen by a tracker with
   latency and noise) into the A1 target, and have the arm follow it through FRI with every
   controller and with the built-in position mode (the paper's Fig. 2 baseline).
6. Identify the gearing ripple from a constant-torque ramp through FRI
   (:mod:`lbrtrack.demo.ripple`) and run ``fsf`` on the hand once more with the identified
   ripple as the 1 kHz loop's feedforward (``hand-fsf-ripple.csv``).
7. Measure the endpoint error at the tip against the hand, the 22 Hz band oscillation, peak
   torques and the end-to-end latency, take the drop-outs and safety stops from the emulator's
   own statistics, and write ``index.html`` with the figures, the run's provenance and links to
   every file written beside it.

The hand is conditioned on the simulated clock by the same :class:`TargetConditioner` the live
``lbrtrack track`` runs in its background thread (``lbrtrack.targets.lockstep``), so every
controller sees the identical target; tracker latency is compensated by its prediction.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from lbrtrack.control.design import FSFDesign
from lbrtrack.control.fsf import fsf_design, require_sampled_stable
from lbrtrack.control.runtime.factory import DESIGN_CONTROLLERS
from lbrtrack.core.modes import command_mode, is_position_mode
from lbrtrack.demo.metrics import (
    endpoint_error,
    response_latency,
    robot_events,
)
from lbrtrack.demo.provenance import collect_run_info
from lbrtrack.demo.runs import (
    CHIRP_ATTEMPTS,
    DEMO_CONTROLLERS,
    RUN_ATTEMPTS,
    SETTLE_S,
    DemoConfig,
    DemoResult,
    HandRun,
    read_emulator_stats,
    robot,
    truth_from_trace,
)
from lbrtrack.errors import LogError, ParameterError
from lbrtrack.experiments.lawdefaults import PER_LAW, robust_design
from lbrtrack.experiments.metrics import band_rms
from lbrtrack.model.params import JointParams
from lbrtrack.recording import Log, read_log, write_log

__all__ = [
    "DEMO_CONTROLLERS",
    "DemoConfig",
    "DemoResult",
    "HandRun",
    "conditioning_config",
    "follow_hand",
    "hand_target",
    "law_designs",
    "measurement_noise",
    "read_emulator_stats",
    "record_chirp",
    "record_steps",
    "robot",
    "run_demo",
    "scored",
    "truth_from_trace",
]


def record_chirp(config: DemoConfig) -> Log:
    """Play the periodic chirp on A1 through FRI and write ``chirp.csv`` (project format)."""
    from lbrtrack.identification.excitation import ChirpSpec, SafetyBounds, WeakPositionLoop
    from lbrtrack.live.session import run_excitation_session

    spec = ChirpSpec(repeats=round(config.chirp_seconds / ChirpSpec().duration))
    reasons = []
    for attempt in range(1, CHIRP_ATTEMPTS + 1):
        with robot(config, f"chirp-{attempt}") as (link, _):
            log = run_excitation_session(
                spec.signal(1e-3),
                link=link,
                bounds=SafetyBounds(),
                loop=WeakPositionLoop(),
                metadata={"source": "lbrtrack demo", "excitation": "periodic exponential chirp"},
                handle_sigint=False,
            )
        if log.metadata.get("completed") == "yes":
            meta = {**log.metadata, "attempt": str(attempt)}
            return write_log(config.out_dir / "chirp.csv", log.columns, meta)
        reasons.append(log.metadata.get("completed", "?"))
        print(f"        chirp {attempt} interrupted ({reasons[-1]})", file=sys.stderr)
    raise ParameterError(f"demo: the chirp did not complete in {CHIRP_ATTEMPTS} tries: {reasons}")


#: Torque-step levels (N m) of the friction session, each held 2 s per sign: quick and full.
QUICK_STEP_LEVELS = (2.0, 4.0, 8.0)
STEP_LEVELS = (2.0, 3.0, 4.0, 6.0, 8.0, 10.0)


def record_steps(config: DemoConfig) -> tuple[Log | None, str]:
    """Play torque steps on A1 through FRI (Fig. 4) and write ``steps.csv``; the log, or None
    and why not (a friction curve is a figure of the report, not a step the demo needs)."""
    from lbrtrack.identification.excitation import SafetyBounds, TorqueSteps
    from lbrtrack.live.session import run_excitation_session

    steps = TorqueSteps(levels=QUICK_STEP_LEVELS if config.quick else STEP_LEVELS)
    with robot(config, "steps") as (link, _):
        log = run_excitation_session(
            steps.signal(1e-3),
            link=link,
            bounds=SafetyBounds(max_position=2.5, max_velocity=5.0),
            metadata={
                "source": "lbrtrack demo",
                "excitation": "torque steps",
                "levels": " ".join(f"{v:g}" for v in steps.levels),
            },
            handle_sigint=False,
        )
    completed = log.metadata.get("completed", "?")
    if completed != "yes":
        return None, f"the torque steps did not complete ({completed})"
    return write_log(config.out_dir / "steps.csv", log.columns, log.metadata), ""


def _poles_text(poles_hz: Sequence[complex | float]) -> str:
    """Closed-loop poles given in Hz (``s / 2 pi``) as their natural frequency and damping:
    ``"5 Hz zeta 0.65, 120 Hz zeta 0.60"`` (one entry per conjugate pair)."""
    parts = []
    for p in poles_hz:
        c = complex(p)
        if c.imag < 0.0:
            continue  # the pair's other half
        f = abs(c)
        parts.append(f"{f:.3g} Hz" if c.imag == 0.0 else f"{f:.3g} Hz zeta {-c.real / f:.2f}")
    return ", ".join(parts)


def conditioning_config(config: DemoConfig) -> Any:
    """The hand's :class:`~lbrtrack.targets.ConditioningConfig` in the demo.

    The stream's timestamps show the tracker's own processing (``t_send - t_capture``) but not
    the network transit after it (a one-way delay is not observable without synchronised
    clocks): with ``compensate_transit`` the tracker's known transit ``tracker_latency -
    tracker_processing`` is the conditioner's ``transit_floor``, so the prediction covers the
    whole latency; otherwise the transit (4 ms by default, 4.8 mm at the tip at 1.5 rad/s)
    remains as lag. With ``tremor_hz`` the filter estimates the hand's tremor beside its
    voluntary motion and the target leaves it out (the target's error against the hand halves,
    ``docs/targets.md``).

    Args:
        config: the demo's settings (``tracker_latency``, ``tracker_processing`` in s,
            ``compensate_transit``, ``tremor_hz`` in Hz).
    """
    from lbrtrack.targets import ConditioningConfig

    transit = config.tracker_latency - config.tracker_processing
    return ConditioningConfig(
        transit_floor=transit if config.compensate_transit else 0.0,
        filter_bandwidth_hz=config.filter_bandwidth_hz,
        measurement_noise=measurement_noise(config),
        tremor_hz=config.tremor_hz,
    )


def measurement_noise(config: DemoConfig) -> float:
    """The standard deviation of one mapped A1 sample the demo's conditioner assumes, rad.

    ``config.measurement_noise`` when given; else the tracker's per-axis noise
    (``tracker_noise``, m) seen as an azimuth from the nearest hand of the synthetic hand
    (``SyntheticHandConfig.distance_range[0]``, 0.6 m): 1e-4 m / 0.6 m = 1.7e-4 rad. The
    conditioner's default (5e-4 rad, three times that) is for a tracker of unknown noise;
    with the tremor resonator's own states for the tremor, the true noise lets the filter
    (with ``filter_bandwidth_hz`` 4 Hz) follow the start of a reach sooner
    (``docs/targets.md``).
    """
    from lbrtrack.targets.sources.synthetic import SyntheticHandConfig

    if config.measurement_noise is not None:
        return config.measurement_noise
    return config.tracker_noise / SyntheticHandConfig().distance_range[0]


def hand_target(config: DemoConfig) -> tuple[Any, Callable[[np.ndarray], np.ndarray]]:
    """The conditioned hand target (a trajectory) and the hand's true A1 angle ``f(t)`` (rad)."""
    from lbrtrack.targets import A1PointingMapping, TargetConditioner
    from lbrtrack.targets.lockstep import condition_lockstep
    from lbrtrack.targets.sources.paced import PathSource
    from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

    duration = config.hand_seconds
    hand = SyntheticHand(SyntheticHandConfig(seed=config.seed, duration=duration))
    mapping = A1PointingMapping(tip_radius=config.tip_radius)
    source = PathSource(
        hand,
        latency=config.tracker_latency,
        processing=config.tracker_processing,
        noise=config.tracker_noise,
        seed=config.seed + 1,
    ).start(0.0)
    theta0 = float(hand.cylindrical(np.array([0.0]))[0, 0])
    conditioner = TargetConditioner(mapping, conditioning_config(config), theta0=theta0)
    run = condition_lockstep(source.pending, conditioner, duration + 0.6)

    def true_angle(times: np.ndarray) -> np.ndarray:
        positions = hand.positions(np.asarray(times, dtype=float))
        out = np.empty(len(positions))
        previous = theta0
        for i, p in enumerate(positions):
            previous = mapping.angle(p, previous)
            out[i] = previous
        return out

    return run.as_trajectory(), true_angle


def scored(u: np.ndarray, config: DemoConfig) -> np.ndarray:
    """The samples of a hand run (times ``u`` s since commanding started) its tip error is
    measured on: from :data:`~lbrtrack.demo.runs.SETTLE_S` (the arm settles onto the target)
    to the end of the hand's motion, while the tracker sees the hand; with ``score_tail`` also
    the hold after the tracker's last frame.

    Args:
        u: sample times since commanding started, s.
        config: the demo's settings (``hand_seconds`` in s, ``score_tail``).
    """
    keep = u >= SETTLE_S
    return keep if config.score_tail else keep & (u <= config.hand_seconds)


def law_designs(config: DemoConfig, params: JointParams) -> dict[str, FSFDesign]:
    """The designs of the laws that do not run the shared FSF design: under
    :data:`~lbrtrack.experiments.lawdefaults.PER_LAW` (and no design asked for) the model-based
    law on :func:`~lbrtrack.experiments.lawdefaults.robust_design` placed on ``params`` (the
    identified joint) with the demo's design model and filter; else none.

    ``config`` is the demo's configuration (its feedforward choice, controllers and design
    model); ``params`` the identified joint (SI: kg m^2, N m s/rad, N m/rad). Returns each law's
    own design by name.
    """
    if config.feedforward != PER_LAW or config.design_asked:
        return {}
    if "model-based" not in config.controllers:
        return {}
    design = robust_design(
        params, model=config.design_model, derivative_cutoff_hz=config.design_cutoff_hz
    )
    return {"model-based": design}


def follow_hand(
    name: str,
    config: DemoConfig,
    params: JointParams,
    target: Any,
    true_angle: Callable[[np.ndarray], np.ndarray],
    design: FSFDesign | None = None,
    *,
    friction: Any = None,
    ripple: Any = None,
    ripple_compensation: str = "none",
    label: str | None = None,
) -> HandRun:
    """Run controller ``name`` on the hand target through FRI and measure it against the hand.

    ``design`` is the FSF design the ``fsf`` and ``model-based`` runs use (other controllers
    ignore it); ``ripple``/``ripple_compensation`` A1's ripple model and compensation;
    ``label`` names the run and its files (default ``name``); ``friction`` the identified link
    friction of the model-based feedforward.
    """
    from lbrtrack.live.session import run_tracking_session

    mode = command_mode(name)
    label = label or name
    torque = not is_position_mode(name)
    ff_options: dict[str, object] | None = None
    feedforward = config.law_feedforward(name)
    if torque and feedforward is not None:
        ff_options = {"feedforward": feedforward}
        if config.following_poles_hz is not None:
            ff_options["following_poles_hz"] = tuple(config.following_poles_hz)
    model_ff = torque and feedforward in ("model", "model-following")
    with robot(config, label, mode) as (link, trace):
        result = run_tracking_session(
            name,
            target,
            link=link,
            params=params,
            log_path=config.out_dir / f"hand-{label}.csv",
            handle_sigint=False,
            design=design if name in DESIGN_CONTROLLERS else None,
            ripple=ripple,
            ripple_compensation=ripple_compensation,
            friction=friction if name == "model-based" or model_ff else None,
            controller_options=ff_options,
        )
    period = 1e-3
    if trace is None:
        truth, offset = result.truth, 0.0
        emulator = result.emulator_stats
    else:  # compare what both CSV files hold (the same writer, the same rounding)
        written = read_log(config.out_dir / f"hand-{label}.csv", sampling_tolerance=math.inf)
        truth, offset = truth_from_trace(trace, written, period)
        emulator = read_emulator_stats(config.out_dir / f"emulator-{label}.json")
    if emulator is None:
        raise ParameterError(f"demo: the {label} session returned no emulator statistics")
    # the log's t is (cycle + 1) * period in the emulator's time once shifted by the offset
    last_cycle = round((result.log.t[-1] + offset) / period) - 1
    events = robot_events(emulator, last_cycle)
    active = result.active
    t = result.log.t[active]
    des = result.column("theta_l_des")[active]
    link_true = truth["theta_l_true"][active]
    theta_m_true = truth["theta_m_true"][active]
    tau_d = result.log.tau_d[active]
    # the trajectory is played relative to where A1 was when commanding started
    u = t - t[0]
    target_start = target.evaluate(np.array([0.0]))[0, 0]
    offset = des[0] - target_start
    hand = true_angle(u) + offset
    keep = scored(u, config)
    dt = 1e-3
    omega_m = np.gradient(theta_m_true, dt)
    _, vs_hand = endpoint_error(hand[keep], link_true[keep], config.tip_radius)
    _, vs_target = endpoint_error(des[keep], link_true[keep], config.tip_radius)
    return HandRun(
        name=label,
        t=u,
        theta_hand=hand,
        theta_des=des,
        theta_link=link_true,
        omega_m=omega_m,
        tau_d=tau_d,
        endpoint=vs_hand,
        endpoint_vs_target=vs_target,
        band_velocity=band_rms(omega_m, 1.0 / dt, config.band_hz, keep),
        band_velocity_target=band_rms(np.gradient(des, dt), 1.0 / dt, config.band_hz, keep),
        band_torque=band_rms(tau_d, 1.0 / dt, config.band_hz, keep),
        peak_torque=float(np.max(np.abs(tau_d))),
        latency=response_latency(hand[keep], link_true[keep], dt),
        dropouts=events.dropouts,
        session=result.summary,
        robot=events,
        emulator=emulator,
        tau_J=result.log.tau_J[active],
    )


def _ripple_step(
    result: DemoResult,
    params: JointParams,
    say: Callable[[str], None],
    timings: dict,
    hand: tuple[Any, Callable[[np.ndarray], np.ndarray]],
) -> None:
    """Identify the gearing ripple through FRI and compare compensation (``demo.ripple``); with
    an fsf hand run, run fsf on the hand again with the feedforward (``hand-fsf-ripple.csv``)."""
    from lbrtrack.demo.ripple import (
        check_against_log,
        hand_comparison,
        identify_ripple_through_fri,
    )

    config = result.config
    say("        gearing ripple: constant-torque ramp on A1 through FRI")
    t0 = time.monotonic()
    demo = identify_ripple_through_fri(config, params)
    hand_log = config.out_dir / "hand-fsf.csv"
    if hand_log.is_file():
        demo = check_against_log(demo, hand_log, params)
    m = demo.fit.model
    say(
        f"        ripple {m.amplitude[0]:.3f} +- {demo.fit.amplitude_interval[0]:.3f} N m"
        f" (harmonic {m.harmonics[0]}), phase {m.phase[0]:+.3f} rad"
    )
    timings["ripple"] = time.monotonic() - t0
    plain = next((r for r in result.runs if r.name == "fsf"), None)
    if plain is not None:
        say("        fsf following the hand again with the ripple feedforward")
        t0 = time.monotonic()
        target, true_angle = hand
        compensated = follow_hand(
            "fsf",
            config,
            params,
            target,
            true_angle,
            design=result.fsf,
            ripple=m,
            ripple_compensation="feedforward",
            label="fsf-ripple",
        )
        demo = hand_comparison(demo, plain, compensated)
        timings["fsf-ripple"] = time.monotonic() - t0
        a, b = plain, compensated
        say(
            f"        band motor velocity {a.band_velocity * 1e3:.2f} ->"
            f" {b.band_velocity * 1e3:.2f} mrad/s, tip error RMS {a.endpoint.rms * 1e3:.1f} ->"
            f" {b.endpoint.rms * 1e3:.1f} mm"
        )
    result.ripple = demo


def run_demo(
    config: DemoConfig,
    progress: Callable[[str], None] | None = None,
    command: Sequence[str] | None = None,
) -> DemoResult:
    """Run every step of the demo (module docstring) and write the report.

    ``command``: the command line's arguments after the program name, for the report (None:
    started from Python).
    """
    from lbrtrack.demo.figures import write_demo_report
    from lbrtrack.identification.pipeline import identify_logs, save_identified

    say = progress or (lambda text: print(text, file=sys.stderr, flush=True))
    info = collect_run_info(config.seed, command)
    config.out_dir.mkdir(parents=True, exist_ok=True)
    steps = 4 + len(config.controllers)
    timings: dict[str, float] = {}
    clock = "lockstep" if config.quick else "real-time 1 kHz"
    say(f"[1/{steps}] chirp on A1 through FRI ({config.chirp_seconds:g} s, {clock} emulator)")
    t0 = time.monotonic()
    chirp = record_chirp(config)
    timings["chirp"] = time.monotonic() - t0
    say("        torque steps on A1 through FRI for the friction curve (Fig. 4)")
    t0 = time.monotonic()
    steps_log, friction_note = record_steps(config)
    timings["torque steps"] = time.monotonic() - t0
    say(f"[2/{steps}] identifying the joint from {len(chirp)} samples")
    t0 = time.monotonic()
    try:
        ident = identify_logs(chirp, steps_log=steps_log)
    except LogError as exc:
        if steps_log is None:
            raise
        friction_note = f"no friction curve: {exc}"
        ident = identify_logs(chirp)
    if friction_note:
        say(f"        {friction_note}")
    save_identified(ident, config.out_dir / "identified.toml")
    params = replace(ident.params, name="identified-A1", Jl_fixed=None, Ke=None)  # free only
    timings["identify"] = time.monotonic() - t0
    say(
        f"        Jc={params.Jc:.3g} bc={params.bc:.3g} Jl={params.Jl:.3g} bl={params.bl:.3g}"
        f" K={params.K:.4g}"
    )
    fsf = fsf_design(
        params,
        config.poles_hz,
        model=config.design_model,
        derivative_cutoff_hz=config.design_cutoff_hz,
        method=config.design_method,
    )
    require_sampled_stable(fsf, params)  # refused before any hand run
    designs = law_designs(config, params)
    for design in designs.values():
        require_sampled_stable(design, params)
    filt = (
        "ideal derivatives"
        if fsf.derivative_cutoff_hz is None
        else f"{fsf.derivative_cutoff_hz:g} Hz filter"
    )
    say(f"[3/{steps}] full-state-feedback design at {_poles_text(fsf.poles_hz)} ({filt})")
    g = fsf.gains
    say(f"        Cp={g.Cp:.4g} Cd={g.Cd:.4g} Ct={g.Ct:.4g} Cu={g.Cu:.4g}")
    for name, design in designs.items():
        g = design.gains
        say(
            f"        {name}: its own design at {_poles_text(design.poles_hz)}, Cp={g.Cp:.4g}"
            f" Cd={g.Cd:.4g} Ct={g.Ct:.4g} Cu={g.Cu:.4g}"
        )
    result = DemoResult(
        config=config,
        identified=params,
        identification=ident,
        fsf=fsf,
        law_designs=designs,
        info=info,
        friction=ident.friction,
        friction_note=friction_note,
    )
    # the model-based feedforward uses the refined link friction (Coulomb, Stribeck, viscous bl)
    refined_friction = ident.greybox.link_friction if ident.refined else None
    target, true_angle = hand_target(config)
    for k, name in enumerate(config.controllers):
        say(
            f"[{4 + k}/{steps}] {name} following the hand ({config.hand_seconds:g} s of motion,"
            f" {target.duration + 0.5:.1f} s run)"
        )
        t0 = time.monotonic()
        earlier = 0
        for attempt in range(1, RUN_ATTEMPTS + 1):
            run = follow_hand(
                name,
                config,
                params,
                target,
                true_angle,
                design=designs.get(name, fsf),
                friction=refined_friction,
            )
            if run.dropouts == 0 or attempt == RUN_ATTEMPTS:
                break
            earlier += run.dropouts
            say(
                f"        the robot left commanding {run.dropouts} time(s) (connection quality);"
                f" re-arming and running {name} again ({attempt + 1}/{RUN_ATTEMPTS})"
            )
        run = replace(run, attempts=attempt, earlier_dropouts=earlier)
        timings[name] = time.monotonic() - t0
        say(
            f"        tip error max {run.endpoint.max * 1e3:.1f} mm, RMS"
            f" {run.endpoint.rms * 1e3:.1f} mm, latency {run.latency * 1e3:.1f} ms"
        )
        result.runs.append(run)
    _ripple_step(result, params, say, timings, (target, true_angle))
    say(f"[{steps}/{steps}] writing the report to {config.out_dir}")
    result.timings = timings
    result.report = write_demo_report(result)
    return result
