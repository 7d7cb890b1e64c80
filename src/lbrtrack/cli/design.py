"""``lbrtrack design fsf``: full-state-feedback gains by pole placement (Sec. V.C, eq. 14).

``--poles-hz`` takes four poles in Hz, each token one of

- ``9.5``: a real pole at ``s = -2 pi 9.5`` rad/s;
- ``12@0.7``: a complex pair with natural frequency 12 Hz and damping 0.7 (counts as two);
- ``(-3+4j)``: a complex value ``s / 2 pi`` in Hz (its conjugate must be given too; the
  parentheses keep a leading minus from looking like an option).

The output has the gains ``Cp, Cd, Ct, Cu`` (SI, the sign convention of
:mod:`lbrtrack.control.gains`), the achieved poles on the design model (``poles``) and, as a
check, the closed-loop poles of the identified (Table I) plant with the paper's 50 Hz
derivative filter, continuous and sampled.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from lbrtrack.cli.analyze import format_margins, format_roots
from lbrtrack.cli.common import add_json_argument, add_params_argument, emit_json
from lbrtrack.control.analysis import closed_loop_poles, is_stable, loop_gain, stability_margins
from lbrtrack.control.design import design_fsf, pole_pair_hz
from lbrtrack.control.gains import PAPER_DERIVATIVE_CUTOFF_HZ
from lbrtrack.control.plants import PlantModel
from lbrtrack.control.sampled import sampled_closed_loop_poles
from lbrtrack.errors import DesignError, ParameterError
from lbrtrack.model import describe_roots, resolve_params


def parse_pole_tokens(tokens: list[str]) -> list[float | complex]:
    """Turn ``--poles-hz`` tokens (see the module docstring) into the design's input form."""
    poles: list[float | complex] = []
    for token in tokens:
        text = token.strip()
        try:
            if "@" in text:
                wn, zeta = (float(x) for x in text.split("@", 1))
                poles.extend(pole_pair_hz(wn, zeta))
            elif "j" in text:
                poles.append(complex(text.replace(" ", "")))
            else:
                poles.append(float(text))
        except ValueError:
            raise DesignError(
                f"--poles-hz: cannot read {token!r}; expected F (real pole at -2 pi F), WN@ZETA"
                " (complex pair) or (RE+IMj) (s / 2 pi in Hz)"
            ) from None
    return poles


def run(args: argparse.Namespace) -> int:
    """Design FSF gains and print them with the achieved and checked poles."""
    params = resolve_params(args.params)
    poles = parse_pole_tokens(args.poles_hz)
    cutoff = args.design_cutoff_hz
    if cutoff is not None and not (math.isfinite(cutoff) and cutoff > 0):
        raise ParameterError(f"--design-cutoff-hz must be > 0 Hz, got {cutoff}")
    design = design_fsf(params, poles, model=args.model, derivative_cutoff_hz=cutoff)
    gains = design.gains
    check_cutoff = PAPER_DERIVATIVE_CUTOFF_HZ
    identified = closed_loop_poles(params, gains, derivative_cutoff_hz=check_cutoff)
    sampled = sampled_closed_loop_poles(
        params, gains, sample_time=1e-3, delay_samples=args.delay_samples,
        derivative_cutoff_hz=check_cutoff,
    )  # fmt: skip
    margins = stability_margins(loop_gain(params, gains, derivative_cutoff_hz=check_cutoff))
    result: dict[str, Any] = {
        "params": params.to_dict(),
        "model": design.model.value,
        "design_cutoff_hz": cutoff,
        **gains.as_dict(),
        "target_poles": describe_roots(design.target_poles),
        "poles": describe_roots(design.achieved_poles),
        "feedthrough_ratio": design.feedthrough_ratio,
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
    }
    if args.json:
        emit_json(result)
        return 0
    where = "the Table I plant" if design.model is PlantModel.TABLE1 else "the paper's model"
    filt = "ideal derivatives" if cutoff is None else f"{cutoff:g} Hz derivative filter"
    print(f"FSF (eq. 14) for joint {params.name}, placed on {where} ({filt}):")
    print(f"  Cp = {gains.Cp:.6g} N m/rad   Cd = {gains.Cd:.6g} N m s/rad")
    print(f"  Ct = {gains.Ct:.6g}           Cu = {gains.Cu:.6g} s")
    print(f"  1 + L(inf) = {design.feedthrough_ratio:.4g}")
    print("\n".join(format_roots("achieved poles", result["poles"])))
    print(f"Check on the Table I plant with the {check_cutoff:g} Hz filter:")
    print("\n".join(format_roots("continuous", result["check"]["poles"])))
    title = f"sampled 1 kHz, delay {args.delay_samples}, ln(z)/T"
    print("\n".join(format_roots(title, result["check"]["sampled_poles"])))
    print(format_margins("margins (continuous)", margins))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``design`` with its ``fsf`` subcommand."""
    parser = sub.add_parser("design", help="controller design (FSF pole placement)")
    kinds = parser.add_subparsers(dest="design_kind", metavar="KIND")
    kinds.required = True
    fsf = kinds.add_parser("fsf", help="full-state-feedback gains (eq. 14) by pole placement")
    fsf.add_argument(
        "--poles-hz",
        nargs="+",
        required=True,
        metavar="POLE",
        help="four closed-loop poles: F (real, s = -2 pi F), WN@ZETA (pair), or (RE+IMj)",
    )
    fsf.add_argument(
        "--model",
        choices=[m.value for m in PlantModel],
        default=PlantModel.TABLE1.value,
        help="plant to place the poles on: table1 (identified, default) or paper (the"
        " published gains' assumption, without the torque controller's zero)",
    )
    fsf.add_argument(
        "--design-cutoff-hz",
        type=float,
        default=None,
        help="account for a derivative filter of this cut-off in the placement (default: none,"
        " as the paper)",
    )
    fsf.add_argument(
        "--delay-samples", type=int, default=1, help="delay of the sampled check (default 1)"
    )
    add_params_argument(fsf)
    add_json_argument(fsf)
    fsf.set_defaults(func=run)
