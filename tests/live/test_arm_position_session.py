"""The whole arm in the built-in position mode, ``track --arm --controller position-mode``:
the native loop when the core is built, the Python reference with ``native=False``."""

from __future__ import annotations

import pytest

pytest.importorskip("pinocchio")

from tests.live.lockstep_arm import run_lockstep_arm


def _run(native: bool | None):
    return run_lockstep_arm("position-mode", native=native).as_dict()


def test_position_mode_runs_on_the_native_loop_and_agrees_with_python() -> None:
    from lbrtrack import native as native_core

    if native_core._core is None:
        pytest.skip("the native core is not built (no C++ compiler at install)")
    nat, py = _run(None), _run(False)
    assert nat["loop"] == "native" and py["loop"] == "python"
    for s in (nat, py):
        assert s["ended"] == "done" and s["active_s"] == pytest.approx(2.0, abs=0.01)
        assert s["faults"] == []
        assert s["gains"] is None
    a, b = nat["arm"], py["arm"]
    # the position mode lags the hand (tens of mm on a 0.9 m/s reach), both loops alike: the
    # native loop reads each target 1 ms younger (docs/arm.md), so not to the bit
    assert 5e-3 < a["max_flange_m"] < 0.1
    assert a["max_flange_m"] == pytest.approx(b["max_flange_m"], rel=0.1)
    assert a["rms_flange_m"] == pytest.approx(b["rms_flange_m"], rel=0.1)
