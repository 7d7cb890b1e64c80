"""``--feedforward`` / ``--following-poles-hz`` on the commands that choose controllers."""

from __future__ import annotations

import json

import pytest

from lbrtrack.cli.main import build_parser, main

SHORT = ["experiment", "tracking", "--controllers", "fsf", "--half-period", "0.2", "--json"]


def test_defaults_by_use():
    parser = build_parser()
    assert parser.parse_args(["experiment", "tracking"]).feedforward == "per-law"
    assert parser.parse_args(["run"]).feedforward == "model-following"
    assert parser.parse_args(["track"]).feedforward == "model"
    assert parser.parse_args(["demo"]).feedforward == "per-law"


def test_experiment_reports_the_feedforward_and_it_acts(capsys):
    assert main([*SHORT, "--feedforward", "model-following"]) == 0
    mf = json.loads(capsys.readouterr().out)
    assert mf["feedforward"] == "model-following"
    desc = mf["controllers"]["fsf"]["description"]
    # the gearing ripple is cancelled by default, and the internal poles are then 8.5 Hz
    assert mf["ripple_compensation"] == desc["ripple_compensation"] == "feedforward"
    assert desc["feedforward"] == "model-following" and desc["following_poles_hz"] == [8.5] * 4
    assert desc["feedforward_limited_cycles"] == 0  # 1e4 N m/s is enough for 1.2 rad/s^2
    assert main([*SHORT, "--feedforward", "law"]) == 0
    law = json.loads(capsys.readouterr().out)
    assert law["controllers"]["fsf"]["description"]["feedforward"] == "inertial"
    # the model feedforward tracks the 0.2 s square wave better than the inertial one (with the
    # sampled default design: 0.91 against 1.17 mrad; 0.5x with the filter-aware design)
    assert mf["controllers"]["fsf"]["max_error"] < 0.85 * law["controllers"]["fsf"]["max_error"]
    assert main([*SHORT, "--ripple-compensation", "none"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["ripple"] is None
    assert plain["controllers"]["fsf"]["description"]["following_poles_hz"] == [7.5] * 4


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--feedforward", "magic"], "--feedforward"),
        (["--feedforward", "model", "--following-poles-hz", "5", "5", "5", "5"], "applies to"),
        (["--following-poles-hz", "5", "5", "-1", "5"], "--following-poles-hz"),
    ],
)
def test_bad_feedforward_options_are_refused(args, needle, capsys):
    assert main([*SHORT, *args]) == 2
    captured = capsys.readouterr()
    assert needle in captured.out + captured.err
