"""Every numeric option of every command is bounded before the command runs.

The parsers are walked (argparse introspection): each option whose type parses a number is in
:data:`lbrtrack.cli.bounds.BOUNDS` or :data:`~lbrtrack.cli.bounds.UNBOUNDED`; a value beyond
its bound ends the command with exit status 2 and one line naming the option and the bound
(the JSON error object with ``--json``) without the command's ``run`` being called (it is
replaced by one that fails the test), so nothing is allocated, simulated or sent."""

from __future__ import annotations

import argparse
import json

import pytest

from lbrtrack.cli import main as cli_main
from lbrtrack.cli.bounds import BOUNDS, UNBOUNDED, bound_of, check_option_bounds
from lbrtrack.cli.main import COMMANDS, build_parser, main

#: What each command needs besides the option under test to parse.
BASE: dict[str, list[str]] = {
    "excite": ["excite", "chirp", "-o", "x.csv"],
    "identify": ["identify", "free.csv"],
    "convert": ["convert", "a.csv", "b.csv"],
    "run": ["run", "--emulate"],
    "track": ["track", "--emulate"],
    "monitor": ["monitor", "--emulate"],
    "doctor": ["doctor", "--emulate"],
    "demo": ["demo", "--quick"],
    "design fsf": ["design", "fsf", "--poles-hz", "10", "10", "10", "10"],
}


def _walk(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, (*path, name))
        elif action.option_strings and action.help != argparse.SUPPRESS and action.nargs != 0:
            yield path, action


def _parses_a_number(action: argparse.Action) -> bool:
    if action.type is None or action.choices is not None:
        return False
    for text in ("1", "1,2"):
        try:
            value = action.type(text)
        except (argparse.ArgumentTypeError, TypeError, ValueError):
            continue
        first = value[0] if isinstance(value, list | tuple) else value
        return isinstance(first, int | float) and not isinstance(first, bool)
    return False


def _numeric_options() -> list[tuple[tuple[str, ...], argparse.Action]]:
    return [(p, a) for p, a in _walk(build_parser()) if _parses_a_number(a)]


NUMERIC = _numeric_options()


def _values(action: argparse.Action, number: float) -> list[str]:
    """``number`` as the option's argument(s): an int where the type wants one."""
    try:
        action.type("1.5")
        text = repr(float(number))
    except (argparse.ArgumentTypeError, TypeError, ValueError):
        text = str(int(number))
    if action.type.__name__ == "_band":
        return [f"{min(0.5, number)},{number}"]
    n = action.nargs if isinstance(action.nargs, int) else 1
    return [text] * n


def _base(path: tuple[str, ...]) -> list[str]:
    return list(BASE.get(" ".join(path), list(path)))


def test_the_walk_finds_the_commands_and_their_options():
    commands = {p[0] for p, _ in NUMERIC}
    assert commands >= set(COMMANDS) - {"convert", "plot"}
    assert len(NUMERIC) >= 120  # every command's numbers, shared spellings counted per command


@pytest.mark.parametrize(
    ("path", "action"),
    NUMERIC,
    ids=[f"{' '.join(p)} {a.option_strings[-1]}" for p, a in NUMERIC],
)
def test_every_numeric_option_is_bounded_before_anything_runs(
    path, action, capsys, monkeypatch, tmp_path
):
    option = action.option_strings[-1]
    command = " ".join(path)
    bound = bound_of(command, option)
    if bound is None:
        assert option in UNBOUNDED, f"{command} {option}: no bound in lbrtrack.cli.bounds"
        return
    monkeypatch.chdir(tmp_path)
    parse = cli_main.CliParser.parse_args

    def never_runs(args):
        raise AssertionError(f"{command} ran with {option} beyond its bound")

    def parse_without_running(self, *given, **kwargs):
        args = parse(self, *given, **kwargs)
        args.func = never_runs
        return args

    monkeypatch.setattr(cli_main.CliParser, "parse_args", parse_without_running)
    absurd = max(1e12, 1e6 * bound.high)
    argv = [*_base(path), option, *_values(action, absurd)]
    assert main([*argv, "--json"]) == 2
    out, err = capsys.readouterr()
    obj = json.loads(out)
    assert obj["exit"] == 2 and obj["command"] == path[0]
    assert option in obj["error"], obj["error"]
    assert bound.limit in obj["error"], obj["error"]
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(
    ("path", "action"),
    NUMERIC,
    ids=[f"{' '.join(p)} {a.option_strings[-1]}" for p, a in NUMERIC],
)
def test_a_nan_is_refused_before_anything_runs(path, action, capsys, monkeypatch, tmp_path):
    option = action.option_strings[-1]
    if option in UNBOUNDED:
        return
    monkeypatch.chdir(tmp_path)
    parse = cli_main.CliParser.parse_args

    def parse_without_running(self, *given, **kwargs):
        args = parse(self, *given, **kwargs)
        args.func = lambda _: (_ for _ in ()).throw(AssertionError(f"{option} nan ran"))
        return args

    monkeypatch.setattr(cli_main.CliParser, "parse_args", parse_without_running)
    n = action.nargs if isinstance(action.nargs, int) else 1
    values = ["nan,nan"] if action.type.__name__ == "_band" else ["nan"] * n
    assert main([*_base(path), option, *values, "--json"]) == 2
    assert option in json.loads(capsys.readouterr().out)["error"]


@pytest.mark.parametrize(
    ("path", "action"),
    NUMERIC,
    ids=[f"{' '.join(p)} {a.option_strings[-1]}" for p, a in NUMERIC],
)
def test_the_default_and_the_bound_itself_pass_the_check(path, action):
    option = action.option_strings[-1]
    bound = bound_of(" ".join(path), option)
    if bound is None:
        return
    parser = build_parser([path[0]])
    args = parser.parse_args(_base(path))
    check_option_bounds(parser, args)  # the defaults are within their bounds
    values = _values(action, bound.high)
    try:
        args = parser.parse_args([*_base(path), option, *values])
    except cli_main.UsageError:
        return  # the type's own rule refuses the bound (e.g. a choice); nothing to check
    check_option_bounds(parser, args)


def test_the_tables_name_only_options_that_exist():
    """No stale entry: each key is an option (or command and option) some command has."""
    seen = {a.option_strings[-1] for _, a in NUMERIC}
    seen |= {f"{' '.join(p)} {a.option_strings[-1]}" for p, a in NUMERIC}
    assert set(BOUNDS) - seen == set()
    assert set(UNBOUNDED) - seen == set()


@pytest.mark.parametrize(
    ("argv", "option", "bound"),
    [
        (["run", "--emulate", "--duration", "1e12"], "--duration", "3600 s"),
        (["track", "--emulate", "--duration", "1e12"], "--duration", "3600 s"),
        (["experiment", "tracking", "--half-period", "1e6"], "--half-period", "60 s"),
        (["excite", "chirp", "--duration", "1e9", "-o", "x.csv"], "--duration", "3600 s"),
        (["sim", "link", "--half-period", "1e9"], "--half-period", "60 s"),
        (["emulate", "--lockstep-timeout", "1e9"], "--lockstep-timeout", "60 s"),
        (["excite", "steps", "--levels", "3", "1e9", "-o", "x.csv"], "--levels", "1000 N m"),
        (["identify", "free.csv", "--period", "7"], "--period", "6.28319 rad"),
    ],
)
def test_the_issue_inputs_and_others_name_option_and_bound(argv, option, bound, capsys, tmp_path):
    import os

    os.chdir(tmp_path)
    assert main([*argv, "--json"]) == 2
    obj = json.loads(capsys.readouterr().out)
    assert option in obj["error"] and bound in obj["error"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback" not in "".join(err) and option in err[-1] and bound in err[-1]
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("push", "field", "bound"),
    [(["1e12", "0", "1"], "TORQUE", "1000 N m"), (["10", "0", "1e12"], "DURATION", "3600 s"),
     (["10", "1e9", "1", "2"], "START", "3600 s")],
)  # fmt: skip
@pytest.mark.parametrize("command", [["run", "--emulate"], ["track", "--emulate"], ["emulate"]])
def test_a_push_beyond_its_bounds_is_refused(command, push, field, bound, capsys):
    assert main([*command, "--push", *push, "--json"]) == 2
    error = json.loads(capsys.readouterr().out)["error"]
    assert error.startswith(f"--push #1 ({' '.join(push)}): {field} at most {bound}"), error
