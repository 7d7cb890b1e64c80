"""``lbrtrack monitor`` watches the emulator without moving it."""

import json

from lbrtrack.cli.main import main


def test_monitor_sees_the_session_and_the_arm_stays_put(capsys):
    assert main(["monitor", "--emulate", "--cycles", "1500", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cycles"] == 1500
    assert out["states"][-1] == "COMMANDING_ACTIVE"
    assert "EXCELLENT" in out["quality_seen"]
    # the hold default commands nothing: motor positions do not drift (encoder resolution)
    spread = [hi - lo for hi, lo in zip(out["theta_m"]["max"], out["theta_m"]["min"], strict=True)]
    assert max(spread) < 1e-4
    assert out["emulator"]["safety_stops"] == 0


def test_monitor_refuses_a_bad_cycle_count(capsys):
    assert main(["monitor", "--emulate", "--cycles", "0"]) == 2
    assert "--cycles" in capsys.readouterr().err
