"""Why the loop does not blend the PD laws' rate-only arm targets within one tick (lockstep).

The arm conditioner's rate-only segments ``(t, q, qd, 0, 0)`` step in velocity at every 4 ms
tick. A blend that made the reference continuous in position, velocity and acceleration
within the tick, ending on the next knot (no added latency), asks ``~36 |dv| / T^2`` of
jerk and ``1.875 |dv| / T`` of acceleration (``T`` = 4 ms, the quintic Hermite terms'
peaks); the controllers refuse a reference beyond 1e4 rad/s^3 and 15 rad/s^2
(``JointLimits``, plausibility bounds). Measured here on the synthetic hand (``docs/arm.md``,
the reference between target ticks).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbrtrack.control.runtime.limits import JointLimits
from lbrtrack.targets.arm import ArmConditioningConfig, ArmTargetConditioner, condition_arm_lockstep
from lbrtrack.targets.ik import IKConfig, flange, solve_position
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic3d import SyntheticHand3D, SyntheticHand3DConfig

pytest.importorskip("pinocchio")

from lbrtrack.model.rigid import ArmDynamics
from lbrtrack.model.robot import load_robot_model

Q0 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, math.pi - 1.7, 0.0])
T = 0.004


def test_rate_steps_are_beyond_what_a_one_tick_smooth_blend_may_ask() -> None:
    arm = ArmDynamics(load_robot_model("iiwa14"))
    ik = IKConfig.for_robot(load_robot_model("iiwa14"), q_rest=tuple(Q0))
    hand = SyntheticHand3D(SyntheticHand3DConfig(seed=0, duration=6.0))
    cfg = ArmConditioningConfig()  # the PD laws': rate only
    _, R0 = flange(arm, Q0)
    q0 = solve_position(arm, Q0, hand.base_positions(np.array([0.0]))[0] + cfg.offset, R0, ik)[0]
    cond = ArmTargetConditioner(arm, q0, cfg, ik=ik)
    src = PathSource(hand, rate_hz=120.0, latency=0.012, noise=2e-4, seed=0)
    run = condition_arm_lockstep(src.pending, cond, 6.0)
    dv = np.abs(np.diff(run.qd[250:], axis=0))  # after the first second: no start transient
    lim = JointLimits()
    jerk = 36.0 * dv.max(axis=1) / T**2
    acc = 1.875 * dv.max(axis=1) / T
    # in most ticks some joint's rate step would take the blend's jerk past the bound
    # (measured: 88 % of the ticks, median step 0.041 rad/s) ...
    assert np.mean(jerk > lim.jerk) > 0.5
    # ... and in some its acceleration too: the largest steps are the IK's acceleration
    # bound over one tick (30 rad/s^2 x 4 ms), on every joint
    assert np.max(acc) > 3.0 * lim.acceleration
    assert dv.max(axis=0) == pytest.approx(np.full(7, ik.max_acceleration * T), rel=1e-9)
