"""The arm conditioner's jerk-limited follower: continuous, bounded segments from rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.targets.arm import ArmConditioningConfig, ArmTargetConditioner, follower_step
from lbrtrack.targets.ik import IKConfig
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic3d import SyntheticHand3D, SyntheticHand3DConfig

pytest.importorskip("pinocchio")

from lbrtrack.model.rigid import ArmDynamics
from lbrtrack.model.robot import load_robot_model

Q0 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, math.pi - 1.7, 0.0])
CFG = ArmConditioningConfig(acceleration_feedforward=True, smoothing_hz=5.0, follower_hz=10.0)


def _segments_at(seg: np.ndarray, t: float) -> np.ndarray:
    """``(q, v, a)`` rows of the seven segments ``(t0, q, v, a, jerk)`` evaluated at ``t``."""
    tau = t - seg[:, 0]
    q = seg[:, 1] + tau * (seg[:, 2] + tau * (0.5 * seg[:, 3] + tau * seg[:, 4] / 6.0))
    return np.array(
        [q, seg[:, 2] + tau * (seg[:, 3] + 0.5 * tau * seg[:, 4]), seg[:, 3] + tau * seg[:, 4]]
    )


def _run(times: np.ndarray, seed: int = 1) -> tuple[np.ndarray, np.ndarray, IKConfig]:
    """Published segments (ticks, 7, 5) and the IK's joint targets (ticks, 7) at ``times``;
    the arm starts at ``Q0``, away from the hand's IK solution (the join)."""
    robot = load_robot_model("iiwa14")
    arm = ArmDynamics(robot)
    ik = IKConfig.for_robot(robot, q_rest=tuple(Q0))
    hand = SyntheticHand3D(SyntheticHand3DConfig(seed=seed, duration=10.0))
    cond = ArmTargetConditioner(arm, Q0, CFG, ik=ik)
    src = PathSource(hand, rate_hz=120.0, latency=0.012, noise=2e-4, seed=seed)
    segs, ik_q = [], []
    for t in times:
        for s in src.pending(float(t)):
            cond.add_sample(s)
        ik_q.append(cond.q.copy())
        cond.tick(float(t))
        segs.append([o.segment[:5] for o in cond.outputs])
    return np.array(segs), np.array(ik_q), ik


def test_segments_are_continuous_bounded_and_start_at_rest() -> None:
    dt = CFG.tick_period
    times = np.arange(1000) * dt  # 4 s: the join, then reaches up to 1 m/s
    seg, ik_q, ik = _run(times)
    first = seg[0]
    assert np.all(first[:, 1] == Q0) and np.all(first[:, 2:4] == 0.0)  # at rest at q0
    # each segment starts where the last one has got to: position, velocity, acceleration
    ends = np.array([_segments_at(seg[k], times[k + 1]) for k in range(len(times) - 1)])
    starts = seg[1:, :, 1:4].transpose(0, 2, 1)
    assert np.max(np.abs(ends - starts)) < 1e-9
    assert np.max(np.abs(seg[:, :, 3])) <= CFG.follower_max_acceleration + 1e-9
    assert np.max(np.abs(seg[:, :, 4])) <= CFG.follower_max_jerk + 1e-9
    assert np.all(np.abs(seg[:, :, 2]) <= np.array(ik.qd_max) + 1e-6)
    # it follows the IK, from Q0 away from the hand's solution: once joined (0.8 s) A1-A6
    # within 0.02 rad of the IK's targets (measured 0.014, A4), the
    # wrist roll A7 lags up to 0.18 rad in its 2.1 rad/s turns (the IK's rates change at up to
    # 30 rad/s^2, the follower's at 8), 0.02 rad RMS over all
    err = seg[200:, :, 1] - ik_q[200:]
    assert np.max(np.abs(Q0 - ik_q[100])) > 0.05
    assert np.max(np.abs(err[:, :6])) < 0.02
    assert np.max(np.abs(err[:, 6])) < 0.2
    assert float(np.sqrt(np.mean(err**2))) < 0.03


def test_an_off_schedule_tick_starts_where_the_loop_got() -> None:
    dt = CFG.tick_period
    times = np.concatenate([np.arange(300) * dt, 300 * dt + 0.013 + np.arange(50) * dt])
    seg, _, _ = _run(times, seed=2)
    late = 300  # 17 ms after the last tick instead of 4 ms
    got = _segments_at(seg[late - 1], times[late])
    assert np.max(np.abs(got - seg[late, :, 1:4].T)) < 1e-9


def test_follower_step_keeps_the_bounds_and_brakes_before_the_speed_limit() -> None:
    dt = 0.004
    omega = 2.0 * math.pi * 10.0
    # far from a target that moves fast: the jerk, the acceleration and the speed in bounds
    state = np.array([[0.0, 0.0], [0.0, 1.4], [0.0, 7.0]])
    target = np.array([[1.0, 5.0], [3.0, 3.0], [0.0, 0.0]])
    vmax = np.array([1.5, 1.5])
    x = state.copy()
    for _ in range(400):
        j = follower_step(x, target, omega, dt, 8.0, 1000.0, vmax)
        assert np.all(np.abs(j) <= 1000.0 + 1e-9)
        x = np.array(
            [
                x[0] + dt * (x[1] + dt * (0.5 * x[2] + dt * j / 6.0)),
                x[1] + dt * (x[2] + 0.5 * dt * j),
                x[2] + dt * j,
            ]
        )
        assert np.all(np.abs(x[2]) <= 8.0 + 1e-9)
        assert np.all(np.abs(x[1]) <= 1.5 + 1e-6)
        target[0] += dt * target[1]
    # the 3 rad/s target is beyond the 1.5 rad/s limit: the follower runs at the limit
    assert x[1] == pytest.approx([1.5, 1.5], abs=1e-3)


def test_follower_settings_are_checked() -> None:
    with pytest.raises(ParameterError, match="follower_hz"):
        ArmConditioningConfig(follower_hz=-1.0)
    with pytest.raises(ParameterError, match="follower_hz"):
        ArmConditioningConfig(follower_hz=40.0)  # 0.16 cycle per 4 ms tick
    with pytest.raises(ParameterError, match="follower_max_jerk"):
        ArmConditioningConfig(follower_max_jerk=0.0)
