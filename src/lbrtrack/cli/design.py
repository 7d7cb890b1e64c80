"""``lbrtrack design fsf``: full-state-feedback gains by pole placement (Sec. V.C, eq. 14).

``--poles-hz`` takes four poles in Hz (token forms: :mod:`lbrtrack.cli.designargs`). The design
is :func:`lbrtrack.control.fsf.fsf_design` (stuck-link check, then the named design ``--design``:
by default ``sampled``, the poles placed in z on the loop that runs, 1 kHz, one sample of delay,
the 50 Hz velocity and torque-rate filters; ``lqr``, ``filter-aware``, ``ideal-derivative``,
``paper``). The report has the sampled loop (every pole, Hz and damping, the gain, phase and delay
margins broken at the torque command, the sensitivity peak: ``sampled_poles_hz``,
``gain_margin_db``, ``phase_margin_deg``, ``delay_margin_samples``, ``sensitivity_peak``) and the
predicted max error on the Sec. V reference (the ``fsf`` law on the linear sampled joint behind
the FRI guard's 2000 N m/s slew limit, the torque sent told back to the law,
:func:`lbrtrack.experiments.prediction.predicted_tracking`, ``predicted_max_error`` rad). The
output has the gains ``Cp, Cd, Ct, Cu`` (SI, the sign convention of
:mod:`lbrtrack.control.gains`), the achieved poles on the design model (``poles``) and, as a
check, the closed-loop poles of the identified (Table I) plant with the 50 Hz derivative
filter, continuous and sampled; a design whose sampled loop (1 kHz, ``--delay-samples``) is
unstable, or with a pole at or above 500 Hz, is refused (exit 2, nothing written). ``-o FILE``
writes the design as a ``[design]`` table beside
the joint's ``[joint]`` (and every other table of the ``--params`` file), which ``run``,
``track``, ``experiment tracking`` and ``demo`` read with ``--params FILE``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from lbrtrack.cli.analyze import format_margins, format_roots
from lbrtrack.cli.common import add_json_argument, add_params_argument, emit_json
from lbrtrack.cli.designargs import (
    add_design_arguments,
    design_options,
    parse_pole_tokens,
)
from lbrtrack.control.analysis import closed_loop_poles, is_stable, loop_gain, stability_margins
from lbrtrack.control.fsf import fsf_design, require_sampled_stable
from lbrtrack.control.gains import PAPER_DERIVATIVE_CUTOFF_HZ
from lbrtrack.control.plants import PlantModel
from lbrtrack.control.sampled import sampled_closed_loop_poles
from lbrtrack.control.zdesign import sampled_loop_report
from lbrtrack.model import describe_roots
from lbrtrack.model.paramfile import resolve_param_file, write_param_file

__all__ = ["parse_pole_tokens", "register", "run"]


def run(args: argparse.Namespace) -> int:
    """Design FSF gains, print them with the achieved and checked poles, optionally save."""
    source = resolve_param_file(args.params)
    params = source.joint
    options = design_options(args)
    design = fsf_design(
        params,
        parse_pole_tokens(args.poles_hz),
        stuck_link_fraction=None if args.no_stuck_link_check else 0.25,
        **options,  # type: ignore[arg-type]
    )
    require_sampled_stable(design, params, delay_samples=args.delay_samples)
    cutoff = design.derivative_cutoff_hz
    gains = design.gains
    check_cutoff = PAPER_DERIVATIVE_CUTOFF_HZ
    identified = closed_loop_poles(params, gains, derivative_cutoff_hz=check_cutoff)
    sampled = sampled_closed_loop_poles(
        params, gains, sample_time=1e-3, delay_samples=args.delay_samples,
        derivative_cutoff_hz=check_cutoff,
    )  # fmt: skip
    margins = stability_margins(loop_gain(params, gains, derivative_cutoff_hz=check_cutoff))
    report = sampled_loop_report(params, gains, delay_samples=args.delay_samples)
    from lbrtrack.control.runtime.factory import ControllerSettings, make_controller
    from lbrtrack.experiments.prediction import predicted_tracking
    from lbrtrack.simulation.config import SlewLimit

    law = make_controller("fsf", params, ControllerSettings(design=design))
    slew = SlewLimit().rate  # the FRI guard's (and the drive's) 2000 N m/s
    predicted = predicted_tracking(
        law, delay_samples=args.delay_samples, friction=source.friction, slew_rate=slew
    )
    saved = None
    if args.output is not None:
        tables = {k: v for k, v in (source.tables or {}).items()}
        tables["design"] = design.as_table()
        saved = str(write_param_file(Path(args.output), params, tables))
    result: dict[str, Any] = {
        "params": params.to_dict(),
        "name": design.name.value,
        "model": design.model.value,
        "design_cutoff_hz": cutoff,
        **gains.as_dict(),
        "design": design.as_dict(),
        "target_poles": describe_roots(design.target_poles),
        "poles": describe_roots(design.achieved_poles),
        "feedthrough_ratio": design.feedthrough_ratio,
        **report.as_dict(),
        "predicted_max_error": predicted.max_error,
        "prediction": {
            "reference": "Sec. V accel-square 1.2 rad/s^2, 0.5 s half-period",
            "law": "fsf",
            "friction": "identified" if source.friction is not None else "linear bl",
            "slew_rate": slew,
            **predicted.as_dict(),
        },
        "check": {
            "plant": "table1",
            "derivative_cutoff_hz": check_cutoff,
            "poles": describe_roots(identified),
            "stable": is_stable(identified),
            "sampled_delay_samples": args.delay_samples,
            "sampled_poles": describe_roots(p for p in sampled.s if abs(p) < math.inf),
            "sampled_stable": sampled.stable,
            "margins": margins,
        },
        "output": saved,
    }
    if args.json:
        emit_json(result)
        return 0
    where = "the Table I plant" if design.model is PlantModel.TABLE1 else "the paper's model"
    filt = "ideal derivatives" if cutoff is None else f"{cutoff:g} Hz derivative filter"
    if design.name.value in ("sampled", "lqr"):
        where, filt = "the sampled Table I loop", f"{cutoff:g} Hz filters, 1 kHz, delay 1"
    print(f"FSF (eq. 14) design {design.name.value} for joint {params.name}, on {where} ({filt}):")
    if design.pole_scale != 1.0:
        print(f"  poles scaled by {design.pole_scale:.4g} for the stuck link: {design.poles_hz}")
    print(f"  Cp = {gains.Cp:.6g} N m/rad   Cd = {gains.Cd:.6g} N m s/rad")
    print(f"  Ct = {gains.Ct:.6g}           Cu = {gains.Cu:.6g} s")
    print(f"  1 + L(inf) = {design.feedthrough_ratio:.4g}")
    print("\n".join(format_roots("achieved poles", result["poles"])))
    print(f"Check on the Table I plant with the {check_cutoff:g} Hz filter:")
    print("\n".join(format_roots("continuous", result["check"]["poles"])))
    title = f"sampled 1 kHz, delay {args.delay_samples}, ln(z)/T"
    print("\n".join(format_roots(title, result["check"]["sampled_poles"])))
    print(format_margins("margins (continuous)", margins))
    print(
        "  sampled loop, broken at the torque command:"
        f" gain margin {report.gain_margin_db:.2f} dB,"
        f" phase margin {report.phase_margin_deg:.1f} deg,"
        f" delay margin {report.delay_margin_samples:.2f} samples,"
        f" sensitivity peak {report.sensitivity_peak:.3f}"
    )
    for p in report.poles_hz():
        print(
            f"    z = {p['z_re']:+.5f} {p['z_im']:+.5f}i"
            f"   {p['hz']:8.2f} Hz   zeta {p['zeta']:6.3f}"
        )
    print(
        f"  predicted max error on the Sec. V reference (fsf): {1e3 * predicted.max_error:.3f} mrad"
    )
    if saved is not None:
        print(f"written: {saved} ([joint] and [design])")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``design`` with its ``fsf`` subcommand."""
    parser = sub.add_parser("design", help="controller design (FSF pole placement)")
    kinds = parser.add_subparsers(dest="design_kind", metavar="KIND")
    kinds.required = True
    fsf = kinds.add_parser("fsf", help="full-state-feedback gains (eq. 14) by pole placement")
    add_design_arguments(fsf, required=True)
    fsf.add_argument(
        "--no-stuck-link-check",
        action="store_true",
        help="place the poles as given (default: scale them up until a stuck link stays stable)",
    )
    fsf.add_argument(
        "--delay-samples", type=int, default=1, help="delay of the sampled check (default 1)"
    )
    fsf.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help="write a parameter file: [joint] (and the --params file's other tables) + [design]",
    )
    add_params_argument(fsf)
    add_json_argument(fsf)
    fsf.set_defaults(func=run)
