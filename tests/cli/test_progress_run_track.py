"""``--progress`` on ``run`` and ``track``: the done fraction is the client's commanding time
over the planned time (robot time, fed by the session's status callback; no wall clock)."""

import argparse
import json
from types import SimpleNamespace

import pytest

from lbrtrack.cli.main import build_parser, main
from lbrtrack.cli.run import ProgressStatus, run_progress


class _Clock:
    t = 100.0

    def __call__(self):
        return self.t


@pytest.mark.parametrize("command", ["run", "track"])
def test_run_and_track_take_progress(command):
    args = build_parser([command]).parse_args([command, "--emulate", "--progress"])
    assert args.progress is True


def test_the_fraction_is_commanding_time_over_the_planned_time():
    calls = []
    args = argparse.Namespace(progress=True)
    line, status = run_progress(args, "run", None, planned_s=4.0)
    assert isinstance(status, ProgressStatus) and line.enabled
    assert line.fraction() == 0.0  # before COMMANDING_ACTIVE: elapsed only
    status(SimpleNamespace(elapsed=1.0), None)
    assert line.fraction() == 0.25
    clock = _Clock()
    line.clock = clock
    line.started = clock.t
    clock.t += 2.0  # 2 s of wall time for a quarter of the run (a lockstep emulator)
    assert line.text() == "run: 2.0 s elapsed, ~6.0 s left"
    status(SimpleNamespace(elapsed=5.0), None)
    assert line.fraction() == 1.0
    # with the terminal's status line on, it is the progress display: no second line
    printer = calls.append
    line, status = run_progress(args, "run", printer, planned_s=4.0)
    assert not line.enabled and status is printer
    line, status = run_progress(argparse.Namespace(progress=False), "run", None, 4.0)
    assert not line.enabled and status is None
    # the status call reaches the printer through the progress status
    status = ProgressStatus(lambda c, s: calls.append(c.elapsed), 4.0)
    status(SimpleNamespace(elapsed=3.0), None)
    assert calls == [3.0] and status.fraction() == 0.75


def test_progress_keeps_json_stdout_clean(capsys):
    assert main(["run", "--emulate", "--duration", "0.3", "--progress", "--json"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out)["ended"] == "done"
