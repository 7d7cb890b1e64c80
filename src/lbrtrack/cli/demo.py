"""``lbrtrack demo``: the whole system on the built-in emulated robot, with an HTML report."""

from __future__ import annotations

import argparse
from pathlib import Path

from lbrtrack.cli.common import (
    add_acceleration_feedforward_argument,
    add_json_argument,
    add_progress_argument,
    add_schedule_argument,
    finish,
    positive_float,
    progress,
    seed_arg,
)
from lbrtrack.cli.designargs import add_design_arguments, design_options, parse_pole_tokens
from lbrtrack.cli.feedforwardargs import add_feedforward_arguments
from lbrtrack.core.vocabulary import EndReason
from lbrtrack.demo.pipeline import DEMO_CONTROLLERS, DemoConfig, DemoResult, run_demo
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.lawdefaults import PER_LAW
from lbrtrack.live.verdict import session_failures, target_failures
from lbrtrack.model.paramfile import resolve_param_file

__all__ = [
    "demo_failures",
    "register",
    "run",
    "write_mcap_copies",
]

#: The A1 demo's ``--feedforward`` when none is given: ``experiment tracking``'s per-law defaults
#: (the model-based law on its robust design, fsf model-following), measured on seeds 0-9
#: against the shared ``model`` (``LIVE_TARGET_FEEDFORWARD``, still available) in
#: ``docs/targets.md`` (the demo's budget).
DEMO_FEEDFORWARD = PER_LAW


def _design_settings(args: argparse.Namespace) -> dict[str, object]:
    """Poles, model and filter of the demo's FSF design: ``--poles-hz``, else the ``--params``
    file's ``[design]`` (placed anew on the identified joint), else the defaults."""
    options = design_options(args)
    if args.poles_hz:
        return {
            "poles_hz": tuple(parse_pole_tokens(args.poles_hz)),
            "design_model": options["model"],
            "design_cutoff_hz": options["derivative_cutoff_hz"],
            "design_method": options["method"],
        }
    if args.params is not None:
        table = resolve_param_file(args.params).design
        if table is None:
            raise ParameterError(f"{args.params}: no [design] table for the demo's FSF design")
        return {
            "poles_hz": table.requested_poles_hz or table.poles_hz,
            "design_model": table.model,
            "design_cutoff_hz": table.derivative_cutoff_hz,
            "design_method": table.method
            or ("ideal-derivative" if table.derivative_cutoff_hz is None else "filter-aware"),
        }
    return {
        "design_model": options["model"],
        "design_cutoff_hz": options["derivative_cutoff_hz"],
        "design_method": options["method"],
    }


def _check_options(args: argparse.Namespace, settings: dict[str, object]) -> None:
    """Refuse bad option values before any work starts (no chirp, no output folder): the
    controllers, the run lengths and the FSF poles, tried on the nominal joint."""
    from lbrtrack.control.fsf import fsf_design
    from lbrtrack.errors import DesignError
    from lbrtrack.model.params import PAPER_A1

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    unknown = [c for c in names if c not in DEMO_CONTROLLERS]
    if unknown or not names:
        raise ParameterError(
            f"--controllers: unknown {', '.join(unknown) or '(none given)'}; expected some of"
            f" {', '.join(DEMO_CONTROLLERS)}"
        )
    if args.chirp_seconds is not None and args.chirp_seconds < 16.0:
        raise ParameterError(
            f"--chirp-seconds must be >= 16 s (two 8 s periods), got {args.chirp_seconds:g}"
        )
    if args.hand_seconds is not None and args.hand_seconds < 3.0:
        raise ParameterError(f"--hand-seconds must be >= 3 s, got {args.hand_seconds:g}")
    if "poles_hz" in settings:
        try:
            fsf_design(
                PAPER_A1,
                settings["poles_hz"],  # type: ignore[arg-type]
                model=settings["design_model"],  # type: ignore[arg-type]
                derivative_cutoff_hz=settings["design_cutoff_hz"],  # type: ignore[arg-type]
                method=settings["design_method"],  # type: ignore[arg-type]
            )
        except (DesignError, ValueError) as exc:
            option = "--poles-hz" if args.poles_hz else f"--params {args.params} [design]"
            raise ParameterError(f"{option}: {exc}") from None


class _DefaultFeedforward(str):
    """``--feedforward`` not given: the A1 demo's default, told apart from the same name given
    on the command line (``--arm`` then runs each law with its own)."""

    __slots__ = ()


def run(args: argparse.Namespace) -> int:
    """Run the demo; progress on stderr, the summary on stdout (text or JSON)."""
    if args.arm:
        return _run_arm(args)
    args.feedforward = str(args.feedforward)
    settings = _design_settings(args)
    _check_options(args, settings)
    config = DemoConfig(
        **settings,  # type: ignore[arg-type]
        out_dir=Path(args.output),
        quick=args.quick,
        seed=args.seed,
        controllers=tuple(c.strip() for c in args.controllers.split(",") if c.strip()),
        chirp_s=args.chirp_seconds,
        hand_s=args.hand_seconds,
        feedforward=args.feedforward,
        following_poles_hz=(
            None if args.following_poles_hz is None else tuple(args.following_poles_hz)
        ),
    )
    with progress(args, "demo") as line:
        result = run_demo(config, progress=line.say, command=getattr(args, "argv", None))
    summary = result.summary()
    if args.log_format == "mcap":
        summary["mcap_logs"] = [str(p) for p in write_mcap_copies(config.out_dir)]
    failures = demo_failures(result)
    return finish("demo", summary, failures, as_json=args.json, printer=_print_summary)


def _run_arm(args: argparse.Namespace) -> int:
    """``demo --arm``: the whole arm follows a 3D hand on the emulated coupled arm."""
    from lbrtrack.demo.arm import ARM_DEMO_CONTROLLERS, ArmDemoConfig, run_arm_demo

    if args.feedforward == PER_LAW and not isinstance(args.feedforward, _DefaultFeedforward):
        raise ParameterError(
            f"--feedforward {PER_LAW}: the A1 demo's choice; --arm runs each law with its own"
            " unless one feedforward is given"
        )

    names = ARM_DEMO_CONTROLLERS
    if args.controllers != ",".join(DEMO_CONTROLLERS):
        names = tuple(c.strip() for c in args.controllers.split(",") if c.strip())
    config = ArmDemoConfig(
        out_dir=Path(args.output),
        quick=args.quick,
        seed=args.seed,
        controllers=names,
        schedule=args.schedule,
        acceleration_feedforward=args.acceleration_feedforward,
        feedforward="law"
        if isinstance(args.feedforward, _DefaultFeedforward)
        else str(args.feedforward),
        hand_s=args.hand_seconds
        if args.hand_seconds is not None
        else (6.0 if args.quick else 20.0),
    )
    summary = run_arm_demo(config)
    failures = [
        f"{name}: {f['ended']}"
        for name, f in summary["controllers"].items()
        if EndReason.of(f["ended"]) is not EndReason.DONE
    ]
    failures += [
        f"{j['joint']} identification: did not complete"
        for j in summary.get("arm_identification", {}).get("joints", [])
        if not j["completed"]
    ]
    return finish("demo", summary, failures, as_json=args.json, printer=_print_arm_summary)


def _print_arm_summary(summary: dict) -> None:
    print(f"{'controller':<16}{'max flange [mm]':>16}{'RMS flange [mm]':>16}{'limited [%]':>12}")
    for name, f in summary["controllers"].items():
        print(
            f"{name:<16}{1e3 * f['max_flange_m']:>16.2f}{1e3 * f['rms_flange_m']:>16.2f}"
            f"{100 * f['limited_share']:>12.1f}"
        )
    goals = summary.get("goals", {})
    if "rms_growth_with_load_error" in goals:
        print(
            f"{summary['best']} with load data {100 * goals['load_error']:+.0f} %: RMS"
            f" {100 * goals['rms_growth_with_load_error']:+.1f} %,"
            f" max {100 * goals['max_growth_with_load_error']:+.1f} %"
        )
    for row in summary["pole_spread"]:
        print(
            f"pole spread {row['joint']}: fixed {100 * row['max_fixed']:.1f} %,"
            f" scheduled {100 * row['max_scheduled']:.3f} %"
        )
    arm_id = summary.get("arm_identification")
    if arm_id:
        print(f"{'joint':<6}{'param':<6}{'true':>12}{'identified':>12}{'error':>9}{'goal':>7}")
        for j in arm_id["joints"]:
            for r in j["rows"]:
                print(
                    f"{r['joint']:<6}{r['parameter']:<6}{r['true']:>12.4g}{r['identified']:>12.4g}"
                    f"{100 * r['error']:>+8.1f}%{100 * r['goal']:>6.0f}%"
                    + ("" if r["ok"] else " missed")
                )
    print(f"best: {summary['best']}; report: {summary.get('report')}")


def write_mcap_copies(folder: Path) -> list[Path]:
    """Write ``LOG.mcap`` beside every log of the report folder (``chirp.csv``, ``steps.csv``,
    ``hand-*.csv``, ...: every CSV that reads as a log, same columns and metadata), except the
    emulator's ground-truth traces ``truth-*.csv``; the files written."""
    import math

    from lbrtrack.errors import LogError
    from lbrtrack.recording import read_log, write_log

    written = []
    for csv in sorted(folder.glob("*.csv")):
        if csv.name.startswith("truth-"):
            continue
        try:
            log = read_log(csv, sampling_tolerance=math.inf)
        except LogError:  # a table, not a log
            continue
        out = csv.with_suffix(".mcap")
        write_log(out, log)
        written.append(out)
    return written


def demo_failures(result: DemoResult) -> list[str]:
    """Every reason a controller's hand run did not complete (the session's, and a dead target
    pump), prefixed with its name."""
    return [
        f"{run.name}: {reason}"
        for run in result.runs
        for reason in (*session_failures(run.session), *target_failures(run.session))
    ]


def _print_loop(design: dict) -> None:
    """The sampled loop's margins and poles of a design summary, if it has them."""
    loop = design.get("sampled_loop")
    if loop:
        print(
            f"  sampled loop (1 kHz, delay 1): gain margin {loop['gain_margin_db']:.2f} dB, phase"
            f" margin {loop['phase_margin_deg']:.1f} deg, delay margin"
            f" {loop['delay_margin_samples']:.2f} samples; poles "
            + ", ".join(f"{p['hz']:.1f} Hz/{p['zeta']:.2f}" for p in loop["sampled_poles_hz"])
        )


def _print_summary(summary: dict) -> None:
    """The identified joint, the design and one table row per controller."""
    identified = ", ".join(f"{k}={v:.4g}" for k, v in summary["identified"].items() if k != "name")
    print(f"identified A1: {identified}")
    design = summary["design"]
    gains = ", ".join(f"{k}={v:.4g}" for k, v in design["gains"].items())
    print(f"FSF design {design['name']}: poles {design['poles_hz']} Hz, {design['model']}, {gains}")
    _print_loop(design)
    for name, own in summary.get("law_designs", {}).items():
        gains = ", ".join(f"{k}={v:.4g}" for k, v in own["gains"].items())
        print(f"{name}'s own design {own['name']}: poles {own['poles_hz']} Hz, {gains}")
        _print_loop(own)
    ff = summary.get("feedforward")
    if ff:
        laws = ", ".join(f"{k} {v}" for k, v in ff["laws"].items())
        print(f"feedforward {ff['choice']}: {laws}")
    print(
        f"{'controller':<16}{'max tip [mm]':>14}{'RMS tip [mm]':>14}{'band [rad/s]':>14}"
        f"{'peak tau':>10}{'latency [ms]':>14}"
    )
    for name, f in summary["controllers"].items():
        print(
            f"{name:<16}{1e3 * f['max_endpoint_m']:>14.2f}{1e3 * f['rms_endpoint_m']:>14.2f}"
            f"{f['band_velocity_rad_s']:>14.4f}{f['peak_torque_Nm']:>10.1f}"
            f"{1e3 * f['latency_s']:>14.1f}"
        )
    print(f"best: {summary['best']}; report: {summary['report']}")
    if summary.get("mcap_logs"):
        print(f"MCAP logs: {', '.join(summary['mcap_logs'])}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser(
        "demo",
        help="emulator -> chirp -> identification -> FSF design -> hand tracking -> report",
    )
    p.add_argument("--quick", action="store_true", help="lockstep emulator, short runs (seconds)")
    p.add_argument(
        "--arm",
        action="store_true",
        help="the whole arm: A2-A7 identified at their chosen poses (the table against the"
        " emulator's parameters), then seven joints designed on them follow a 3D hand with the"
        " flange (report OUT/arm/index.html; --quick: lockstep targets); each torque law with"
        " its own reference feedforward unless --feedforward is given",
    )
    p.add_argument("-o", "--output", default="lbrtrack-report", help="report folder")
    add_schedule_argument(p)
    add_acceleration_feedforward_argument(p, "--arm: ")
    p.add_argument("--seed", type=seed_arg, default=0, help="emulator and synthetic-hand seed")
    p.add_argument(
        "--log-format",
        choices=("csv", "mcap"),
        default="csv",
        help="mcap: also write every log as LOG.mcap beside its CSV (Foxglove;"
        " docs/logs.md); csv (default): CSV only",
    )
    p.add_argument(
        "--controllers",
        default=",".join(DEMO_CONTROLLERS),
        help=f"comma-separated (default: {','.join(DEMO_CONTROLLERS)})",
    )
    p.add_argument("--chirp-seconds", type=positive_float, default=None, help="chirp length, s")
    p.add_argument(
        "--hand-seconds", type=positive_float, default=None, help="hand motion length, s"
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="take the FSF design's poles, model and filter from this file's [design] table"
        " (placed anew on the identified joint)",
    )
    add_design_arguments(p)
    add_feedforward_arguments(
        p,
        default=DEMO_FEEDFORWARD,
        extra=(
            (
                PER_LAW,
                "A1 only: experiment tracking's per-law defaults, pd and pd-stiffness their own,"
                " fsf model-following, fsf-aggressive model, model-based model on its robust"
                " design",
            ),
        ),
    )
    # not given: the A1 demo's default above; --arm compares the laws, each with its own
    # (one feedforward for all makes pd and pd-stiffness, fsf and model-based the same law)
    p.set_defaults(feedforward=_DefaultFeedforward(DEMO_FEEDFORWARD))
    add_progress_argument(p)
    add_json_argument(p)
    p.set_defaults(func=run)
