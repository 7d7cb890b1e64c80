"""What each entry point imports: the real-time process and the help text stay light.

python-control loads matplotlib, scipy.signal and scipy.stats (seconds of start-up); the
real-time modules must not need them, and ``lbrtrack --help`` needs no numerical library at all.
Each check runs in a fresh interpreter and inspects ``sys.modules`` (never the wall time, which
depends on the load of the machine).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from lbrtrack.cli.main import COMMANDS, build_parser

HEAVY = ("control", "matplotlib")

#: Packages of the real-time process (the run/track/monitor/emulate commands are probed below).
REALTIME_MODULES = (
    "lbrtrack.live",
    "lbrtrack.fri",
    "lbrtrack.fri.client",
    "lbrtrack.emulator",
    "lbrtrack.control.runtime",
    "lbrtrack.targets",
    "lbrtrack.model",
)

_PROBE = """
import json, sys
{body}
print(json.dumps(sorted({{name.split(".")[0] for name in sys.modules}})))
"""


def _top_level_modules_after(body: str) -> set[str]:
    """Top-level package names in ``sys.modules`` after running ``body`` in a new interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", _PROBE.format(body=body)],
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    ).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def _cli(argv: list[str]) -> str:
    """Probe body running ``lbrtrack ARGV`` (help output discarded, SystemExit caught)."""
    return (
        "import contextlib, io\n"
        "from lbrtrack.cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        main({argv!r})\n"
        "    except SystemExit:\n"
        "        pass\n"
    )


@pytest.mark.parametrize("module", REALTIME_MODULES)
def test_realtime_modules_import_neither_control_nor_matplotlib(module: str) -> None:
    loaded = _top_level_modules_after(f"import {module}")
    assert module.split(".")[0] in loaded
    assert not loaded & set(HEAVY), f"{module} pulls in {sorted(loaded & set(HEAVY))}"


def test_top_level_help_imports_no_numerical_library() -> None:
    loaded = _top_level_modules_after(_cli(["--help"]))
    assert "lbrtrack" in loaded
    assert not loaded & {"numpy", "scipy", "control", "matplotlib"}


@pytest.mark.parametrize("command", ["run", "track", "monitor", "emulate"])
def test_realtime_command_help_imports_neither_control_nor_matplotlib(command: str) -> None:
    loaded = _top_level_modules_after(_cli([command, "--help"]))
    assert "numpy" in loaded  # the command's module was really imported
    assert not loaded & set(HEAVY)


def test_analysis_objects_still_load_python_control_on_demand() -> None:
    loaded = _top_level_modules_after(
        "from lbrtrack.model import plant_tf, resolve_params\n"
        "plant_tf(resolve_params('paper-a1'), 'theta_m')\n"
    )
    assert "control" in loaded


def test_light_help_lists_the_same_commands_as_the_full_parser() -> None:
    assert build_parser(()).format_help() == build_parser().format_help()
    full = build_parser()
    choices = next(a for a in full._subparsers._group_actions).choices  # type: ignore[union-attr]
    assert list(choices) == list(COMMANDS)
