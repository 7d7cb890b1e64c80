"""Position mode checks the step between commands, not the distance to a lagging arm."""

from lbrtrack.emulator import ArmConfig, EmulatedArm, default_joint_configs


def _arm() -> EmulatedArm:
    return EmulatedArm(ArmConfig(joints=default_joint_configs(), mode="position"), 1)


def test_a_command_ahead_of_the_lagging_arm_is_accepted_step_by_step():
    arm = _arm()
    q = [0.0] * 7
    for k in range(1, 31):  # 0.3 rad ahead of the (unmoved) arm after 30 steps of 0.01 rad
        q[0] = 0.01 * k
        assert arm.check(q, None) is None
        arm.command(q, None)
    assert abs(q[0] - arm.measured_position[0]) > arm.config.max_position_offset


def test_a_jump_between_commands_is_rejected():
    arm = _arm()
    q = [0.0] * 7
    arm.command(q, None)
    q[0] = 1.5 * arm.config.max_position_offset
    assert arm.check(q, None) == "position_offset"


def test_the_first_command_is_checked_against_the_measured_position():
    arm = _arm()
    q = [0.0] * 7
    q[0] = 1.5 * arm.config.max_position_offset
    assert arm.check(q, None) == "position_offset"
