"""``lbrtrack monitor``: watch a robot (or the emulator) without commanding motion."""

from __future__ import annotations

import argparse

from lbrtrack.cli.common import add_json_argument, emit_json
from lbrtrack.cli.run import add_link_arguments, link_from_args
from lbrtrack.errors import ParameterError
from lbrtrack.live.monitor import run_monitor_session


def run(args: argparse.Namespace) -> int:
    """Print the session states, connection quality and joint ranges seen."""
    if not args.cycles > 0:
        raise ParameterError(f"--cycles must be > 0, got {args.cycles}")
    result = run_monitor_session(link_from_args(args), args.cycles)
    if args.json:
        emit_json(result)
        return 0
    print(f"{result['cycles']} cycles; states: {' -> '.join(result['states']) or 'none'}")
    print(f"quality seen: {result['quality_seen']}; late fraction {result['late_fraction']:.4%}")
    for i in range(7):
        th, ta = result["theta_m"], result["tau_J"]
        spread = th["max"][i] - th["min"][i]
        print(
            f"  A{i + 1}: theta_m {th['last'][i]:+.4f} rad (range {spread:.2e})"
            f"   tau_J {ta['last'][i]:+8.3f} N m (range {ta['min'][i]:+.2f} .. {ta['max'][i]:+.2f})"
        )
    return 0 if result["cycles"] > 0 else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``monitor`` subcommand."""
    p = sub.add_parser("monitor", help="watch a robot over FRI without commanding motion")
    p.add_argument("--cycles", type=int, default=10_000, help="monitoring messages to watch")
    add_link_arguments(p)
    add_json_argument(p)
    p.set_defaults(func=run)
