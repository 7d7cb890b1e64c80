"""Seven controllers behind FRI's TorqueController shape, on the seven-joint simulator."""

import math

import pytest

from lbrtrack.control.runtime.arm import ArmTracking
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.control.runtime.limits import IIWA14_LIMITS
from lbrtrack.errors import ParameterError
from lbrtrack.simulation import ARM_PARAMS, ArmSimulator, default_arm_configs
from lbrtrack.trajectories import MinimumJerk


def test_arm_tracking_follows_seven_moves_on_the_arm_simulator():
    ctrls = [
        make_controller("fsf", p, limits=lim)
        for p, lim in zip(ARM_PARAMS, IIWA14_LIMITS, strict=True)
    ]
    moves = [MinimumJerk(0.0, 0.05 * (i + 1), 0.8, start=0.1) for i in range(7)]
    arm_ctrl = ArmTracking(ctrls, moves)
    arm = ArmSimulator(default_arm_configs(), seed=0)
    tau_d = [0.0] * 7
    arm_ctrl.reset(5.0, arm.theta_m, arm.tau_J)
    for k in range(1500):
        arm_ctrl.step(5.0 + k * 1e-3, arm.theta_m, arm.tau_J, tau_d)
        arm.step(tau_d)
    assert arm_ctrl.faults == [0] * 7
    # at rest, motor stiction and link friction (Fig. 10) leave errors of 1-3 mrad
    for i, joint in enumerate(arm.joints):
        assert joint.true_theta_l == pytest.approx(0.05 * (i + 1), abs=4e-3)


def test_arm_tracking_reports_a_bad_joint_without_raising():
    ctrls = [make_controller("pd", p) for p in ARM_PARAMS]
    arm_ctrl = ArmTracking(ctrls, [MinimumJerk(0.0, 0.1, 1.0)] * 7)
    arm_ctrl.reset(0.0, [0.0] * 7, [0.0] * 7)
    tau_d = [0.0] * 7
    theta = [0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0]
    arm_ctrl.step(0.001, theta, [0.0] * 7, tau_d)
    assert all(math.isfinite(x) for x in tau_d)
    assert arm_ctrl.faults[2] and not any(arm_ctrl.faults[:2] + arm_ctrl.faults[3:])
    with pytest.raises(ParameterError):
        ArmTracking(ctrls, [MinimumJerk(0.0, 0.1, 1.0)] * 6)
