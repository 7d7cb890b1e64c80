"""One native cycle type per command mode (``native/include/lbrtrack/cycles.hpp``): the mode
is the shared vocabulary's ``CycleMode``, fixed when the session is made, checked against the
FRI command mode, and a setter of another mode is refused with the mode named."""

from __future__ import annotations

import math

import pytest

from lbrtrack.core.vocabulary import CycleMode
from lbrtrack.fri.client import ClientConfig
from lbrtrack.live.client import build_controllers
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget
from lbrtrack.simulation import ARM_PARAMS
from lbrtrack.trajectories import SampledTrajectory, Sinusoid
from tests.native.conftest import requires_core

pytestmark = requires_core


def _config(mode: str) -> ClientConfig:
    return ClientConfig(robot_host="127.0.0.1", port=0, bind_host="127.0.0.1", mode=mode)


def _table() -> AnchoredTrajectory:
    return AnchoredTrajectory(SampledTrajectory.from_trajectory(Sinusoid(0.05, 2.0), 1e-3, 1.0))


def test_the_core_exports_the_modes_the_vocabulary_names():
    from lbrtrack import _core

    assert _core.VOCABULARY["CYCLE_MODE"] == {m.name: int(m) for m in CycleMode}
    assert [int(m) for m in CycleMode] == list(range(5))


def test_each_session_runs_its_own_cycle_type():
    from lbrtrack.live.native_loop import (
        NativeArmPositionSession,
        NativeArmTrackingSession,
        NativeLatestTarget,
        NativeTrackingSession,
    )

    controllers = build_controllers("fsf", ARM_PARAMS)
    torque = NativeTrackingSession(
        _config("torque"), _table(), controllers=controllers, connect_robot=False
    )
    position = NativeTrackingSession(
        _config("position"), _table(), params=ARM_PARAMS, connect_robot=False
    )
    targets = [LiveTarget(NativeLatestTarget(math.nan), lambda: 0.0) for _ in range(7)]
    arm = NativeArmTrackingSession(
        _config("torque"), targets, controllers=controllers, connect_robot=False
    )
    targets = [LiveTarget(NativeLatestTarget(math.nan), lambda: 0.0) for _ in range(7)]
    arm_position = NativeArmPositionSession(
        _config("position"), targets, params=ARM_PARAMS, connect_robot=False
    )
    for session, mode in (
        (torque, CycleMode.A1_TORQUE),
        (position, CycleMode.A1_POSITION),
        (arm, CycleMode.ARM_TORQUE),
        (arm_position, CycleMode.ARM_POSITION),
    ):
        assert session.cycle_mode is mode
        assert session._s.mode == int(mode)
    # a session without a schedule, or of another mode, has no schedule state
    assert arm.schedule_state() == {} and torque._s.schedule_state() == {}


def test_a_mode_against_the_command_mode_and_another_modes_setter_are_refused():
    from lbrtrack.native import core
    from lbrtrack.native.build import session_config

    mod = core()
    torque, position = session_config(_config("torque")), session_config(_config("position"))
    with pytest.raises(ValueError, match="A1_POSITION needs the POSITION command mode"):
        mod.Session(torque, 1024, int(CycleMode.A1_POSITION))
    with pytest.raises(ValueError, match="ARM_TORQUE needs the TORQUE command mode"):
        mod.Session(position, 1024, int(CycleMode.ARM_TORQUE))
    with pytest.raises(ValueError, match="EXCITATION needs the TORQUE command mode"):
        mod.Session(position, 1024, int(CycleMode.EXCITATION))
    with pytest.raises(ValueError, match=r"CycleMode \(0\.\.4\)"):
        mod.Session(torque, 1024, 5)
    s = mod.Session(torque, 1024, int(CycleMode.A1_TORQUE))
    with pytest.raises(ValueError, match="set_arm: the session's mode is A1_TORQUE"):
        s.set_arm(0.05)
    with pytest.raises(ValueError, match=r"set_gravity: .* A1_TORQUE, not ARM_TORQUE"):
        s.set_gravity([0.0] * 7 * 28, 9.81)
    with pytest.raises(ValueError, match=r"excitation_state: .* not EXCITATION"):
        s.excitation_state()
    arm = mod.Session(position, 1024, int(CycleMode.ARM_POSITION))
    with pytest.raises(ValueError, match=r"set_schedule_links: .* ARM_POSITION, not ARM_TORQUE"):
        arm.set_schedule_links([0.0] * 7 * 28, 1.5e-3)
    exc = mod.Session(torque, 1024, int(CycleMode.EXCITATION))
    assert exc.excitation_state()["done"] is False
