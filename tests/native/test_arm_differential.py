"""The whole arm on the native core and on the Python reference: same commands, same logs.

The emulated arm is the coupled one (rigid body, its gravity in ``tau_J``) at the arm's start
pose; seven live targets move every joint. The Python :class:`ArmTrackingClient` gets the
core's own ``g(q)`` (``lbrtrack._core.arm_gravity``, the same links), so the loops can agree to
the bit; that ``g`` against pinocchio is checked separately.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from lbrtrack.fri.client import ClientConfig
from lbrtrack.live.arm import ARM_LOG_EXTRA
from lbrtrack.live.arm_session import ARM_START_POSE
from lbrtrack.live.client import build_controllers
from lbrtrack.live.desired import LiveTarget
from lbrtrack.model.rigid import ArmDynamics, Payload
from lbrtrack.model.robot import load_robot_model
from lbrtrack.simulation import ARM_PARAMS
from lbrtrack.targets.handoff import LatestTarget
from tests.native.conftest import requires_core
from tests.native.harness import ARM_CLOCK_OFFSET, arm_pair, script, stream_pair

pytestmark = requires_core


def _dynamics(mass: float = 0.0) -> ArmDynamics:
    return ArmDynamics(load_robot_model("iiwa14"), payload=Payload(mass, (0.0, 0.0, 0.06)))


def test_native_gravity_is_pinocchios():
    from lbrtrack import _core

    dyn = _dynamics(2.0)  # a 2 kg tool on link 7
    rows = dyn.link_rows().ravel().tolist()
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(50):
        q = rng.uniform(-2.5, 2.5, 7)
        g_ref = dyn.gravity(q)
        g = np.array(_core.arm_gravity(rows, dyn.gravity_constant, q.tolist()))
        worst = max(worst, float(np.max(np.abs(g - g_ref))))
    assert worst < 1e-11  # N m, on torques up to ~80 N m
    g0 = dyn.gravity(np.array(ARM_START_POSE))
    assert abs(g0[1]) > 40.0  # A2 carries the arm at the start pose


def _run_arm(controller: str, mass: float, schedule: bool = False, **options):
    pair = arm_pair(controller, mass, core_gravity=True, schedule=schedule, **options)
    client, native = pair.client, pair.native
    built = [(hash(c), copy.deepcopy(c)) for c in client.controllers]
    # a 250 Hz target per joint until cycle 640, then it stops
    cycles, py_cols = stream_pair(pair, script())
    replies = [a for _, _, a in cycles if a is not None]
    decoded = (pair.robot.dec.decode(a).joint_torque for a in replies)
    torques = [list(tau) for tau in decoded if tau is not None]
    assert client.anchors == native.anchors >= 3  # entry, gap, re-entry
    assert len(replies) > 800
    if schedule:
        live = client.live_schedule
        state = native.schedule_state()
        assert state["jl"] == live.jl  # the same inertias, to the bit
        assert state["updates"] == live.updates > 800 and state["held"] == live.held
        for i in range(7):
            s = client.states[i]  # the gains in force are run state
            assert state["gains"][i] == [s.Cp, s.Cd, s.Ct, s.Cu], i
        assert any(s.Cp != c.Cp for s, c in zip(client.states, client.controllers, strict=True))
        # the core's configs are as set: the schedule moved the gains in force, not the config
        for i, c in enumerate(client.controllers):
            cfg = native._s.controller_config(i)
            assert (cfg.Cp, cfg.Cd, cfg.Ct, cfg.Cu) == (c.Cp, c.Cd, c.Ct, c.Cu), i
            assert (cfg.Jl, cfg.gov_inv_cp) == (c.params.Jl, c.native_fields()["gov_inv_cp"]), i
    # the frozen descriptions the run was built from are as built, to the bit
    for c, (h, copied) in zip(client.controllers, built, strict=True):
        assert hash(c) == h and c == copied
    return client, native, py_cols, np.array(torques)


@pytest.mark.parametrize(("controller", "mass"), [("fsf", 0.0), ("model-based", 2.0)])
def test_arm_session_gives_the_same_commands_and_log(controller, mass):
    client, native, cols, torques = _run_arm(controller, mass)
    assert all(f == 0 for f in client.faults) and native.faults == client.faults
    active = cols["active"] > 0.5
    # every joint followed its own moving target: A2-A7's targets span the sine's range
    for i in range(2, 8):
        des = cols[f"theta_l_des_{i}"][active]
        assert np.ptp(des) > 0.1, i
    # the links' weight is not fought: the commands stay far below A2's 48 N m of gravity
    # (median 3.0-3.2 N m; the default design's transients reach 32-34 N m, the filter-aware
    # design's stayed below 30)
    assert np.median(np.abs(torques[:, 1])) < 8.0 and np.max(np.abs(torques[:, 1])) < 40.0
    assert native.link_estimates == pytest.approx(client.link_estimates, abs=0.0)
    assert cols["target"].max() == 6.0  # the publisher stopped: "publisher late" is logged
    assert tuple(native.log.names[-len(ARM_LOG_EXTRA) :]) == ARM_LOG_EXTRA


def test_native_arm_session_refuses_what_it_cannot_run():
    from lbrtrack.errors import ParameterError
    from lbrtrack.live.native_loop import NativeArmTrackingSession, NativeLatestTarget

    cfg = ClientConfig(robot_host="127.0.0.1", port=0, bind_host="127.0.0.1")
    controllers = build_controllers("fsf", ARM_PARAMS)
    native = [LiveTarget(NativeLatestTarget(math.nan), lambda: 0.0) for _ in range(7)]
    with pytest.raises(ParameterError, match="seven live targets"):
        NativeArmTrackingSession(cfg, native[:6], controllers=controllers)
    plain = [*native[:6], LiveTarget(LatestTarget(math.nan), lambda: 0.0)]
    with pytest.raises(ParameterError, match="NativeLatestTarget"):
        NativeArmTrackingSession(cfg, plain, controllers=controllers)
    with pytest.raises(ParameterError, match=r"gravity_rows: expected shape \(7, 28\)"):
        NativeArmTrackingSession(cfg, native, controllers=controllers, gravity_rows=np.zeros(7))


@pytest.mark.parametrize(("controller", "mass"), [("fsf", 0.0), ("model-based", 2.0)])
def test_live_gain_schedule_gives_the_same_commands_and_log(controller, mass):
    """The gains follow M(q) every cycle on both loops: identical replies and logs with the
    Python client given the core's M_ii (``_core.arm_mass_diagonal``)."""
    client, native, _, _ = _run_arm(controller, mass, schedule=True)
    live = client.live_schedule
    assert live.schedule.scheduled == (True, True, True, True, False, False, False)
    # the gains in use moved with the pose (the targets move every joint by 0.15 rad)
    assert 0.0 < live.jl[0] != live.schedule.start_jl[0]
    assert native.schedule.tables[0] is live.tables[0]


@pytest.mark.parametrize("ff", ["model", "model-following"])
def test_arm_with_a_model_feedforward_and_the_live_schedule_gives_the_same_commands(ff):
    """Seven joints with a model feedforward, gains and Jl scheduled on M(q) every cycle:
    identical replies and logs on both loops."""
    client, native, _cols, _ = _run_arm("fsf", 0.0, schedule=True, feedforward=ff)
    assert all(c.feedforward == ff for c in client.controllers)
    assert all(f == 0 for f in client.faults) and native.faults == client.faults
    assert native.link_estimates == pytest.approx(client.link_estimates, abs=0.0)


def test_native_mass_diagonal_is_pinocchios():
    from lbrtrack import _core

    dyn = _dynamics(2.0)
    rows = dyn.link_rows().ravel().tolist()
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(50):
        q = rng.uniform(-2.5, 2.5, 7)
        ref = np.diag(dyn.mass_matrix(q))
        got = np.array(_core.arm_mass_diagonal(rows, q.tolist(), [1] * 7))
        worst = max(worst, float(np.max(np.abs(got - ref) / ref)))
    assert worst < 1e-12  # relative
    only = _core.arm_mass_diagonal(rows, [0.0] * 7, [1, 0, 0, 0, 0, 0, 0])
    assert only[0] > 0.0 and only[1:] == [0.0] * 6


def test_live_gain_schedule_with_pinocchios_dynamics_agrees_to_the_last_bits():
    """As run_arm_session gives it (pinocchio's g and M_ii on the Python path): the commands
    of the two loops agree within 1e-9 N m on the same stream."""
    pair = arm_pair("fsf", 2.0, core_gravity=False, schedule=True)
    robot, loop, session = pair.robot, pair.loop, pair.session
    native = pair.native
    session.open()
    worst = 0.0
    compared = 0
    try:
        for k, step in enumerate(script()):
            if k % 4 == 0 and 20 < k < 640:
                pair.publish(session.state.t + ARM_CLOCK_OFFSET)
            d = robot.datagram(step)
            a = loop.exchange(session, d)
            b = native.process(d, k * 1_000_000)
            assert (a is None) == (b is None), k
            if a is not None:
                ta, tb = robot.dec.decode(a).joint_torque, robot.dec.decode(b).joint_torque
                if ta is not None:
                    worst = max(worst, max(abs(x - y) for x, y in zip(ta, tb, strict=True)))
                    compared += 1
            robot.apply(step, a)
    finally:
        session.close()
        loop.close()
    assert compared >= 800
    assert worst < 1e-9  # N m
    print(f"largest torque difference with pinocchio's g and M_ii: {worst:.2e} N m")


def _sine_with_acceleration(scale: float):
    """Every joint's 250 Hz segment of a 0.15 rad sine with its acceleration and jerk times
    ``scale`` (the arm conditioner publishes ``(t, q, v, a, 0)``; jerk too, to check both)."""

    def extra(k: int, now: float, pair) -> None:  # type: ignore[no-untyped-def]
        if k % 4 or not 20 < k < 640:
            return
        t = now - ARM_CLOCK_OFFSET
        for i in range(7):
            w = 1.0 + 0.3 * i
            s, c = math.sin(w * t), math.cos(w * t)
            seg = (now - 0.002, ARM_START_POSE[i] + 0.15 * s, 0.15 * w * c,
                   -scale * 0.15 * w * w * s, -scale * 0.15 * w**3 * c, "ok")  # fmt: skip
            pair.latest_py[i].publish(seg)
            pair.latest_nat[i].publish(seg)

    return extra


@pytest.mark.parametrize("controller", ["pd-stiffness", "model-based"])
def test_segment_acceleration_and_jerk_reach_both_loops_alike(controller):
    """Segments with acceleration and jerk: the two loops' replies and logs agree to the bit
    (in stream_pair), and the acceleration changes the commands (it is used)."""
    torques = []
    for scale in (1.0, 0.0):
        pair = arm_pair(controller, 2.0, core_gravity=True)
        cycles, _ = stream_pair(pair, script(), stop=20, extra=_sine_with_acceleration(scale))
        assert all(f == 0 for f in pair.client.faults) and pair.native.faults == pair.client.faults
        decoded = (pair.robot.dec.decode(a).joint_torque for _, _, a in cycles if a is not None)
        torques.append(np.array([list(tau) for tau in decoded if tau is not None]))
    n = min(len(torques[0]), len(torques[1]))
    assert np.max(np.abs(torques[0][:n] - torques[1][:n])) > 0.05  # N m
