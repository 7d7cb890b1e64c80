"""The reference feedforward of every law (lbrtrack.control.runtime.feedforward)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbrtrack.control.gains import FSFGains
from lbrtrack.control.runtime import (
    FAULT_REF_NONFINITE,
    ControllerSettings,
    Feedforward,
    JointLimits,
    Reference,
    make_controller,
)
from lbrtrack.control.runtime.feedforward import following_matrices
from lbrtrack.control.runtime.laws import FullStateFeedback
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import PAPER_A1
from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities
from lbrtrack.trajectories import AccelSquareWave, MinimumJerk

LAWS = ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based")
IDEAL = JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.off())


def _run(ctrl, traj, n, config=IDEAL):
    """Closed loop on a fresh simulator: (link error, tau_d, tau_ff, internal-model gap)."""
    state = ctrl.new_state()
    sim = JointSimulator(config, seed=0)
    ref = Reference()
    traj.sample(0.0, ref)
    sim.reset(theta=ref.pos)
    err = np.zeros(n)
    tau = np.zeros(n)
    tff = np.zeros(n)
    gap = 0.0
    for k in range(n):
        t = k * 1e-3
        traj.sample(t, ref)
        tau[k] = ctrl.step(state, t, sim.theta_m, sim.tau_J, ref)
        tff[k] = state.tau_ff
        sim.step(tau[k])
        if ctrl.feedforward is Feedforward.MODEL_FOLLOWING:
            gap = max(gap, abs(state.ff_x[2] - sim.true_theta_l))
        traj.sample(t + 1e-3, ref)
        err[k] = ref.pos - sim.true_theta_l
    return err, tau, tff, gap, state


def test_internal_loop_poles_are_placed():
    ad, bu, _bw, kx = following_matrices(PAPER_A1, 1e-3, (7.5, 7.5, 9.0, 11.0))
    a = np.array(ad).reshape(4, 4) - np.outer(bu, kx)
    got = np.sort(np.abs(np.linalg.eigvals(a)))
    want = np.sort(np.exp(-2 * math.pi * np.array([7.5, 7.5, 9.0, 11.0]) * 1e-3))
    assert np.allclose(got, want, rtol=1e-4)  # a repeated pole splits by ~sqrt(eps)


@pytest.mark.parametrize(
    "traj",
    [MinimumJerk(0.0, 0.5, 1.0, start=0.1), AccelSquareWave(1.2, 0.5, start=0.1, rise_time=0.02)],
    ids=["minimum-jerk", "square-wave-jerk-limited"],
)
def test_model_following_alone_drives_the_ideal_joint_along_the_reference(traj):
    """No feedback at all (zero gains), the ideal joint (Table I sampled, no delay): the joint
    is the internal model to rounding (the model is the joint's exact ZOH), and the internal
    model stays within 1e-4 rad (0.2 % of the 0.5 rad move, 0.3 % of the square wave's 0.3 rad)
    of the reference: on a reference smooth up to snap the inverse leaves only its
    half-sample Taylor residual, O(dt^2) of the command, which the 7.5 Hz internal loop holds
    to tens of urad; the model inverse alone (``model``) drifts open loop instead."""
    ctrl = FullStateFeedback(
        params=PAPER_A1, gains=FSFGains(0.0, 0.0, 0.0, 0.0), feedforward="model-following"
    )
    err, _tau, _tff, gap, state = _run(ctrl, traj, 2500)
    assert gap < 1e-12
    assert np.max(np.abs(err)) < 1e-4
    assert state.ff_limited == 0 and state.fault == 0
    bare = FullStateFeedback(
        params=PAPER_A1, gains=FSFGains(0.0, 0.0, 0.0, 0.0), feedforward="model"
    )
    err_bare = _run(bare, traj, 2500)[0]
    assert np.max(np.abs(err_bare)) > np.max(np.abs(err))
    # at rest the internal loop has brought the joint back onto the reference; the bare
    # inverse has no loop and keeps its drift
    assert abs(err[-1]) < 1e-6 < abs(err_bare[-1])


def test_model_following_does_not_depend_on_the_law_with_an_exact_model():
    """Ideal joint, no delay: every law's feedback sees zero error, so every law commands the
    internal model's torque (to 1e-6 N m) and the link moves the same (to 1e-9 rad)."""
    traj = AccelSquareWave(1.2, 0.5, start=0.1)
    runs = [
        _run(
            make_controller(law, PAPER_A1, ControllerSettings(feedforward="model-following")),
            traj,
            2400,
        )
        for law in LAWS
    ]
    for err, tau, tff, _gap, _state in runs:
        assert np.max(np.abs(tau - tff)) < 1e-6
        assert np.max(np.abs(err - runs[0][0])) < 1e-9


def test_model_following_respects_the_torque_and_rate_limits():
    lim = JointLimits(torque=12.0, torque_rate=400.0)
    ctrl = make_controller(
        "fsf", PAPER_A1, ControllerSettings(feedforward="model-following", limits=lim)
    )
    state = ctrl.new_state()
    ref = Reference()
    traj = AccelSquareWave(1.2, 0.5, start=0.1)
    prev = None
    for k in range(2400):
        traj.sample(k * 1e-3, ref)
        tau = ctrl.step(state, k * 1e-3, 0.0, 0.0, ref)  # a joint that never moves
        assert abs(tau) <= lim.torque and abs(state.ff_u) <= lim.torque
        if prev is not None:
            assert abs(state.ff_u - prev) <= lim.torque_rate * 1e-3 * (1 + 1e-12)
        prev = state.ff_u
    assert state.ff_limited > 100  # the limits were what shaped the internal joint's command


@pytest.mark.parametrize("ff", ["model", "model-following"])
def test_a_nan_reference_latches_the_fault_and_holds(ff):
    ctrl = make_controller("fsf", PAPER_A1, ControllerSettings(feedforward=ff))
    state = ctrl.new_state()
    ref = Reference()
    traj = MinimumJerk(0.0, 0.3, 0.5)
    for k in range(600):
        traj.sample(k * 1e-3, ref)
        if k == 200:
            ref.acc = math.nan
        tau = ctrl.step(state, k * 1e-3, 0.01 * k * 1e-3, 1.0, ref)
        assert math.isfinite(tau)
        assert all(math.isfinite(v) for v in state.ff_x)
    assert state.fault & FAULT_REF_NONFINITE
    assert state.hold.vel == 0.0 and math.isfinite(state.hold.pos)


def test_bad_feedforward_options_are_refused_naming_the_field():
    with pytest.raises(ParameterError, match="'feedforward' must be one of"):
        make_controller("pd", PAPER_A1, ControllerSettings(feedforward="magic"))
    with pytest.raises(ParameterError, match="'following_poles_hz'"):
        make_controller(
            "pd",
            PAPER_A1,
            ControllerSettings(feedforward="model-following", following_poles_hz=(5, 5)),
        )
    with pytest.raises(ParameterError, match="'following_poles_hz'"):
        make_controller("pd", PAPER_A1, ControllerSettings(following_poles_hz=(5, 5, 5, math.nan)))


def test_each_law_keeps_its_own_default_and_describes_the_choice():
    assert make_controller("pd", PAPER_A1).feedforward is Feedforward.INERTIAL
    assert make_controller("model-based", PAPER_A1).feedforward is Feedforward.MODEL
    d = make_controller(
        "pd", PAPER_A1, ControllerSettings(feedforward="model-following")
    ).describe()
    assert d["feedforward"] == "model-following" and len(d["following_poles_hz"]) == 4


@pytest.mark.parametrize("step", [0.01, 0.5])
def test_a_reference_step_is_followed_within_the_limits_without_overshoot(step):
    """A step of the desired position (an infeasible reference) on the ideal joint: the
    internal joint, limited to 320 N m and 1e4 N m/s, takes the real one there without
    overshoot (critically damped internal loop) and settles within 1 % in < 0.3 s."""
    ctrl = make_controller("fsf", PAPER_A1, ControllerSettings(feedforward="model-following"))
    state = ctrl.new_state()
    sim = JointSimulator(IDEAL, seed=0)
    sim.reset(theta=0.0)
    ref = Reference()
    err = np.zeros(3000)
    for k in range(3100):
        ref.set(step if k >= 100 else 0.0)
        tau = ctrl.step(state, k * 1e-3, sim.theta_m, sim.tau_J, ref)
        assert abs(tau) <= ctrl.limits.torque
        sim.step(tau)
        if k >= 100:
            err[k - 100] = step - sim.true_theta_l
    assert -err.min() < 1e-3 * step  # no overshoot
    assert np.max(np.abs(err[300:])) < 0.01 * step
    assert abs(err[-1]) < 1e-9
    if step > 0.1:
        assert state.ff_limited > 10  # the torque limit shaped the move
