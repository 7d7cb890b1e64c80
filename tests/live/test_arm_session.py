"""The whole arm tracks on the coupled emulated arm (lockstep targets, both loops)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from lbrtrack.control.runtime import make_controller
from lbrtrack.errors import ParameterError
from lbrtrack.fri.client import RobotCommand, RobotState
from lbrtrack.fri.schema import ClientCommandMode, SessionState
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live.arm import ARM_LOG_EXTRA, ArmTrackingClient
from lbrtrack.live.arm_session import (
    ARM_START_POSE,
    ArmTargetSettings,
    arm_columns,
    run_arm_session,
    scheduled_params,
)
from lbrtrack.live.desired import LiveTarget
from lbrtrack.live.link import LinkSettings
from lbrtrack.live.settings import RunSettings, TargetSettings
from lbrtrack.model.rigid import ArmDynamics
from lbrtrack.model.robot import load_robot_model
from lbrtrack.simulation import ARM_PARAMS
from lbrtrack.targets import LatestTarget
from tests.live.lockstep_arm import run_lockstep_arm


def test_gravity_view_keeps_the_link_estimate_and_removes_the_weight() -> None:
    dyn = ArmDynamics(load_robot_model("iiwa14"))
    q_l = np.array(ARM_START_POSE)
    g = dyn.gravity(q_l)
    K = np.array([p.K for p in ARM_PARAMS])
    controllers = tuple(make_controller("fsf", p) for p in ARM_PARAMS)
    feeds = tuple(LiveTarget(LatestTarget(float(v)), lambda: 0.0) for v in q_l)
    seen: list[tuple[float, float]] = []
    client = ArmTrackingClient(controllers, feeds, gravity=dyn.gravity, clock=lambda: 0.0)
    step = controllers[1].step

    class Spy:  # records what A2's controller is given
        def __getattr__(self, name):
            return getattr(controllers[1], name)

        def step(self, state, t, theta_m, tau_J, ref):
            seen.append((theta_m, tau_J))
            return step(state, t, theta_m, tau_J, ref)

    client.controllers = (controllers[0], Spy(), *controllers[2:])
    st = RobotState()
    st.session_state = SessionState.COMMANDING_ACTIVE
    st.client_command_mode = ClientCommandMode.TORQUE
    st.t = 0.001
    st.theta_m = list(q_l + g / K)  # the springs carry the links' weight
    st.tau_J = list(g)
    st.commanded_torque = [0.0] * 7
    cmd = RobotCommand()
    client.command(st, cmd)
    theta_m, tau_J = seen[0]
    assert abs(g[1]) > 40.0  # A2 holds the arm (48 N m at the start pose)
    assert tau_J == pytest.approx(0.0, abs=1e-9)
    assert theta_m == pytest.approx(q_l[1], abs=1e-12)
    assert client.link_estimates[1] == pytest.approx(q_l[1], abs=1e-12)
    assert max(abs(t) for t in cmd.joint_torque) < 1.0  # nothing to fight at rest on target
    assert client.log.names[-len(ARM_LOG_EXTRA) :] == ARM_LOG_EXTRA


def test_scheduled_params_place_gains_on_the_mass_matrix_diagonal() -> None:
    dyn = ArmDynamics(load_robot_model("iiwa14"))
    M = dyn.mass_matrix(np.array(ARM_START_POSE))
    params = scheduled_params("fsf", ARM_PARAMS, M)
    assert params[0].Jl == pytest.approx(M[0, 0]) and params[3].Jl == pytest.approx(M[3, 3])
    # the wrist joints' light links cannot take the 7-9.5 Hz poles: they keep their own Jl
    assert params[6].Jl == ARM_PARAMS[6].Jl


@pytest.mark.parametrize("native", [False, True], ids=["python", "native"])
def test_the_flange_follows_the_3d_hand_on_the_coupled_arm(native: bool) -> None:
    from lbrtrack import native as native_core

    if native and native_core._core is None:
        pytest.skip("the native core is not built (no C++ compiler at install)")
    result = run_lockstep_arm("fsf", native=native)
    s = result.as_dict()
    assert s["loop"] == ("native" if native else "python")
    arm = s["arm"]
    assert s["ended"] == "done" and s["active_s"] == pytest.approx(2.0, abs=0.01)
    assert s["faults"] == [] and s["faults_other_joints"] == []
    # a 0.9 m/s reach in the measured 1 s (docs/arm.md has the long runs' figures)
    assert arm["rms_flange_m"] < 12e-3 and arm["max_flange_m"] < 25e-3
    assert arm["rms_flange_target_m"] < 12e-3
    assert arm["a1_estimate_rms_rad"] < 1e-3  # eq. 3 against the emulator's ground truth
    est, des = arm_columns(result.log)
    active = result.log.column("active") > 0.5
    moved = np.ptp(des[active], axis=0)
    assert np.all(moved[[0, 1, 3, 5]] > 0.05)  # A1, A2, A4, A6 all move
    assert math.isfinite(float(np.max(np.abs(est))))
    # the live gain schedule ran every commanding cycle on A1-A4, the wrist kept its design
    sched = s["schedule"]
    assert sched["mode"] == "live" and sched["held"] == 0
    assert sched["updates"] == pytest.approx(2000, abs=2)
    assert [sched["joints"][f"A{i}"]["schedule"] == "live" for i in range(1, 8)] == [
        True, True, True, True, False, False, False,
    ]  # fmt: skip
    jl = sched["jl_last"]
    assert all(sched["joints"][f"A{i + 1}"]["jl_min"] <= jl[i] for i in range(4))
    assert jl[0] != pytest.approx(sched["joints"]["A1"]["jl_start"], rel=1e-6)


def test_arm_schedule_mode_is_checked() -> None:
    settings = RunSettings(
        "fsf",
        TargetSettings(source="synthetic3d:1"),
        duration=1.0,
        link=LinkSettings(harness=EMULATED),
    )
    with pytest.raises(ParameterError, match=r"schedule: expected one of \['live', 'start'"):
        run_arm_session(settings, ArmTargetSettings(lockstep=True, schedule="sometimes"))


def test_pd_stiffness_holds_the_wrist_on_the_coupled_arm() -> None:
    """The PD with stiffness feedforward (eq. 12-13) on all seven joints: with the paper's A1
    gains on every joint A7 ran away (40 N m, 3 rad off its target within 1 s), the client
    withheld its replies to the implausible messages (A7 beyond 3.5 rad) and the lockstep run
    lasted until its wall-clock limit."""
    result = run_lockstep_arm("pd-stiffness", source="synthetic3d:0")
    s = result.as_dict()
    assert s["ended"] == "done" and s["active_s"] == pytest.approx(2.0, abs=0.01)
    assert s["emulator"]["lost_cycles"] == 0 and s["emulator"]["safety_stops"] == 0
    assert result.client_stats["implausible"] == 0
    active = result.log.column("active") > 0.5
    # A7's command stays near what model-based needs (4.6 N m peak over 10 s), far from 40 N m
    assert np.max(np.abs(result.log.column("tau_d_A7")[active])) < 10.0
    assert s["arm"]["rms_flange_m"] < 12e-3 and s["arm"]["max_flange_m"] < 25e-3
