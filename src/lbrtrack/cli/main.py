"""Entry point of the ``lbrtrack`` command.

Each subcommand group lives in its own module of :mod:`lbrtrack.cli` with a
``register(subparsers)`` function that adds its parser and sets ``func`` (returning an exit code).
User errors (:class:`~lbrtrack.errors.LbrtrackError`) print to stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from lbrtrack import __version__
from lbrtrack.errors import LbrtrackError

#: Subcommand modules, in the order of ``lbrtrack --help``.
COMMAND_MODULES: tuple[str, ...] = (
    "analyze",
    "design",
    "plot",
    "emulate",
    "sim",
    "excite",
    "identify",
    "experiment",
    "monitor",
    "run",
    "track",
    "demo",
)


def build_parser() -> argparse.ArgumentParser:
    """Build the full argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="lbrtrack",
        description="Link-position tracking for the KUKA LBR iiwa through FRI in torque mode.",
    )
    parser.add_argument("--version", action="version", version=f"lbrtrack {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(f"lbrtrack.cli.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except LbrtrackError as exc:
        print(f"lbrtrack {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lbrtrack {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
