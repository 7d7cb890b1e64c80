"""Entry point of the ``lbrtrack`` command.

Each subcommand group lives in its own module of :mod:`lbrtrack.cli` with a
``register(subparsers)`` function that adds its parser and sets ``func`` (returning an exit code).
Only the module of the command being run is imported; ``lbrtrack --help`` lists the commands from
:data:`COMMANDS` without importing any of them.
User errors (:class:`~lbrtrack.errors.LbrtrackError`, an ``OSError`` on a file or socket
the user named, a command line argparse refuses, a numeric option beyond its bound in
:mod:`lbrtrack.cli.bounds`) print one line to stderr and exit with status 2;
with ``--json`` the JSON object ``{"error": ..., "exit": 2, "command": ...}`` carries it on
stdout as well (stdout is then that one object). Python warnings raised while a command runs
are printed as one line each (``lbrtrack COMMAND: warning: TEXT``) instead of Python's
file/line/source format.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import warnings
from collections.abc import Iterable, Sequence
from typing import NoReturn

from lbrtrack import __version__
from lbrtrack.errors import LbrtrackError

__all__ = [
    "COMMANDS",
    "COMMAND_MODULES",
    "CliParser",
    "UsageError",
    "build_parser",
    "chosen_command",
    "main",
]


#: Subcommands in the order of ``lbrtrack --help``, each with the one-line summary shown there
#: (the same text its module passes to ``add_parser``; a test keeps the two equal).
COMMANDS: dict[str, str] = {
    "analyze": "poles/zeros of the joint model (Tables II-III) and of the closed loops",
    "design": "controller design (FSF pole placement)",
    "plot": "Bode and pole-zero figures of the joint (Fig. 7 style), or a run's log at a glance",
    "emulate": "run the FRI robot emulator (an LBR iiwa on UDP)",
    "sim": "experiments on the joint simulator (Figs. 4, 6, 9, 10)",
    "excite": "record a chirp or torque-step experiment (simulator)",
    "identify": "fit Jc, bc, Jl, bl, K (+Jl*, Ke, friction) to logs",
    "convert": "convert a log between CSV and MCAP (by file extension)",
    "experiment": "run the paper's experiments on the simulator",
    "monitor": "watch a robot over FRI without commanding motion",
    "doctor": "check the network, FRI version and session between this PC and a robot",
    "run": "run a controller on the robot (or emulator) through FRI",
    "track": "make A1 follow a tracked hand through FRI",
    "demo": "emulator -> chirp -> identification -> FSF design -> hand tracking -> report",
}

#: Subcommand modules of :mod:`lbrtrack.cli`, in the order of ``lbrtrack --help``.
COMMAND_MODULES: tuple[str, ...] = tuple(COMMANDS)


def chosen_command(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line ``argv`` (without the program name), if any.

    The top-level parser has only flags (``--help``, ``--version``), so the first argument that
    is not a flag names the subcommand.
    """
    for arg in argv:
        if not arg.startswith("-"):
            return arg if arg in COMMANDS else None
    return None


class UsageError(Exception):
    """A command line that argparse refused: the parser that refused it and its message."""

    def __init__(self, parser: argparse.ArgumentParser, message: str):
        super().__init__(message)
        self.parser = parser
        self.message = message


class CliParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors reach :func:`main` (which decides between the
    usual text on stderr and a ``--json`` error object); subparsers inherit the class."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(self, message)


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """Build the argument parser.

    Parameters
    ----------
    commands
        Subcommands whose modules are imported and registered in full (all when None). The
        others get a placeholder parser with their summary only, so ``lbrtrack --help`` and
        ``lbrtrack run ...`` import only what they need (no numerical stack for the help text).
    """
    full = set(COMMANDS) if commands is None else set(commands)
    parser = CliParser(
        prog="lbrtrack",
        description="Link-position tracking for the KUKA LBR iiwa through FRI in torque mode.",
    )
    parser.add_argument("--version", action="version", version=f"lbrtrack {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, summary in COMMANDS.items():
        if name in full:
            importlib.import_module(f"lbrtrack.cli.{name}").register(sub)
        else:
            sub.add_parser(name, help=summary)
    return parser


def _fail(
    command: str | None, message: str, as_json: bool, status: int = 2, details: object = None
) -> int:
    """Report a user error: one line on stderr, or the ``--json`` error object on stdout
    (with the error's own ``details()`` fields, such as a refused log's kinds, when it has)."""
    from lbrtrack.cli.common import error_object, one_line

    text = one_line(message)
    if command is not None and text.startswith(f"{command}: "):
        text = text[len(command) + 2 :]  # the library's own "demo: ..." prefix, said once
    if as_json:
        obj = error_object(command, text, status)
        extra = getattr(details, "details", None)
        if callable(extra):
            obj |= {k: v for k, v in extra().items() if k not in obj}
        sys.stdout.write(json.dumps(obj) + "\n")
    name = "lbrtrack" if command is None else f"lbrtrack {command}"
    print(f"{name}: error: {text}", file=sys.stderr)
    return status


def _note_command(argv: Sequence[str] | None, args: object) -> None:
    """Give the logs this run writes its command line (:mod:`lbrtrack.recording.provenance`);
    ``argv`` None forgets it."""
    from lbrtrack.recording.provenance import forget_command, note_command

    if argv is None:
        forget_command()
    else:
        note_command(argv, args)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = chosen_command(argv)
    wants_json = "--json" in argv
    try:
        parser = build_parser(() if command is None else (command,))
        args = parser.parse_args(argv)
        args.argv = argv  # the command line as given, for reports that record it
        _note_command(argv, args)
    except UsageError as exc:
        if wants_json:
            return _fail(command, exc.message, True)
        exc.parser.print_usage(sys.stderr)
        print(f"{exc.parser.prog}: error: {exc.message}", file=sys.stderr)
        return 2
    from lbrtrack.cli.bounds import check_option_bounds
    from lbrtrack.cli.common import warning_printer  # after parsing: --help stays light

    as_json = bool(getattr(args, "json", False))
    shown = warnings.showwarning
    warnings.showwarning = warning_printer(args.command)
    try:
        check_option_bounds(parser, args)  # every size bounded before anything runs
        return int(args.func(args) or 0)
    except LbrtrackError as exc:
        return _fail(args.command, str(exc), as_json, getattr(exc, "exit_status", 2), details=exc)
    except OSError as exc:
        # a file or socket the user named (unwritable path, address in use): one line, not a
        # traceback; the readers and writers name their file themselves where they can
        return _fail(args.command, str(exc), as_json)
    except KeyboardInterrupt:
        if as_json:
            return _fail(args.command, "interrupted", True, 130)
        print(f"lbrtrack {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.showwarning = shown
        _note_command(None, None)  # a log written after this command is not of it


if __name__ == "__main__":
    sys.exit(main())
