"""The saturation watchdog on the whole arm, native core against the Python reference.

Each joint is its own loop and has its own saturation run (``lbrtrack.control.runtime.
watchdog``, ``native/include/lbrtrack/watchdog.hpp``). The case that tripped ``demo --arm``
with the PD laws: at each 4 ms target tick a joint's velocity steps, its PD's command steps by
``Cd dv`` and the guard's 2 N m/ms slew spreads that over a few cycles, now on A2, then on A4;
some joint is limited in nearly every cycle, none for long. Both loops must count the same
cycles and runs and leave the session running; a joint held at its torque limit must still
trip, on that joint, in both.
"""

from __future__ import annotations

import pytest

pytest.importorskip("pinocchio")

from lbrtrack.live.arm_session import ARM_START_POSE
from tests.native.conftest import requires_core
from tests.native.harness import arm_pair, script, stream_pair

pytestmark = requires_core

#: The PD command's step at each velocity reversal, ``Cd * 2 v`` (N m): four to five cycles
#: of the guard's 2 N m/ms slew, so that A2's and A4's limited cycles join up.
STEP_NM = 9.0
#: The joints that take turns (0-based: A2, A4) and the cycle of their 8 ms period they step at.
TURNS = {1: 0, 3: 4}


def _turns(state: dict, ramp: int | None = None):
    """Every 4 ms tick: A2 and A4 follow a triangle wave whose velocity reverses every 8 ms,
    A4 4 ms after A2, so their PD commands step in turns; the others hold the start pose
    (joint ``ramp``, 0-based, instead runs away at 0.3 rad/s). Records, before each cycle,
    which joints the Python loop's last commanding cycle limited."""
    q = list(ARM_START_POSE)

    def extra(k: int, now: float, pair) -> None:  # type: ignore[no-untyped-def]
        client = pair.client
        if client.active_cycles > state["active"]:  # the last cycle commanded: its limits
            state["active"] = client.active_cycles
            state["masks"].append(sum(1 << i for i, s in enumerate(client.states) if s.saturated))
        if k % 4:
            return
        for i in range(7):
            v = 0.0
            if i == ramp:
                v = 0.3
                q[i] += v * 0.004
            elif i in TURNS:
                v = STEP_NM / (2.0 * client.controllers[i].Cd)
                if ((k - TURNS[i]) // 8) % 2:
                    v = -v
                q[i] += v * 0.004
            seg = (now, q[i], v, 0.0, 0.0, "ok")
            pair.latest_py[i].publish(seg)
            pair.latest_nat[i].publish(seg)

    return extra


def _longest(masks: list[int], bits: int) -> int:
    """Longest run of cycles in which any joint of ``bits`` was limited."""
    best = run = 0
    for m in masks:
        run = run + 1 if m & bits else 0
        best = max(best, run)
    return best


def test_joints_limited_in_turns_do_not_trip_either_loop():
    pair = arm_pair("pd", 0.0, core_gravity=True)
    state: dict = {"masks": [], "active": 0}
    stream_pair(pair, script(active=600), stop=0, extra=_turns(state))
    py = pair.client.watchdog_summary()
    assert pair.native.watchdog_summary() == py
    masks = state["masks"]
    # some joint limited for far longer than 50 ms in a row (what tripped the arm before) ...
    assert _longest(masks, 0b1111111) > 100
    # ... but each joint for a few cycles only: no loop out of control, no trip
    assert max(_longest(masks, 1 << i) for i in range(7)) <= 8
    assert 2 <= py["longest_saturation_cycles"] <= 8
    assert py["longest_saturation_joint"] in ("A2", "A4") and py["reason"] is None
    assert py["saturated_cycles"] > 500 and py["trips"] == 0


def test_a_joint_held_at_its_torque_limit_trips_on_that_joint_in_both_loops():
    """A4 clamped at 1 N m while its target runs away from it: its command is limited in
    every cycle; 50 ms on, both loops trip on A4 at the same cycle (replies agree throughout,
    ``stream_pair``)."""
    from dataclasses import replace

    from lbrtrack.control.runtime import IIWA14_LIMITS, ControllerSettings, make_controller

    pair = arm_pair("pd", 0.0, core_gravity=True)
    c = pair.client.controllers[3]
    clamped = make_controller(
        "pd", c.params, ControllerSettings(limits=replace(IIWA14_LIMITS[3], torque=1.0))
    )
    pair = arm_pair("pd", 0.0, core_gravity=True, replace_joint=(3, clamped))
    state: dict = {"masks": [], "active": 0}
    stream_pair(pair, script(active=600), stop=0, extra=_turns(state, ramp=3))
    py = pair.client.watchdog_summary()
    assert pair.native.watchdog_summary() == py
    assert py["reason"] == "saturation" and py["longest_saturation_joint"] == "A4"
    assert py["value"] == pytest.approx(0.05, abs=1.5e-3)
