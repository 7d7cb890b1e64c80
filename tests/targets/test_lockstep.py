"""The conditioned synthetic hand driving the tracking controllers on the simulated joint."""

import numpy as np
import pytest

from lbrtrack.experiments.runner import run_tracking
from lbrtrack.simulation import JointSimConfig
from lbrtrack.targets.conditioning import ConditioningConfig, TargetConditioner
from lbrtrack.targets.lockstep import condition_lockstep
from lbrtrack.targets.mapping import A1PointingMapping
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

R = 0.8


def test_replayed_trajectory_returns_the_loop_samples():
    hand = SyntheticHand(SyntheticHandConfig(seed=2, duration=3.0))
    src = PathSource(hand, latency=0.01).start(0.0)
    run = condition_lockstep(src.pending, TargetConditioner(), 3.0)
    traj = run.as_trajectory()
    assert traj.duration == pytest.approx(3.0 - 0.001)
    ev = traj.evaluate(run.t[::97])
    assert np.array_equal(ev[0], run.theta[::97]) and np.array_equal(ev[3], run.jerk[::97])
    assert traj.evaluate(np.array([99.0]))[0, 0] == run.theta[-1]  # holds after the end


def test_fsf_follows_the_conditioned_hand_within_the_issue_goals():
    """Issue 7: best controller max endpoint error < 1 cm, RMS < 3 mm (tip at 0.8 m)."""
    duration = 12.0
    hand = SyntheticHand(SyntheticHandConfig(seed=0, duration=duration))
    src = PathSource(hand, latency=0.012, processing=0.008, noise=1e-4, seed=1).start(0.0)
    theta0 = float(hand.cylindrical(np.array([0.0]))[0, 0])
    cond = TargetConditioner(A1PointingMapping(tip_radius=R), ConditioningConfig(), theta0=theta0)
    run = condition_lockstep(src.pending, cond, duration + 0.6)
    result = run_tracking(["fsf"], run.as_trajectory(), JointSimConfig())
    fsf = result.run("fsf")
    keep = fsf.t > 1.0
    error = R * (fsf.theta_l_des - fsf.theta_l_true)[keep]
    assert np.max(np.abs(error)) < 0.01
    assert np.sqrt(np.mean(error**2)) < 0.003
    assert fsf.metrics.faults == 0
