"""The saturation watchdog: when it trips, on what, and that it stays tripped."""

from __future__ import annotations

import math

import pytest

from lbrtrack.control.runtime.watchdog import (
    WatchdogConfig,
    WatchdogReason,
    WatchdogState,
    watch,
)
from lbrtrack.errors import ParameterError


def _cycles(cfg, pattern, error=0.0, fault=0, dt=1e-3):
    """Run ``watch`` over a boolean saturation pattern; the cycle index it tripped at."""
    st = WatchdogState()
    for k, sat in enumerate(pattern):
        if watch(cfg, st, k * dt, sat, error, fault):
            return k, st
    return None, st


def test_saturation_trips_after_its_time_without_a_free_cycle():
    cfg = WatchdogConfig(saturation_time=0.05)
    k, st = _cycles(cfg, [True] * 100)
    # limited from t = 0 s: at t = 0.05 s it has been limited for 50 ms (51 cycles)
    assert k == 50 and st.reason == WatchdogReason.SATURATION and st.trips == 1
    assert st.value == pytest.approx(0.05, abs=1e-12)
    # one free cycle every 40 restarts the count: never trips, every limited cycle counted
    k, st = _cycles(cfg, [i % 41 != 40 for i in range(400)])
    assert k is None and st.saturated_cycles == 400 - 9 and st.longest_run == 40


def test_tracking_error_and_faults_trip_at_once_and_it_stays_tripped():
    cfg = WatchdogConfig(error_bound=0.2)
    k, st = _cycles(cfg, [False] * 5, error=0.2000001)
    assert k == 0 and WatchdogReason(st.reason).label == "tracking-error"
    k, st = _cycles(cfg, [False] * 5, error=math.nan)
    assert k == 0 and st.reason == WatchdogReason.TRACKING_ERROR
    assert _cycles(cfg, [False] * 5, error=0.2)[0] is None  # on the bound: fine
    k, st = _cycles(cfg, [False] * 5, fault=4)
    assert k == 0 and st.summary()["reason"] == "controller-fault" and st.value == 4.0
    for t in range(1, 10):  # stays tripped, trips once
        assert watch(cfg, st, t * 1e-3, False, 0.0, 0) == WatchdogReason.FAULT
    assert st.trips == 1 and st.summary()["t_trip"] == 0.0
    # told not to trip on faults, or disabled: counts only
    assert _cycles(WatchdogConfig(trip_on_fault=False), [False] * 5, fault=4)[0] is None
    k, st = _cycles(WatchdogConfig(enabled=False), [True] * 200, error=1.0, fault=1)
    assert k is None and st.saturated_cycles == 200 and st.summary()["reason"] is None


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"saturation_time": 0.0}, "saturation_time"),
        ({"saturation_time": math.inf}, "saturation_time"),
        ({"error_bound": -1.0}, "error_bound"),
        ({"error_bound": "big"}, "error_bound"),
        ({"enabled": 1}, "enabled"),
    ],
)
def test_bad_watchdog_settings_name_the_field(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        WatchdogConfig(**kwargs)


def test_the_verdict_uses_the_watchdogs_default_time():
    from lbrtrack.control.runtime.watchdog import DEFAULT_WATCHDOG
    from lbrtrack.live.verdict import SATURATION_TIME_S

    assert DEFAULT_WATCHDOG.saturation_time == SATURATION_TIME_S


def _masks(cfg, masks, dt=1e-3):
    """Run ``watch`` over per-cycle joint masks; the cycle index it tripped at and the state."""
    st = WatchdogState()
    for k, mask in enumerate(masks):
        if watch(cfg, st, k * dt, mask, 0.0, 0):
            return k, st
    return None, st


def test_each_joint_has_its_own_saturation_run():
    """The arm's case: A2 and A4 limited in turns for 4 cycles each (the slew limit spreading
    a command step at each 4 ms target tick): some joint is limited in every cycle, but no
    joint for more than 4 in a row, so no loop is out of control and it never trips; a joint
    limited for 50 ms trips on its own, the others' runs not counted in."""
    cfg = WatchdogConfig(saturation_time=0.05)
    turns = [0b0010 if (k // 4) % 2 == 0 else 0b1000 for k in range(1000)]
    k, st = _masks(cfg, turns)
    assert k is None and st.saturated_cycles == 1000
    assert st.longest_run == 4 and st.summary()["longest_saturation_joint"] == "A2"
    # A4 limited throughout from cycle 100 beside A2's turns: trips 50 ms later, on A4
    k, st = _masks(cfg, [m | (0b1000 if i >= 100 else 0) for i, m in enumerate(turns)])
    first = next(i for i in range(100, 200) if i * 1e-3 - 100 * 1e-3 >= 0.05)  # 150 or 151
    assert first in (150, 151) and k == first and st.reason == WatchdogReason.SATURATION
    assert st.joint == 3 and st.value == pytest.approx((first - 100) * 1e-3, abs=1e-12)
    assert st.summary()["longest_saturation_joint"] == "A4" and st.longest_run == first - 99
    # a free cycle of that joint restarts its run, whatever the other joints do
    k, st = _masks(cfg, [0b1 if i % 41 != 40 else 0b1111110 for i in range(400)])
    assert k is None and st.longest_run == 40 and st.longest_joint == 0
    # the A1-only callers pass a bool: A1's run
    k, st = _cycles(cfg, [True] * 60)
    assert k == 50 and st.joint == 0
