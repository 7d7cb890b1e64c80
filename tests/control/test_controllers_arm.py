"""Seven joint controllers, one per joint, on the seven-joint arm simulator."""

import math

import pytest

from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.control.runtime.limits import IIWA14_LIMITS
from lbrtrack.control.runtime.reference import Reference
from lbrtrack.simulation import ARM_PARAMS, ArmSimulator, default_arm_configs
from lbrtrack.trajectories import MinimumJerk


def test_seven_fsf_controllers_follow_seven_moves_on_the_arm_simulator():
    ctrls = [
        make_controller("fsf", p, ControllerSettings(limits=lim))
        for p, lim in zip(ARM_PARAMS, IIWA14_LIMITS, strict=True)
    ]
    states = [c.new_state() for c in ctrls]
    refs = [Reference() for _ in ctrls]
    moves = [MinimumJerk(0.0, 0.05 * (i + 1), 0.8, start=0.1) for i in range(7)]
    arm = ArmSimulator(default_arm_configs(), seed=0)
    tau_d = [0.0] * 7
    for k in range(1500):
        t = k * 1e-3
        theta_m, tau_J = arm.theta_m, arm.tau_J
        for i in range(7):
            moves[i].sample(t, refs[i])
            tau_d[i] = ctrls[i].step(states[i], t, theta_m[i], tau_J[i], refs[i])
        arm.step(tau_d)
    assert [s.fault for s in states] == [0] * 7
    # at rest, motor stiction and link friction (Fig. 10) leave errors of 1-3 mrad
    for i, joint in enumerate(arm.joints):
        assert joint.true_theta_l == pytest.approx(0.05 * (i + 1), abs=4e-3)


def test_a_bad_joint_sample_faults_that_joint_only():
    ctrls = [make_controller("pd", p) for p in ARM_PARAMS]
    states = [c.new_state() for c in ctrls]
    ref = Reference()
    MinimumJerk(0.0, 0.1, 1.0).sample(0.001, ref)
    theta = [0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0]
    tau_d = [c.step(s, 0.001, q, 0.0, ref) for c, s, q in zip(ctrls, states, theta, strict=True)]
    assert all(math.isfinite(x) for x in tau_d)
    faults = [s.fault for s in states]
    assert faults[2] and not any(faults[:2] + faults[3:])


def _least_damped(params, gains, delay_samples):
    from lbrtrack.control.sampled import sampled_closed_loop_poles
    from lbrtrack.model import describe_roots

    poles = sampled_closed_loop_poles(params, gains, delay_samples=delay_samples)
    return poles.stable, min(r.zeta for r in describe_roots(poles.s))


def test_pd_gains_carried_over_by_motor_inertia_keep_every_arm_joint_damped():
    from lbrtrack.control.gains import PAPER_PD
    from lbrtrack.control.runtime import joint_pd_gains
    from lbrtrack.live.client import build_controllers

    # the paper's A1 gains on the wrist: A7's loop (one sample of sensor delay) is all but
    # undamped, and a second sample of delay makes it unstable
    assert _least_damped(ARM_PARAMS[6], PAPER_PD, 1)[1] < 0.05
    assert not _least_damped(ARM_PARAMS[6], PAPER_PD, 2)[0]
    built = build_controllers("pd-stiffness", ARM_PARAMS)
    assert (built[0].Cp, built[0].Cd) == (PAPER_PD.Cp, PAPER_PD.Cd)  # A1: the paper's gains
    for p, ctrl in zip(ARM_PARAMS, built, strict=True):
        gains = joint_pd_gains(p)
        assert (ctrl.Cp, ctrl.Cd) == pytest.approx((gains.Cp, gains.Cd), rel=1e-12)
        assert ctrl.Cp / p.Jc == pytest.approx(PAPER_PD.Cp / 1.03, rel=1e-12)
        for delay in (1, 2):
            stable, zeta = _least_damped(p, gains, delay)
            assert stable and zeta > 0.2, (p.name, delay, zeta)
