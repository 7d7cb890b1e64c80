"""``lbrtrack experiment tracking``: the controllers of Sec. V on the simulator (Fig. 8).

Before anything runs, the reference is checked against the joint's limits
(:mod:`lbrtrack.experiments.feasibility`: position range, velocity, acceleration, jerk and snap
bounds, the torque it needs with the feedback's margin; the data-sheet table ``IIWA14_LIMITS``
of the chosen joint): a reference beyond them ends with exit 2 and one line naming the option
(for ``--trajectory csv`` the file and line) and the limit. The controllers run with the
chosen joint's limits (A7's 40 N m, not A1's 320). A law whose run latched a fault, tripped
the saturation watchdog or passed a physical limit is shown in the table's ``fault`` column
and the JSON's ``faulted``, and the command exits 1 naming it (after writing its logs and plot).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from lbrtrack.cli.common import (
    TRAJECTORY_AMPLITUDE,
    add_json_argument,
    add_output_argument,
    add_params_argument,
    add_progress_argument,
    bounded_int,
    check_trajectory_length,
    finish,
    format_mapping,
    half_period,
    positive_float,
    progress,
    seed_arg,
)
from lbrtrack.cli.designargs import add_design_arguments, design_from_args, design_options
from lbrtrack.cli.feedforwardargs import add_feedforward_arguments, feedforward_options
from lbrtrack.control.fsf import design_summary
from lbrtrack.control.gains import FSFGains
from lbrtrack.control.runtime.limits import IIWA14_LIMITS, JointLimits
from lbrtrack.control.zdesign import sampled_loop_report
from lbrtrack.core.modes import is_position_mode
from lbrtrack.errors import ParameterError
from lbrtrack.experiments import (
    EXPERIMENT_CONTROLLERS,
    OpticalTracker,
    friction_from_simulation,
    run_tracking,
)
from lbrtrack.experiments.feasibility import (
    Demand,
    Infeasible,
    InfeasibleReferenceError,
    check_feasible,
    reference_demand,
)
from lbrtrack.experiments.lawdefaults import LAW_FEEDFORWARD, PER_LAW, tracking_law_options
from lbrtrack.model.paramfile import resolve_param_file
from lbrtrack.simulation import NonIdealities
from lbrtrack.simulation.config import sim_config_from_param_file
from lbrtrack.trajectories import AccelSquareWave, Sinusoid, load_csv_trajectory

__all__ = [
    "register",
    "run",
]


_COLUMNS = (
    ("max_error", "max err", 1e3, "mrad"),
    ("rms_error", "rms err", 1e3, "mrad"),
    ("steady_state_error", "ss err", 1e3, "mrad"),
    ("velocity_oscillation", "vel osc", 1e3, "mrad/s"),
    ("velocity_oscillation_hz", "osc f", 1.0, "Hz"),
    ("torque_ripple", "tau ripple", 1.0, "N m"),
    ("feedback_ripple", "fb ripple", 1.0, "N m"),
    ("peak_torque", "peak tau", 1.0, "N m"),
)


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("experiment", help="run the paper's experiments on the simulator")
    inner = parser.add_subparsers(dest="experiment", metavar="EXPERIMENT")
    inner.required = True
    p = inner.add_parser("tracking", help="Sec. V / Fig. 8: controllers on one trajectory")
    p.add_argument(
        "--controllers",
        default=",".join(EXPERIMENT_CONTROLLERS),
        help=f"comma-separated, from {','.join(EXPERIMENT_CONTROLLERS)} (default: all)",
    )
    p.add_argument(
        "--trajectory",
        choices=("accel-square", "sinusoid", "csv"),
        default="accel-square",
        help="A1's desired motion (accel-square)",
    )
    p.add_argument(
        "--amplitude",
        type=float,
        default=None,
        help="accel-square: rad/s^2 (default 1.2, Sec. V); sinusoid: rad (default 0.2)",
    )
    p.add_argument(
        "--half-period", type=half_period, default=0.5, help="accel-square half-period, s (<= 60)"
    )
    p.add_argument(
        "--cycles",
        type=bounded_int(100_000, "the trajectory is tabulated"),
        default=1,
        help="accel-square periods of 4 half-periods, count (1)",
    )
    p.add_argument(
        "--rise-time", type=float, default=0.0, help="accel-square corner ramp, s (0 = ideal)"
    )
    p.add_argument("--frequency", type=positive_float, default=0.5, help="sinusoid frequency, Hz")
    p.add_argument(
        "--csv", type=Path, metavar="FILE", help="recorded path to replay (--trajectory csv)"
    )
    p.add_argument(
        "--joint",
        choices=JOINT_CHOICES,
        default=None,
        help="the simulated arm's joint to run on: A1 (the paper's, the default) or A2-A7 of"
        " the emulated arm (its parameters, sim-A2..A7, and its non-idealities scaled to its"
        " drive); not with --params",
    )
    p.add_argument("--ideal", action="store_true", help="simulate without non-idealities")
    p.add_argument("--seed", type=seed_arg, default=0, help="simulator noise seed (0)")
    add_output_argument(
        p,
        type=Path,
        metavar="DIR",
        help="write one CSV log per controller into this folder (tracking-NAME.csv)",
        old=("--record",),
    )
    p.add_argument("--plot", type=Path, metavar="PNG", help="also write Fig. 8 here")
    p.add_argument(
        "--ripple-compensation",
        choices=("none", "feedforward", "spatial"),
        default="feedforward",
        help="gearing-ripple compensation of every torque controller: position-indexed"
        " feedforward or spatial notch on tau_J (the [ripple] table of --params, else the"
        " ripple identified from a simulated constant-velocity ramp first; default"
        " feedforward, measured best: docs/controllers.md; none: uncompensated)",
    )
    add_feedforward_arguments(
        p,
        default=PER_LAW,
        extra=(
            (
                PER_LAW,
                "each law its measured best: pd and pd-stiffness their own, fsf model-following,"
                " fsf-aggressive model, model-based model on its robust design",
            ),
        ),
    )
    add_progress_argument(p)
    add_params_argument(p)
    add_design_arguments(p)
    add_json_argument(p)
    p.set_defaults(func=run)


def _amplitude(args: argparse.Namespace) -> float:
    """``--amplitude``, else the trajectory's own default (``TRAJECTORY_AMPLITUDE``, the one
    table ``run`` and ``track`` use too)."""
    if args.amplitude is not None:
        return args.amplitude
    return TRAJECTORY_AMPLITUDE.get(args.trajectory, 0.0)


def _trajectory(args: argparse.Namespace):
    amplitude = _amplitude(args)
    if args.trajectory == "accel-square":
        wave = AccelSquareWave(
            amplitude,
            args.half_period,
            cycles=args.cycles,
            start=0.2,
            rise_time=args.rise_time,
        )
        return check_trajectory_length(wave, "--half-period/--cycles")
    if args.trajectory == "sinusoid":
        sine = Sinusoid(
            amplitude,
            args.frequency,
            phase=-1.5707963267948966,
            offset=amplitude,
            start=0.2,
            duration=2.0 / args.frequency,
        )
        return check_trajectory_length(sine, "--frequency")
    if args.csv is None:
        raise ParameterError("--trajectory csv needs --csv FILE")
    return load_csv_trajectory(args.csv)


#: ``--joint`` choices: the simulated arm's joints (``lbrtrack.simulation.arm``).
JOINT_CHOICES = ("A1", "A2", "A3", "A4", "A5", "A6", "A7")


def _joint_source(args: argparse.Namespace):
    """The parameter file (or preset) and the simulator configuration the run uses."""
    if args.joint is None or args.joint == "A1":
        if args.joint is not None and args.params != "paper-a1":
            raise ParameterError("--joint and --params name the joint twice; give one of them")
        source = resolve_param_file(args.params)
        return source, sim_config_from_param_file(source)
    if args.params != "paper-a1":
        raise ParameterError("--joint and --params name the joint twice; give one of them")
    from lbrtrack.model.paramfile import ParamFile
    from lbrtrack.simulation.arm import default_arm_configs

    config = default_arm_configs()[JOINT_CHOICES.index(args.joint)]
    source = ParamFile(joint=config.params, source=f"simulated arm joint {args.joint}")
    return source, config


def _joint_limits(args: argparse.Namespace) -> JointLimits:
    """The chosen joint's data-sheet limits (``IIWA14_LIMITS``; A1's with ``--params``)."""
    return IIWA14_LIMITS[JOINT_CHOICES.index(args.joint or "A1")]


def _csv_line(path: Path, t: float) -> int:
    """The line of ``path`` (1-based, as the reader counts) whose time is nearest ``t`` s."""
    best, line_no, column = None, 0, None
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if column is None:
            column = cells.index("t") if "t" in cells else 0
            continue
        try:
            gap = abs(float(cells[column]) - t)
        except (IndexError, ValueError):
            continue
        if best is None or gap < best:
            best, line_no = gap, n
    return line_no


def _where(args: argparse.Namespace, bad: Infeasible) -> str:
    """The option(s) that set the refused peak, with their values."""
    a = _amplitude(args)
    if args.trajectory == "csv":
        return f"--csv {args.csv}: line {_csv_line(args.csv, bad.t)}"
    if args.trajectory == "sinusoid":
        if bad.quantity == "position":
            return f"--amplitude {a:g} rad"
        return f"--amplitude {a:g} rad at --frequency {args.frequency:g} Hz"
    if bad.quantity in ("jerk", "snap"):
        return f"--rise-time {args.rise_time:g} s at --amplitude {a:g} rad/s^2"
    if bad.quantity in ("position", "velocity"):
        return f"--amplitude {a:g} rad/s^2 at --half-period {args.half_period:g} s"
    return f"--amplitude {a:g} rad/s^2"


def check_reference(
    args: argparse.Namespace, trajectory, params, friction, limits: JointLimits
) -> Demand:
    """The reference's :class:`Demand`, or :class:`InfeasibleReferenceError` (exit 2) naming the
    option and the limit it passes."""
    demand = reference_demand(trajectory, params, friction)
    bad = check_feasible(demand, limits)
    if bad is None:
        return demand
    joint = args.joint or "A1"
    raise InfeasibleReferenceError(f"{_where(args, bad)}: {bad.text(joint)}", bad, demand, joint)


def _ripple_model(args: argparse.Namespace, source, config, names):
    """The ripple model the compensation runs with, and a JSON record of where it came from
    (none without a torque controller among ``names``: the position mode is not compensated)."""
    if args.ripple_compensation == "none" or all(is_position_mode(n) for n in names):
        return None, None
    if source.ripple is not None:
        return source.ripple, {"source": source.source, "model": source.ripple.as_dict()}
    from lbrtrack.experiments.ripple_compensation import identify_simulated_ripple

    try:
        fit = identify_simulated_ripple(config, seed=args.seed)
    except ParameterError as exc:
        # the ramp's torque levels are A1's: a light joint (sim-A7) runs through them too fast
        # for the fit; the run goes on uncompensated and says so
        return None, {"source": None, "model": None, "refused": str(exc)}
    return fit.model, {
        "source": "identified from a simulated ramp",
        "model": fit.model.as_dict(),
        "fit": fit.as_dict(),
    }


def _per_law_options(args: argparse.Namespace, source, config, design, options):
    """``law_options`` of the per-law defaults (None unless ``--feedforward per-law``)."""
    if args.feedforward != PER_LAW:
        return None
    from lbrtrack.control.runtime.feedforward import DEFAULT_FOLLOWING_POLES_HZ

    # a design asked for (--poles-hz, a [design] table, a named design) runs as it is on
    # fsf and model-based; else model-based takes its robust design
    asked = bool(args.poles_hz) or source.design is not None
    asked = asked or options["method"] not in (None, "sampled")
    asked = asked or options["derivative_cutoff_hz"] is None
    # the internal loop's poles scale with fsf's joint-scaled design unless asked for
    following = None
    if args.following_poles_hz is None:
        following = feedforward_options(args).get("following_poles_hz", DEFAULT_FOLLOWING_POLES_HZ)
    return tracking_law_options(
        config.observable_params(),
        design=design if asked else None,
        following_poles_hz=following,  # type: ignore[arg-type]
    )


def run(args: argparse.Namespace) -> int:
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    source, config = _joint_source(args)
    if args.ideal:
        config = replace(config, nonideal=NonIdealities.off())
    # the reference first: nothing designed, identified or run on one the joint cannot do
    limits = _joint_limits(args)
    trajectory = _trajectory(args)
    friction = source.friction or friction_from_simulation(config)
    demand = check_reference(args, trajectory, config.observable_params(), friction, limits)
    design = design_from_args(args, source)
    options = design_options(args)
    law_options = _per_law_options(args, source, config, design, options)
    with progress(args, "experiment tracking"):
        ripple, ripple_info = _ripple_model(args, source, config, names)
        compensation = args.ripple_compensation if ripple is not None else "none"
        result = run_tracking(
            names,
            trajectory,
            config,
            seed=args.seed,
            tracker=OpticalTracker(),
            design_model=options["model"],
            design_cutoff_hz=options["derivative_cutoff_hz"],
            design_method=options["method"],
            design=design,
            friction=source.friction,
            ripple=ripple,
            ripple_compensation=compensation,
            law_options=law_options,
            limits=limits,
            **feedforward_options(args),
        )
    summary = result.summary()
    summary["demand"] = demand.as_dict()
    summary["limits"] = {
        "position": limits.position,
        "velocity": limits.velocity,
        "acceleration": limits.acceleration,
        "torque": limits.torque,
    }
    faulted = result.faulted_runs()
    summary["feedforward"] = args.feedforward
    summary["law_feedforward"] = {
        r.name: r.description["feedforward"] for r in result.runs if "feedforward" in r.description
    }
    summary["ripple_compensation"] = compensation
    summary["joint"] = args.joint or "A1"
    summary["ripple"] = ripple_info
    summary["gains"] = {
        r.name: r.description.get("gains") for r in result.runs if "gains" in r.description
    }
    summary["design"] = design_summary(design) if design is not None else None
    # the designs the per-law defaults gave a law instead (scaled to the joint, robust)
    summary["law_designs"] = {
        n: design_summary(o["design"])
        for n, o in (law_options or {}).items()
        if n in names and o.get("design") is not None and o["design"] is not design
    }
    summary["sampled_loops"] = {
        r.name: sampled_loop_report(
            config.observable_params(), FSFGains(**r.description["gains"])
        ).as_dict()
        for r in result.runs
        if "gains" in r.description
    }
    if args.plot is not None:
        from lbrtrack.experiments.plot import plot_fig8

        summary["plot"] = str(plot_fig8(result, args.plot))
    if args.output is not None:
        from lbrtrack.recording import write_log

        args.output.mkdir(parents=True, exist_ok=True)
        summary["logs"] = {}
        for r in result.runs:
            path = args.output / f"tracking-{r.name}.csv"
            write_log(
                path,
                r.log_columns(),
                {"source": "lbrtrack experiment tracking", "controller": r.name},
            )
            summary["logs"][r.name] = str(path)
    failures = [f"{name}: {', '.join(o)}" for name, o in faulted.items()]
    if args.json:
        return finish("experiment tracking", summary, failures, as_json=True)
    described = summary["trajectory"]
    shown = format_mapping(described) if isinstance(described, dict) else described
    print(f"trajectory: {shown}")
    print(f"band: {result.band_hz[0]:g}-{result.band_hz[1]:g} Hz")
    print(f"feedforward: {args.feedforward}")
    if law_options is not None:
        print(
            "  per law: "
            + ", ".join(f"{n} {LAW_FEEDFORWARD[n] or 'own'}" for n in names if n in LAW_FEEDFORWARD)
        )
    if design is not None:
        d = summary["design"]
        gains_text = ", ".join(f"{k} {v:.5g}" for k, v in d["gains"].items())
        which = ", ".join(n for n in ("fsf", "model-based") if n not in summary["law_designs"])
        print(f"design {d['name']} ({which or 'none'}): poles {d['poles_hz']} Hz; {gains_text}")
    for name, d in summary["law_designs"].items():
        print(f"  {name} per-law design {d['name']}: poles {d['poles_hz']} Hz")
    for name, loop in summary["sampled_loops"].items():
        print(
            f"  {name:15s} sampled loop: GM {loop['gain_margin_db']:.2f} dB, PM"
            f" {loop['phase_margin_deg']:.1f} deg, DM {loop['delay_margin_samples']:.2f} samples,"
            " poles "
            + ", ".join(f"{p['hz']:.1f}/{p['zeta']:.2f}" for p in loop["sampled_poles_hz"])
            + " Hz/zeta"
        )
    if ripple_info is not None and ripple_info["model"] is None:
        print(
            f"ripple compensation: none (asked {args.ripple_compensation}; the simulated ramp"
            f" could not be fitted: {ripple_info['refused']})"
        )
    elif ripple_info is not None:
        m = ripple_info["model"]
        print(
            f"ripple compensation: {args.ripple_compensation} ({ripple_info['source']}):"
            f" harmonics {m['harmonics']}, amplitude "
            + ", ".join(f"{a:.3f}" for a in m["amplitude"])
            + " N m"
        )
    head = f"{'controller':15s}" + "".join(f"{label:>12s}" for _, label, _, _ in _COLUMNS)
    units = f"{'':15s}" + "".join(f"{'[' + u + ']':>12s}" for *_, u in _COLUMNS)
    print(head + "  fault")
    print(units)
    for r in result.runs:
        m = r.metrics.as_dict()
        row = f"{r.name:15s}" + "".join(f"{m[k] * s:12.3f}" for k, _, s, _ in _COLUMNS)
        print(row + "  " + (", ".join(r.outcome) or "-"))
    if "plot" in summary:
        print(f"plot: {summary['plot']}")
    for name, path in summary.get("logs", {}).items():
        print(f"log {name}: {path}")
    # 0 when every law's run was clean; else 1 with a line per faulted law on stderr (the
    # table, logs and plot are written)
    return finish("experiment tracking", summary, failures, as_json=False)
