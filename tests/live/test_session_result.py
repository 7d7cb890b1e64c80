"""The typed session result writes the JSON the dict-built summary wrote.

``data/summary_before/*.json`` are the ``--json`` objects of lockstep runs printed by the
summary as it was before it was typed (a dict filled key by key). Each must read back into
:class:`~lbrtrack.live.result.SessionSummary` and be written again key for key, in order, with
the same values; the same lockstep runs today must print the same keys in the same order and,
apart from the figures of the wall clock (wall time, late replies, response and period
percentiles), the same values. (One key was added since: the watchdog's
``longest_saturation_joint``, written when some joint's command was limited.)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from lbrtrack.cli.main import main
from lbrtrack.core.vocabulary import EndReason, Fault
from lbrtrack.live.result import LoopKind, SessionSummary
from lbrtrack.native import PYTHON_PATH_ENV
from lbrtrack.native import available as native_available

BEFORE = Path(__file__).resolve().parent / "data" / "summary_before"
#: Keys the command adds to the session's summary.
COMMAND_KEYS = ("completed", "failures")
#: Figures of the wall clock: they differ from run to run on any machine.
WALL_CLOCK = {"wall_s", "late", "late_fraction", "response_p50_s", "response_p99_s",
              "period_p99_s"}  # fmt: skip


def _before(name: str) -> dict:
    return json.loads((BEFORE / f"{name}.json").read_text())


def _json(value: object) -> object:
    """``value`` as the commands print it (NaN as null)."""
    return json.loads(json.dumps(value).replace("NaN", "null"))


def _keys(value: object) -> object:
    """The nested key structure (keys in order) of a JSON value."""
    if isinstance(value, dict):
        return [(k, _keys(v)) for k, v in value.items()]
    if isinstance(value, list):
        return [_keys(v) for v in value]
    return None


def _same(now: object, before: object, path: str = "") -> list[str]:
    """Where two JSON values differ (floats to 1e-12 relative)."""
    if isinstance(before, dict) and isinstance(now, dict):
        out = [] if list(now) == list(before) else [f"{path}: keys {list(now)} != {list(before)}"]
        for k in before:
            if k in now and k not in WALL_CLOCK:
                out += _same(now[k], before[k], f"{path}.{k}")
        return out
    if isinstance(before, list) and isinstance(now, list) and len(now) == len(before):
        return [
            d
            for i, (a, b) in enumerate(zip(now, before, strict=True))
            for d in _same(a, b, f"{path}[{i}]")
        ]
    if isinstance(before, float) and isinstance(now, float | int):
        return [] if math.isclose(now, before, rel_tol=1e-12) else [f"{path}: {now} != {before}"]
    return [] if now == before else [f"{path}: {now!r} != {before!r}"]


@pytest.mark.parametrize("name", sorted(p.stem for p in BEFORE.glob("*.json")))
def test_a_summary_reads_back_and_is_written_key_for_key(name):
    before = _before(name)
    session = {k: v for k, v in before.items() if k not in COMMAND_KEYS}
    summary = SessionSummary.from_dict(session)
    after = _json(summary.as_dict())
    assert list(after) == list(session)
    assert after == session
    # typed, not text: the ending, the loop and the faults
    assert summary.ended is EndReason.of(before["ended"])
    assert summary.done == (before["ended"] == "done")
    assert summary.loop is LoopKind(before["loop"])
    assert summary.faults == before["faults"]
    assert isinstance(summary.fault, Fault)


def test_an_arm_run_that_tripped_the_watchdog_is_typed():
    summary = SessionSummary.from_dict(_before("track_arm_fsf"))
    assert summary.ended is EndReason.WATCHDOG and not summary.done
    assert summary.watchdog is not None and summary.watchdog.tripped
    assert summary.watchdog.saturation_time == 0.05 and summary.watchdog.error_bound == 0.2
    assert summary.fault_other_joints == Fault.REF_ACCELERATION
    assert summary.arm is not None and math.isnan(summary.arm.max_flange_target_m)
    assert summary.as_dict()["warning"] == "watchdog"


LOCKSTEP_RUNS = [
    pytest.param(
        "run_fsf_native",
        ["--controller", "fsf", "--trajectory", "sinusoid", "--log", "LOG/run.mcap"],
        False,
        marks=pytest.mark.skipif(not native_available(), reason="native core not built"),
    ),
    pytest.param(
        "run_pd_stiffness_python",
        ["--controller", "pd-stiffness", "--trajectory", "minimum-jerk"],
        True,
    ),
    pytest.param(
        "run_position_mode", ["--controller", "position-mode", "--trajectory", "sinusoid"], False
    ),
]


@pytest.mark.parametrize(("name", "options", "python"), LOCKSTEP_RUNS)
def test_a_lockstep_run_prints_the_json_it_printed_before(
    name, options, python, tmp_path, capsys, monkeypatch
):
    if python:
        monkeypatch.setenv(PYTHON_PATH_ENV, "1")
    options = [o.replace("LOG", str(tmp_path)) for o in options]
    code = main(["run", "--emulate", "--duration", "1", "--json", *options])
    now = json.loads(capsys.readouterr().out)
    before = _before(name)
    if "log" in before:
        before["log"] = before["log"].replace("/LOG", str(tmp_path))
    assert code == 0 and now["completed"] is True
    assert _keys({k: v for k, v in now.items() if k not in WALL_CLOCK}) == _keys(
        {k: v for k, v in before.items() if k not in WALL_CLOCK}
    )
    assert _same(now, before) == []
    if "log" in before:  # the log's statistics hold the summary as the session wrote it
        from lbrtrack.recording.mcap_log import read_mcap_extras

        written = read_mcap_extras(Path(now["log"]))["statistics"]["summary"]
        expected = {k: v for k, v in now.items() if k not in ("log", "trajectory", "controller",
                                                                  *COMMAND_KEYS)}  # fmt: skip
        assert _json(written) == expected
