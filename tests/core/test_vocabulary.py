"""Shared vocabulary one layer down: Reference, TargetStatus, the position-mode strategy."""

import subprocess
import sys

from lbrtrack.control.runtime import Reference as RuntimeReference
from lbrtrack.core import POSITION_MODE, Reference, command_mode, is_position_mode
from lbrtrack.live import TARGET_CODES as LIVE_CODES
from lbrtrack.live.client import target_code as live_target_code
from lbrtrack.targets import TARGET_CODES, TargetStatus, target_code


def test_reference_lives_below_trajectories_and_targets():
    assert RuntimeReference is Reference
    code = (
        "import sys, lbrtrack.trajectories, lbrtrack.targets;"
        "print(sorted(m for m in sys.modules if m.startswith('lbrtrack.control')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_target_status_codes_and_labels():
    # the log's codes are unchanged (recorded logs stay readable)
    assert [int(s) for s in TargetStatus] == [0, 1, 2, 3, 4, 5, 6]
    assert TARGET_CODES is LIVE_CODES and live_target_code is target_code
    assert {s.label: int(s) for s in TargetStatus} == {
        "ok": 0,
        "not started": 1,
        "stale": 2,
        "rejected": 3,
        "reacquiring": 4,
        "limited": 5,
        "publisher": 6,
    }
    cases = {
        "ok": TargetStatus.OK,
        "done": TargetStatus.OK,
        "no target yet": TargetStatus.NOT_STARTED,
        "stale: no sample for 0.2 s": TargetStatus.STALE,
        "stale: target publisher silent": TargetStatus.PUBLISHER,
        "jump rejected": TargetStatus.REJECTED,
        "reacquiring (blend 40 %)": TargetStatus.REACQUIRING,
        "at joint limit": TargetStatus.LIMITED,
        "something new": TargetStatus.STALE,
    }
    for text, status in cases.items():
        assert target_code(text) == status
        assert type(target_code(text)) is int  # a plain int on the 1 kHz path


def test_position_mode_strategy():
    assert POSITION_MODE == "position-mode" and is_position_mode(POSITION_MODE)
    assert command_mode(POSITION_MODE) == "position" and command_mode("fsf") == "torque"


def test_command_mode_is_an_enum_that_reads_as_its_name():
    from lbrtrack.core.modes import SessionCommandMode

    assert command_mode(POSITION_MODE) is SessionCommandMode.POSITION
    assert command_mode("model-based") is SessionCommandMode.TORQUE
    assert f"{SessionCommandMode.TORQUE}" == "torque"  # configuration and JSON keep the name
