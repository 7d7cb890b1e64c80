"""``lbrtrack identify``: fit the joint's parameters to chirp logs (Sec. IV, Fig. 7).

``lbrtrack identify FREE.csv [--fixed FIXED.csv] [--ke VALUE] [--steps STEPS.csv]
[--added ADDED.csv [--added-inertia 3.09]] [-o params.toml] [--plot fig7.png] [--json]``

Each log's kind is recognised from its content first (:mod:`lbrtrack.identification.logkind`):
a torque-step or ramp log given as a chirp, or a chirp given to ``--steps``, is refused (exit
status 2) with the command to run instead; so is a log of no recognised kind (a tracking log)
unless ``--any-kind``.

``lbrtrack identify --ripple RAMP.csv [TRACKING.csv ...] [--params FILE] [-o params.toml]``
fits the gearing ripple as harmonics of the motor position (:mod:`lbrtrack.identification.ripple`)
and writes the parameter file of ``--params`` (default ``-o``'s file if it exists) with a
``[ripple]`` table.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from lbrtrack.cli.common import (
    add_json_argument,
    add_progress_argument,
    emit_json,
    one_line,
    outputs_removed_on_failure,
    positive_float,
    progress,
)
from lbrtrack.errors import LbrtrackError, LogError
from lbrtrack.identification.logkind import LogClassification, LogKind, require_kind
from lbrtrack.identification.pipeline import (
    IdentificationOptions,
    identify_logs,
    save_identified,
)
from lbrtrack.identification.spectra import LowCoherenceWarning
from lbrtrack.model import resolve_params
from lbrtrack.recording import DEFAULT_SAMPLING_TOLERANCE, Log, read_log
from lbrtrack.recording.log import check_sampling_tolerance

__all__ = [
    "register",
    "run",
    "run_ripple",
]


def _band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected F_LO,F_HI in Hz, got {text!r}") from None
    return lo, hi


def _plot(result: object, path: str) -> None:
    """Write the Fig. 7 style figure; a path or format matplotlib cannot write is an error."""
    from lbrtrack.identification.plot import plot_identification

    try:
        plot_identification(result, path)
    except (OSError, ValueError) as exc:
        if isinstance(exc, LbrtrackError):
            raise
        raise LogError(f"--plot {path}: cannot write the figure ({exc})") from exc


def _harmonics(text: str) -> tuple[int, ...]:
    try:
        out = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected H1,H2,... integers, got {text!r}") from None
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"harmonics must be integers >= 1, got {text!r}")
    return out


def run_ripple(args: argparse.Namespace, tol: float) -> int:
    """``--ripple``: fit the ripple, write ``[ripple]`` into the parameter file."""
    from pathlib import Path

    from lbrtrack.cli.common import emit_json as _emit
    from lbrtrack.identification.ripple import identify_ripple
    from lbrtrack.model.paramfile import resolve_param_file, write_param_file

    logs = [read_log(p, sampling_tolerance=tol) for p in args.ripple]
    spec = args.params
    if spec is None and args.output and Path(args.output).exists():
        spec = args.output
    source = resolve_param_file(spec)
    fit = identify_ripple(
        logs,
        source.joint,
        harmonics=args.harmonics,
        period=None if args.search_period else args.period,
        delay_samples=args.delay,
    )
    if args.output:
        tables: dict = {}
        if spec is not None and Path(str(spec)).is_file():
            import tomllib

            raw = tomllib.loads(Path(str(spec)).read_text(encoding="utf-8"))
            tables = {k: v for k, v in raw.items() if k not in ("joint", "ripple")}
        tables["ripple"] = fit.as_table()
        with outputs_removed_on_failure(args.output):
            write_param_file(args.output, source.joint, tables)
    if args.json:
        out = fit.as_dict()
        out["params"] = source.source
        if args.output:
            out["params_file"] = args.output
        _emit(out)
        return 0
    m = fit.model
    print(f"period {m.period:.9g} rad (+-{fit.period_interval:.2g}), delay {fit.delay_samples}")
    print(f"{'harmonic':>8} {'amplitude [N m]':>22} {'phase [rad]':>20}")
    for h, a, da, p, dp in zip(
        m.harmonics, m.amplitude, fit.amplitude_interval, m.phase, fit.phase_interval, strict=True
    ):
        print(f"{h:8d} {a:12.4f} +- {da:<7.3g} {p:10.4f} +- {dp:<7.3g}")
    print(
        f"load dependence: {fit.load_coefficient:+.2e} +- {fit.load_interval:.2e} per N m"
        f" ({'significant' if fit.load_dependent else 'none detected'});"
        f" rms residual {fit.rms_residual:.3g} N m over {fit.points} samples"
    )
    if args.output:
        print(f"wrote {args.output}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Identify, then write the figure and the parameter file (both or neither) as asked."""
    tol = check_sampling_tolerance(args.sampling_tolerance, "--sampling-tolerance")
    if args.ripple:
        return run_ripple(args, tol)
    if args.free is None:
        raise LogError("identify needs FREE.csv (or --ripple RAMP.csv)")
    free = read_log(args.free, sampling_tolerance=tol)
    fixed = read_log(args.fixed, sampling_tolerance=tol) if args.fixed else None
    steps = read_log(args.steps, sampling_tolerance=tol) if args.steps else None
    added = read_log(args.added, sampling_tolerance=tol) if args.added else None
    if args.ke is not None and fixed is None:
        raise LogError("--ke needs a clamped log (--fixed FIXED.csv)")
    kinds = _check_kinds(args.any_kind, free=free, fixed=fixed, steps=steps, added=added)
    with progress(args, "identify"), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LowCoherenceWarning)
        options = IdentificationOptions(
            ke=args.ke,
            band_hz=args.band,
            fixed_band_hz=args.fixed_band,
            min_coherence=args.min_coherence,
            start=resolve_params(args.start),
            joint=args.joint,
            added_inertia=args.added_inertia,
            greybox=args.greybox,
        )
        result = identify_logs(free, fixed, steps, added_log=added, options=options)
    notes = [str(w.message) for w in caught if issubclass(w.category, LowCoherenceWarning)]
    if result.nonlinearity is not None and result.nonlinearity.warning():
        notes.append(result.nonlinearity.warning())
    with outputs_removed_on_failure(args.plot, args.output):
        if args.plot:
            _plot(result, args.plot)
        if args.output:
            save_identified(result, args.output)
    if args.json:
        out = result.as_dict()
        out["log_kind"] = {role: c.as_dict() for role, c in kinds.items()}
        out["warnings"] = notes
        if args.output:
            out["params_file"] = args.output
        emit_json(out)
        return 0
    for note in notes:
        print(f"lbrtrack identify: warning: {one_line(note)}", file=sys.stderr)
    print(f"{'param':9} {'value':>12} {'95% interval':>27}")
    for name, est in result.fit.estimates.items():
        if name in ("Jl_fixed", "Ke") and result.fixed is None:
            continue
        ci = f"[{est.low:.4g}, {est.high:.4g}]" if est.fitted else "(given)"
        print(f"{name:9} {est.value:12.5g} {ci:>27}")
    print(f"delay: {result.fit.delay} sample(s)")
    for r in result.fit.residuals:
        print(
            f"residual {r.environment:5} {r.output:7}: {r.magnitude_db_rms:.2f} dB rms,"
            f" {r.phase_deg_rms:.2f} deg rms over {r.n_bins} bins"
        )
    if result.friction is not None:
        c = result.friction.curve
        print(
            f"friction: Coulomb {c.coulomb:.3g} N m, viscous {c.viscous:.3g} N m s/rad,"
            f" static {c.static:.3g} N m (rms residual {result.friction.rms_residual:.3g} N m)"
        )
    _print_refinement(result)
    if result.validation is not None:
        v = result.validation
        for out in ("theta_m", "tau_J"):
            print(
                f"validation (Jl + {v.added_inertia:g} kg m^2 predicted) {out:7}:"
                f" {v.magnitude_db_rms[out]:.2f} dB rms, {v.phase_deg_rms[out]:.2f} deg rms,"
                f" median relative error {100 * v.relative_error_median[out]:.2f} %"
            )
    if args.output:
        print(f"wrote {args.output}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _check_kinds(any_kind: bool, **logs: Log | None) -> dict[str, LogClassification]:
    """Each given log's kind (:mod:`lbrtrack.identification.logkind`): the chirps (free,
    ``--fixed``, ``--added``) and the torque steps (``--steps``) the fits need, else a
    :class:`~lbrtrack.identification.logkind.LogKindError` saying what to run instead; an
    unrecognised log passes with ``any_kind`` (``--any-kind``)."""
    out: dict[str, LogClassification] = {}
    for role, log in logs.items():
        if log is None:
            continue
        path = log.source
        if role == "steps":
            out[role] = require_kind(
                log,
                (LogKind.STEP,),
                role="--steps",
                instead={
                    LogKind.CHIRP: f"lbrtrack identify {path} (a chirp is the FREE.csv log)",
                    LogKind.RAMP: f"lbrtrack identify --ripple {path}",
                    LogKind.UNKNOWN: f"lbrtrack excite steps, or --any-kind to fit {path} anyway",
                },
                accept_unknown=any_kind,
            )
            continue
        option = "FREE.csv" if role == "free" else f"--{role}"
        out[role] = require_kind(
            log,
            (LogKind.CHIRP,),
            role=option,
            instead={
                LogKind.STEP: f"lbrtrack identify CHIRP.csv --steps {path} (the friction"
                " curve), or lbrtrack identify --ripple " + path,
                LogKind.RAMP: f"lbrtrack identify --ripple {path}",
                LogKind.UNKNOWN: f"lbrtrack excite chirp, or --any-kind to fit {path} anyway",
            },
            accept_unknown=any_kind,
        )
    return out


def _print_refinement(result) -> None:
    """The grey-box friction and ripple lines of the text output."""
    gb = result.greybox
    if gb is None:
        return
    state = "applied" if result.refined else "kept the linear fit (nonlinear torques negligible)"
    print(f"time-domain refinement: {state}; {gb.segments} segments")
    e = gb.estimates
    models = {"motor": gb.motor_model.value, "link": gb.link_model.value}
    for side, label in (("motor", "motor (referred to tau_d)"), ("link", "link")):
        c, x, v = e[f"{side}_coulomb"], e[f"{side}_stribeck"], e[f"{side}_stribeck_velocity"]
        line = f"friction {label}: {models[side]}"
        if c.fitted:
            line += f"; Coulomb {c.value:.3g} [{c.low:.3g}, {c.high:.3g}] N m"
        if x.fitted:
            line += (
                f", Stribeck excess {x.value:.3g} [{x.low:.3g}, {x.high:.3g}] N m"
                f" at {v.value:.3g} [{v.low:.3g}, {v.high:.3g}] rad/s"
            )
        print(line)
    sel = gb.selection
    if sel is not None:
        runner = sel.runner_up
        tail = (
            ""
            if runner is None
            else f"; runner-up motor {runner.motor.value}, link {runner.link.value}:"
            f" BIC {runner.bic:.1f} ({runner.bic - sel.chosen.bic:+.1f}"
            + ("" if runner.supported else f"; unsupported: {', '.join(runner.unsupported)}")
            + ")"
        )
        print(
            f"friction models chosen by BIC on {sel.segments} held-back segments:"
            f" BIC {sel.chosen.bic:.1f}{tail}"
        )
    if gb.ripple is not None:
        a, p, ph = e["ripple_amplitude"], e["ripple_period"], e["ripple_phase"]
        print(
            f"ripple: {a.value:.3g} [{a.low:.3g}, {a.high:.3g}] N m, period {p.value:.5g}"
            f" [{p.low:.5g}, {p.high:.5g}] rad, phase {ph.value:+.3f} rad"
        )
        others = [c for c in gb.ripple_candidates[1:]]
        if others:
            listed = ", ".join(
                f"{c.period:.5g} [{c.period_ci95[0]:.5g}, {c.period_ci95[1]:.5g}] rad"
                for c in others
            )
            print(f"ripple: other spectral candidates (not chosen): {listed}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``identify`` subcommand."""
    p = sub.add_parser("identify", help="fit Jc, bc, Jl, bl, K (+Jl*, Ke, friction) to logs")
    p.add_argument("free", metavar="FREE.csv", nargs="?", help="free-space chirp log")
    p.add_argument(
        "--ripple",
        metavar="RAMP.csv",
        nargs="+",
        help="fit the gearing ripple from torque-mode logs (a slow constant-velocity ramp,"
        " tracking logs) and write a [ripple] table (with -o)",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="--ripple: the joint's parameter file (preset or TOML; default -o if it exists,"
        " else paper-a1); its tables are kept in -o",
    )
    p.add_argument(
        "--harmonics", type=_harmonics, default=(1, 2, 3), help="--ripple: harmonics (1,2,3)"
    )
    p.add_argument(
        "--period",
        type=positive_float,
        default=2.0 * 3.141592653589793 / 320.0,
        help="--ripple: fundamental period in motor position, rad (2 pi/320, 160:1 drive)",
    )
    p.add_argument(
        "--search-period", action="store_true", help="--ripple: search the period (0.8-1.25x)"
    )
    p.add_argument(
        "--delay", type=int, default=1, help="--ripple: sensor delay, samples (default 1)"
    )
    p.add_argument("--fixed", metavar="FIXED.csv", help="clamped-flange chirp log")
    p.add_argument("--ke", type=float, help="clamped environment stiffness, N m/rad (else fitted)")
    p.add_argument("--steps", metavar="STEPS.csv", help="torque-step log for the friction curve")
    p.add_argument(
        "--added", metavar="ADDED.csv", help="free-space log with added link inertia (validation)"
    )
    p.add_argument(
        "--added-inertia", type=positive_float, default=3.09, help="kg m^2 added in --added (3.09)"
    )
    p.add_argument("-o", "--output", metavar="params.toml", help="write the parameter file")
    p.add_argument("--plot", metavar="fig7.png", help="write a Fig. 7 style figure")
    p.add_argument("--band", type=_band, default=(0.5, 50.0), help="F_LO,F_HI Hz (0.5,50)")
    p.add_argument("--fixed-band", type=_band, help="band of the clamped log (default --band)")
    p.add_argument(
        "--min-coherence",
        type=float,
        default=0.8,
        help="coherence (0-1) below which frequency bins are excluded (0.8)",
    )
    p.add_argument("--start", default="paper-a1", help="start of the fit: preset or file")
    p.add_argument(
        "--joint", action="store_true", help="fit free and clamped logs together (shared params)"
    )
    p.add_argument(
        "--sampling-tolerance",
        type=float,
        default=DEFAULT_SAMPLING_TOLERANCE,
        help="allowed relative deviation of a time step, fraction (default 0.05)",
    )
    p.add_argument(
        "--any-kind",
        action="store_true",
        help="fit a log whose kind is not recognised (neither a chirp nor torque steps nor a"
        " ramp: another excitation); a log of another known kind is refused regardless",
    )
    p.add_argument(
        "--no-greybox",
        dest="greybox",
        action="store_false",
        help="skip the time-domain refinement (friction, ripple); linear frequency fit only",
    )
    add_progress_argument(p)
    add_json_argument(p)
    p.set_defaults(func=run)
