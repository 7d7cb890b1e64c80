"""A late or early IK tick (the hand's thread starved on a loaded machine, then catching up),
on a simulated clock.

Between ticks the loop runs each joint's last segment on (position plus rate times the time
since the tick); a tick that comes ``D`` s late used to publish the position the IK planned for
the nominal tick time, so every joint's target stepped back by its rate times ``D`` (up to
23 mrad measured at load 7-10), and an early one stepped it forward. The conditioner now
starts a tick off its schedule where the loop got.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import lbrtrack.targets.arm as arm_module
from lbrtrack.targets.arm import ArmConditioningConfig, ArmTargetConditioner
from lbrtrack.targets.ik import IKConfig, flange, solve_position
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic3d import SyntheticHand3D, SyntheticHand3DConfig

pytest.importorskip("pinocchio")

from lbrtrack.model.rigid import ArmDynamics
from lbrtrack.model.robot import load_robot_model

Q0 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, math.pi - 1.7, 0.0])
DELAY = 0.020  # s the one late tick comes after its time (what a loaded machine showed)


@pytest.fixture(scope="module")
def arm() -> ArmDynamics:
    return ArmDynamics(load_robot_model("iiwa14"))


def _run(
    arm: ArmDynamics, late_at: float | None, shift: float = DELAY
) -> dict[str, np.ndarray | float]:
    """Hand and conditioner on a simulated clock, the loop reading every joint each 1 ms; the
    tick due at ``late_at`` s comes ``shift`` s late (negative: early; None: all on time)."""
    robot = load_robot_model("iiwa14")
    ik = IKConfig.for_robot(robot, q_rest=tuple(Q0))
    hand = SyntheticHand3D(SyntheticHand3DConfig(seed=0, duration=6.0))
    cfg = ArmConditioningConfig()
    start = hand.base_positions(np.array([0.0]), tremor=False)[0] + np.array(cfg.offset)
    q0 = solve_position(arm, Q0, start, flange(arm, Q0)[1], ik)[0]
    cond = ArmTargetConditioner(arm, q0, cfg, ik=ik)
    src = PathSource(hand, rate_hz=120.0, latency=0.012, noise=2e-4, seed=0)
    tick = cfg.tick_period
    n = 6000
    reads = np.empty((n, 7))
    step_at_late = math.nan
    next_tick = 0.0
    for k in range(n):
        t = k * 1e-3
        for s in src.pending(t):
            cond.add_sample(s)
        due = late_at is not None and abs(next_tick - late_at) < 1e-9
        if due and shift < 0.0 and abs(t - (late_at + shift)) < 1e-9:
            next_tick = t  # the early tick: now
        if t >= next_tick - 1e-9 and not (due and t < late_at + shift - 1e-9):
            before = np.array([out.read(t)[0] for out in cond.outputs])
            cond.tick(t)
            after = np.array([out.read(t)[0] for out in cond.outputs])
            if due:
                step_at_late = float(np.max(np.abs(after - before)))
                next_tick = t
            next_tick += tick
        reads[k] = [out.read(t)[0] for out in cond.outputs]
    t = np.arange(n) * 1e-3
    truth = hand.base_positions(t, tremor=False) + np.array(cfg.offset)
    target_err = np.linalg.norm(np.array([flange(arm, q)[0] for q in reads]) - truth, axis=1)
    return {
        "reads": reads,
        "step": step_at_late,
        "err": target_err,
        "late": cond.off_schedule_ticks,
    }


def _fastest_tick(arm: ArmDynamics) -> float:
    """The tick time (s) of the hand's fastest motion in the first 6 s."""
    hand = SyntheticHand3D(SyntheticHand3DConfig(seed=0, duration=6.0))
    t = np.arange(1000, 5800) * 1e-3
    v = np.linalg.norm(np.gradient(hand.base_positions(t, tremor=False), t, axis=0), axis=1)
    return round(float(t[np.argmax(v)]) / 0.004) * 0.004


def test_a_late_tick_starts_where_the_loop_got(arm) -> None:
    late_at = _fastest_tick(arm)
    fixed = _run(arm, late_at)
    assert fixed["late"] == 1
    # continuous: the loop's read does not move when the late tick publishes
    assert fixed["step"] < 1e-9
    # without the catch-up the same tick stepped every joint back by its rate times the delay
    old = arm_module.OFF_SCHEDULE
    try:
        arm_module.OFF_SCHEDULE = math.inf
        stepped = _run(arm, late_at)
    finally:
        arm_module.OFF_SCHEDULE = old
    assert stepped["late"] == 0
    assert stepped["step"] > 10e-3  # rad: > 0.5 rad/s on a joint for 20 ms
    # the target the loop reads stays within what the same run without a late tick gives
    on_time = _run(arm, None)
    window = slice(int(late_at * 1e3) - 50, int(late_at * 1e3) + 200)
    # (measured: 3.13 mm with the catch-up and on time, 14.2 mm stepped back)
    assert np.max(fixed["err"][window]) < np.max(on_time["err"][window]) + 1e-3
    assert np.max(stepped["err"][window]) > np.max(on_time["err"][window]) + 5e-3
    rows = np.abs(np.diff(fixed["reads"][window], axis=0)).max()
    rows_stepped = np.abs(np.diff(stepped["reads"][window], axis=0)).max()
    assert rows < 0.5 * rows_stepped


def test_an_early_tick_starts_where_the_loop_got(arm, monkeypatch) -> None:
    """A pump catching up its schedule ticks again soon after a late tick."""
    early_at = _fastest_tick(arm)
    fixed = _run(arm, early_at, shift=-0.002)
    assert fixed["late"] == 1
    assert fixed["step"] < 1e-9
    monkeypatch.setattr(arm_module, "OFF_SCHEDULE", math.inf)
    stepped = _run(arm, early_at, shift=-0.002)
    assert stepped["step"] > 1e-3  # rad: forward by the rate times the 2 ms
