"""The join of a moving target at the start of commanding (lbrtrack.live.desired.JoinFollower),
in simulated time: the hand of the NaN-hold test (a 0.3 rad minimum-jerk reach, 0.2-1.0 s, then
at rest) conditioned on the lockstep schedule, joined from the arm at rest while it moves."""

from __future__ import annotations

import numpy as np
import pytest

from lbrtrack.core.reference import Reference
from lbrtrack.live.desired import JOIN_DONE, ReanchorBlend
from lbrtrack.targets import A1PointingMapping, ConditioningConfig, TargetConditioner
from lbrtrack.targets.lockstep import condition_lockstep
from lbrtrack.targets.sources.paced import PathSource
from tests.live.test_track_session import RADIUS, ReachThenNaN

#: A1's limits as the client hands them to the follower (speed, acceleration, jerk).
LIMITS = (1.4835298641951802, 15.0, 1.0e4)


def _conditioned():
    source = PathSource(ReachThenNaN(1.4), rate_hz=120.0, latency=0.012).start(0.0)
    conditioner = TargetConditioner(
        A1PointingMapping(tip_radius=RADIUS), ConditioningConfig(), theta0=0.0
    )
    return condition_lockstep(source.pending, conditioner, 2.6)


def _join(run, t0: float):
    k0 = int(np.searchsorted(run.t, t0))
    blend = ReanchorBlend()
    ref = Reference()

    def sample(k: int) -> None:
        ref.pos, ref.vel, ref.acc = run.theta[k], run.omega[k], run.alpha[k]
        ref.jerk, ref.snap = run.jerk[k], 0.0

    sample(k0)
    blend.start(run.t[k0], -ref.pos, -ref.vel, -ref.acc, True, LIMITS)  # the arm at rest at 0
    out = np.empty((run.t.size - k0, 3))
    for i, k in enumerate(range(k0, run.t.size)):
        sample(k)
        blend.apply(run.t[k], ref)
        out[i] = ref.pos, ref.vel, ref.acc
    return run.t[k0:], out, run.theta[k0:], blend


@pytest.mark.parametrize(("t0", "overshoot", "settled"), [(0.3, 0.02, 1e-3), (0.42, 7e-3, 1e-4)])
def test_a_moving_hand_is_joined_from_rest_and_held_where_it_stopped(t0, overshoot, settled):
    run = _conditioned()
    t, out, target, blend = _join(run, t0)
    pos, vel, acc = out.T
    assert vel[0] == 0.0 and pos[0] == 0.0  # starts at the arm's state
    end = target[-1]  # where the hand came to rest (the watchdog holds it)
    # the follower lands on where the hand stopped within its overshoot (measured 15.5 mrad for
    # a start at the hand's peak acceleration, 5.1 mrad at 0.42 s; the Hermite join it
    # replaces swung 0.11 rad back and was 0.39 rad off when the hand stopped)
    assert pos.max() - end < overshoot
    # converged onto the held target 0.6 s after the hand stopped (within 0.66 mrad for the
    # start at 0.3 s, 28 urad at 0.42 s, as the paced test asks), then exactly on it
    late = t > 1.6
    assert np.ptp(pos[late]) < settled
    assert not blend.active
    done = t > 2.0
    np.testing.assert_array_equal(pos[done], target[done])
    # its acceleration within the bound: the target's largest plus start_acceleration and the
    # start offset's own (the re-anchoring quintic's peak for it)
    bound = np.abs(run.alpha[run.t >= t0]).max() + blend.follower.base_acceleration
    assert np.abs(acc).max() <= bound + 1e-12


@pytest.mark.parametrize(("x", "quintic_s"), [(0.1, 0.625), (0.5, 3.125)])
def test_a_target_at_rest_away_from_the_arm_is_reached_as_fast_as_the_quintic(x, quintic_s):
    # a target at rest x rad away (a hand first published far from the anchor): the follower
    # brakes onto it without overshoot, about as fast as the re-anchoring quintic's T (0.98 s
    # and 3.11 s measured, against 0.63 and 3.13 s) and hands over within its tolerances
    blend = ReanchorBlend()
    ref = Reference()
    ref.set(x)
    blend.start(0.0, -x, 0.0, 0.0, True, LIMITS)
    pos = []
    t = 0.0
    while blend.active and t < 10.0:
        ref.set(x)
        blend.apply(t, ref)
        pos.append(ref.pos)
        t += 1e-3
    pos = np.array(pos)
    assert not blend.active and t < 1.6 * quintic_s
    assert pos.max() - x < 2e-6  # no overshoot beyond the jerk-limited landing (< 1 urad)
    assert x - pos[-2] < JOIN_DONE[0]  # the last follower sample before the hand-over
