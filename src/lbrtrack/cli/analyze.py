"""``lbrtrack analyze``: poles and zeros of every Table I transfer function (Tables II-III)."""

from __future__ import annotations

import argparse
from typing import Any

from lbrtrack.cli.common import add_json_argument, add_params_argument, emit_json
from lbrtrack.model import Environment, Output, Root, describe_roots, plant_tf, resolve_params
from lbrtrack.model.params import JointParams


def plant_report(params: JointParams) -> dict[str, Any]:
    """Poles and zeros of tau_d -> theta_m, tau_J, theta_l in each environment the params allow."""
    envs = [Environment.FREE] + ([Environment.FIXED] if params.has_fixed else [])
    report: dict[str, Any] = {}
    for env in envs:
        for out in Output:
            tf = plant_tf(params, out, env)
            report[f"H_{env.value},{out.value}"] = {
                "poles": describe_roots(tf.poles()),
                "zeros": describe_roots(tf.zeros()),
            }
    return report


def format_roots(title: str, roots: list[Root]) -> list[str]:
    """Text rows ``value  wn  zeta`` for a list of roots."""
    lines = [f"  {title}:"]
    for r in roots:
        value = f"{r.value.real:10.2f}" + (f" {r.value.imag:+9.2f}i" if r.value.imag else " " * 11)
        lines.append(f"    {value}   wn {r.wn:8.2f} rad/s ({r.hz:7.2f} Hz)   zeta {r.zeta:6.3f}")
    return lines


def run(args: argparse.Namespace) -> int:
    """Print (or emit as JSON) the plant's pole-zero tables."""
    params = resolve_params(args.params)
    plant = plant_report(params)
    if args.json:
        emit_json({"params": params.to_dict(), "plant": plant})
        return 0
    print(
        f"Joint {params.name}: "
        + ", ".join(f"{k}={v:g}" for k, v in params.to_dict().items() if k != "name")
    )
    for name, entry in plant.items():
        print(name)
        for line in format_roots("poles", entry["poles"]) + format_roots("zeros", entry["zeros"]):
            print(line)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``analyze`` subcommand."""
    parser = sub.add_parser("analyze", help="poles/zeros of the joint model (Tables II-III)")
    add_params_argument(parser)
    add_json_argument(parser)
    parser.set_defaults(func=run)
