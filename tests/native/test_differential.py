"""The native core and the Python reference: same decisions, same commands, same logs."""

from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.control.runtime import A1_LIMITS, ControllerSettings, JointLimits, make_controller
from lbrtrack.control.runtime.friction import LinkFriction
from lbrtrack.control.runtime.reference import Reference
from lbrtrack.fri.client import FriSession
from lbrtrack.fri.protocol import (
    CommandData,
    FriDecodeError,
    MonitoringDecoder,
    encode_command,
)
from lbrtrack.fri.schema import FriVersion
from lbrtrack.live.client import PositionClient, TrackingClient, build_controllers
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget
from lbrtrack.model.params import PAPER_A1
from lbrtrack.model.ripple import RippleModel
from lbrtrack.simulation import ARM_PARAMS
from lbrtrack.targets.handoff import LatestTarget
from lbrtrack.testing.fuzz import _random_datagram, mutate, seed_datagrams
from lbrtrack.trajectories import MinimumJerk, SampledTrajectory, Sinusoid
from tests.native.conftest import requires_core
from tests.native.harness import LoopbackRobot, ScriptedRobot, loopback_config, same_logs, script

pytestmark = requires_core

VERSIONS = list(FriVersion)


def _core():
    from lbrtrack import _core

    return _core


def _py_decode(dec, datagram):
    try:
        return "ok", dataclasses.asdict(dec.decode(datagram))
    except FriDecodeError as exc:
        return exc.reason, None


def _same_fields(py: dict, native: dict) -> list[str]:
    return [k for k in native if py[k] != native[k]]


@pytest.mark.parametrize("index", range(4), ids=[v.value for v in VERSIONS])
def test_fuzzed_monitoring_datagrams_get_the_same_verdict_and_fields(index):
    version = VERSIONS[index]
    rng = random.Random(100 + index)
    mons, cmds = seed_datagrams(version)
    dec = MonitoringDecoder(version)
    core = _core()
    verdicts = set()
    for _ in range(4000):
        if rng.random() < 0.1:
            d = _random_datagram(rng, version.framed)
        else:
            d = mutate(rng, rng.choice(mons), mons + cmds, version.framed)
        reason, fields = _py_decode(dec, d)
        n_reason, n_fields = core.decode_monitoring(d, index)
        assert n_reason == reason, d.hex()
        verdicts.add(reason)
        if fields is not None:
            assert _same_fields(fields, n_fields) == [], d.hex()
    # the fuzz reached the parser's deep checks, not only the framing
    assert {"ok", "parse", "required", "joint_count", "non_finite"} <= verdicts


def test_nesting_depth_limit_is_the_reference_decoders():
    version = FriVersion.V1_14
    base = seed_datagrams(version)[0][0]
    dec = MonitoringDecoder(version)
    for k in (99, 100, 101):
        d = base + bytes([0xA3, 0x01]) * k + bytes([0xA4, 0x01]) * k  # unknown groups
        assert _core().decode_monitoring(d, 1)[0] == _py_decode(dec, d)[0]
    assert _core().decode_monitoring(base + b"\xa3\x01" * 100 + b"\xa4\x01" * 100, 1)[0] == "ok"
    assert _core().decode_monitoring(base + b"\xa3\x01" * 101 + b"\xa4\x01" * 101, 1)[0] == "parse"


@pytest.mark.parametrize("index", range(4), ids=[v.value for v in VERSIONS])
def test_commands_are_encoded_byte_for_byte(index):
    version = VERSIONS[index]
    core = _core()
    rng = random.Random(index)
    for seq in (0, 1, 127, 128, 300, 2**31, 2**32 - 1):
        q = [rng.uniform(-3, 3) for _ in range(7)]
        tau = [rng.uniform(-300, 300) for _ in range(7)]
        for jp, jt, w in (
            (q, tau, None),
            (q, None, None),
            (None, None, None),
            (q, None, [1.0] * 6),
        ):
            ref = encode_command(
                CommandData(
                    sequence_counter=seq,
                    reflected_sequence_counter=seq ^ 5,
                    joint_position=jp,
                    joint_torque=jt,
                    wrench=w,
                ),
                version,
            )
            assert core.encode_command(seq, seq ^ 5, jp, jt, w, index) == ref
    assert core.encode_command(1, 1, [math.nan] * 7, None, None, index) is None


_RIPPLE = RippleModel(
    period=2.0 * math.pi / 320.0,
    harmonics=(1, 2, 3),
    amplitude=(1.8, 0.3, 0.1),
    phase=(0.4, -1.0, 2.0),
)


def _controller(name):
    if name.endswith(("-feedforward", "-spatial")):
        base, mode = name.rsplit("-", 1)
        return make_controller(
            base,
            PAPER_A1,
            ControllerSettings(ripple=_RIPPLE, ripple_compensation=mode, ripple_delay=1),
        )
    if name == "model-based-friction":
        fr = LinkFriction(coulomb=3.0, static=4.0, stribeck_velocity=0.05, viscous=18.0)
        return make_controller(
            "model-based", PAPER_A1, ControllerSettings(friction=fr, measurement_delay=2)
        )
    if "+" in name:  # a law with a feedforward choice (lbrtrack.control.runtime.feedforward)
        base, ff = name.split("+")
        fr = LinkFriction(coulomb=3.0, static=4.0, stribeck_velocity=0.05, viscous=18.0)
        return make_controller(
            base, PAPER_A1, ControllerSettings(feedforward=ff, friction=fr, measurement_delay=1)
        )
    return make_controller(name, PAPER_A1)


@pytest.mark.parametrize(
    "name",
    [
        "pd",
        "pd-stiffness",
        "fsf",
        "fsf-aggressive",
        "model-based",
        "model-based-friction",
        "pd-feedforward",
        "fsf-feedforward",
        "model-based-feedforward",
        "fsf-spatial",
        "fsf-aggressive-spatial",
        *(
            f"{law}+{ff}"
            for law in ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based")
            for ff in ("none", "inertial", "model", "model-following")
        ),
    ],
)
def test_controller_step_equals_the_python_law(name):
    from lbrtrack.native.build import controller_config

    ctrl = _controller(name)
    native = _core().Controller(controller_config(ctrl))
    state = ctrl.new_state()
    rng = random.Random(5)
    ref = Reference()
    traj = Sinusoid(0.5, 1.3)
    q = tau = 0.0
    worst = 0.0
    for k in range(3000):
        t = k * 1e-3
        traj.sample(t, ref)
        if k == 1500:
            ref.pos = math.nan  # a corrupt reference latches the hold on both
        if k == 2000:
            q = math.inf  # a corrupt measurement
        a = ctrl.step(state, t, q, tau, ref)
        b = native.step(t, q, tau, ref.pos, ref.vel, ref.acc, ref.jerk, ref.snap)
        worst = max(worst, abs(a - b) / max(1.0, abs(a)))
        assert native.fault == state.fault
        q = (0.0 if not math.isfinite(q) else q) + 0.001 * (a - 20.0 * q) + rng.gauss(0, 1e-4)
        tau = 0.9 * tau + 0.1 * a + rng.gauss(0, 0.05)
    assert worst <= 1e-12
    if "+" in name:  # the feedforwards: bit for bit, their limit counter too
        assert worst == 0.0
        assert native.tau_ff == state.tau_ff
        assert native.ff_limited == state.ff_limited
        assert native.ff_x == state.ff_x
    assert state.fault  # the fault path was exercised
    if ctrl.ripple_compensation == "feedforward":
        assert native.ripple_ff == state.ripple_ff
    if ctrl.ripple_compensation == "spatial":
        assert any(state.notch)  # the notch adapted


def _native_session(cfg, desired, **kw):
    from lbrtrack.live.native_loop import NativeTrackingSession

    return NativeTrackingSession(cfg, desired, connect_robot=False, **kw)


def _run_both(version, mode, make_desired, *, controllers=None, publish=None, clock=False):
    robot = ScriptedRobot(version, mode)
    loop = LoopbackRobot()
    cfg = loopback_config(loop, mode, version)
    params7 = (PAPER_A1, *ARM_PARAMS[1:])
    session = FriSession(cfg)
    kw = {}
    if clock:
        kw["clock"] = lambda: session.state.t + 100.0
    py_desired, nat_desired = make_desired(kw.get("clock"))
    if mode == "torque":
        client = TrackingClient(controllers, py_desired, **kw)
        native = _native_session(
            cfg,
            nat_desired,
            controllers=controllers,
            robot_clock_offset=100.0 if clock else None,
        )
    else:
        client = PositionClient(params7, py_desired, **kw)
        native = _native_session(
            cfg, nat_desired, params=params7, robot_clock_offset=100.0 if clock else None
        )
    session.client = client
    session.open()
    replies = 0
    try:
        for k, step in enumerate(script()):
            if publish is not None:
                publish(k, session.state.t + 100.0, py_desired, native)
            d = robot.datagram(step)
            a = loop.exchange(session, d)
            b = native.process(d, k * 1_000_000)
            assert a == b, f"cycle {k}: replies differ"
            replies += a is not None
            robot.apply(step, a)
    finally:
        session.close()
        loop.close()
    assert replies > 800
    py_cols = same_logs(client, native, skip=() if clock else ("t_local",))
    py_stats = session.stats.summary()
    nat_stats = native.stats.summary()
    for key in ("accepted", "missed", "resyncs", "skipped_stale", "quality_seen", "state_seen"):
        assert nat_stats[key] == py_stats[key], key
    assert client.errors == 0
    return client, native, py_cols


@pytest.mark.parametrize("name", ["pd", "fsf", "model-based"])
def test_tracking_session_gives_the_same_commands_and_log(name):
    controllers = build_controllers(name, (PAPER_A1, *ARM_PARAMS[1:]))
    traj = MinimumJerk(0.0, 0.4, 0.6, start=0.1)
    table = SampledTrajectory.from_trajectory(traj, 1e-3, 2.0)

    def desired(clock):
        return AnchoredTrajectory(table), AnchoredTrajectory(table)

    client, native, cols = _run_both("1.15", "torque", desired, controllers=controllers)
    assert client.anchors == native.anchors >= 3  # entry, gap, re-entry
    assert np.ptp(cols["theta_l_des"]) > 0.2  # it moved


@pytest.mark.parametrize("name", ["pd", "fsf", "model-based"])
def test_saturated_session_gives_the_same_commands_log_and_watchdog(name):
    """A1's law is clamped at 5 N m on a move that needs 40 and slews faster than the guard
    lets through (its own 10 N m/ms, the guard's 2 N m/ms): both loops absorb the same sent
    torques into the governed offset (``sent`` after the guard) and count the same saturated
    cycles and watchdog trip."""
    controllers = list(build_controllers(name, (PAPER_A1, *ARM_PARAMS[1:])))
    controllers[0] = make_controller(
        name, PAPER_A1, ControllerSettings(limits=replace(A1_LIMITS, torque=5.0))
    )
    traj = MinimumJerk(0.0, 0.3, 0.5, start=0.05)
    table = SampledTrajectory.from_trajectory(traj, 1e-3, 2.0)

    def desired(clock):
        return AnchoredTrajectory(table), AnchoredTrajectory(table)

    client, native, _ = _run_both("1.15", "torque", desired, controllers=controllers)
    py = client.watchdog_summary()
    assert native.watchdog_summary() == py
    assert py["saturated_cycles"] > 20 and py["reason"] == "saturation"
    assert max(abs(s.gov_pos) for s in client.states) > 0.0  # the offset was in use


def test_controller_sent_and_offset_equal_the_python_law():
    """The core's step and ``sent`` against the Python law through saturation: same commands,
    same governed offset, to the bit."""
    from lbrtrack.native.build import controller_config

    ctrl = make_controller("fsf", PAPER_A1)
    native = _core().Controller(controller_config(ctrl))
    state = ctrl.new_state()
    rng = random.Random(7)
    ref = Reference()
    q = tau = 0.0
    limited = 0
    for k in range(3000):
        t = k * 1e-3
        ref.set(0.3 if 200 <= k < 1200 else 0.0)  # steps far beyond the slew
        a = ctrl.step(state, t, q, tau, ref)
        b = native.step(t, q, tau, ref.pos, ref.vel, ref.acc, ref.jerk, ref.snap)
        assert a == b and native.saturated == state.saturated, k
        if k % 7 == 0:  # a guard that lets less through now and then
            sent = 0.5 * a
            ctrl.sent(state, sent)
            native.sent(sent)
            a = sent
        assert native.gov_pos == state.gov_pos and native.tau_d == state.tau_d, k
        limited += state.saturated
        q += 0.001 * (a - 20.0 * q) + rng.gauss(0, 1e-5)
        tau = 0.9 * tau + 0.1 * a
    assert limited > 100


@pytest.mark.parametrize("mode", ["feedforward", "spatial"])
def test_ripple_compensated_session_gives_the_same_commands_and_log(mode):
    controllers = build_controllers(
        "fsf", (PAPER_A1, *ARM_PARAMS[1:]), ripple=_RIPPLE, ripple_compensation=mode
    )
    traj = MinimumJerk(0.0, 0.4, 0.6, start=0.1)
    table = SampledTrajectory.from_trajectory(traj, 1e-3, 2.0)

    def desired(clock):
        return AnchoredTrajectory(table), AnchoredTrajectory(table)

    plain = build_controllers("fsf", (PAPER_A1, *ARM_PARAMS[1:]))
    _, _, cols = _run_both("1.15", "torque", desired, controllers=controllers)
    _, _, ref = _run_both("1.15", "torque", desired, controllers=plain)
    assert np.ptp(cols["theta_l_des"]) > 0.2
    # the compensation acted (the commands differ from the uncompensated run's)
    assert np.max(np.abs(cols["tau_d"] - ref["tau_d"])) > 1e-3


def test_position_mode_session_gives_the_same_commands_and_log():
    table = SampledTrajectory.from_trajectory(Sinusoid(0.2, 0.8), 1e-3, 2.0)

    def desired(clock):
        return AnchoredTrajectory(table), AnchoredTrajectory(table)

    client, native, _ = _run_both("2.7", "position", desired)
    assert client.anchors == native.anchors >= 2


def test_live_target_session_gives_the_same_commands_and_log():
    from lbrtrack.live.native_loop import NativeLatestTarget

    controllers = build_controllers("fsf", (PAPER_A1, *ARM_PARAMS[1:]))
    latest_py = LatestTarget(math.nan)
    latest_nat = NativeLatestTarget(math.nan)

    def desired(clock):
        return LiveTarget(latest_py, clock), LiveTarget(latest_nat, clock)

    def publish(k, now, py_desired, native):
        if k % 8 == 0 and 20 < k < 700:  # a 125 Hz target, then the publisher stops
            seg = (now - 0.002, 0.1 * math.sin(now), 0.1 * math.cos(now), 0.0, 0.0, "ok")
            latest_py.publish(seg)
            latest_nat.publish(seg)

    _client, _native, cols = _run_both(
        "1.14", "torque", desired, controllers=controllers, publish=publish, clock=True
    )
    codes = set(cols["target"].tolist())
    assert {0.0, 6.0} <= codes  # followed, then "publisher late" once it stopped
    # the target was first published while commanding (held at the anchor until then): it is
    # joined by the blend, no step in the desired velocity (it moves at 0.086 rad/s)
    active = cols["active"] > 0
    omega = cols["omega_l_des"][active][:390]  # up to the script's first gap
    assert np.max(np.abs(omega)) > 0.01  # joining (gently: 0.5 rad/s^2 at most)
    assert np.max(np.abs(np.diff(omega))) < 1e-3  # before: a 0.086 rad/s step


def test_a_forged_reported_torque_never_anchors_on_the_report():
    """A monitoring message claiming 1e6 N m applied before anything was sent: the anchor is
    zero (nothing of the client's is applied), so the first command is one slew step (2 N m),
    not the limit."""
    from lbrtrack.fri.guard import CommandGuard, GuardLimits

    guard = CommandGuard(GuardLimits())
    guard.anchor_torque([1e6, -1e6, 0.0, 0.0, 0.0, 0.0, 0.0])
    tau = [1e6, -1e6, 0.0, 0.0, 0.0, 0.0, 0.0]
    guard.torque(tau, 1e-3)
    assert tau[0] == 2.0 and tau[1] == -2.0


def _excitation_pair(loop_settings: dict) -> None:
    """A chirp over ``WeakPositionLoop(**loop_settings)`` through both paths: the same replies
    every cycle and the same last run recorded."""
    from lbrtrack.fri.client import ControllerClient
    from lbrtrack.identification.excitation import (
        ExcitationController,
        SafetyBounds,
        WeakPositionLoop,
    )
    from lbrtrack.live.native_loop import NativeExcitationSession

    t = np.arange(600) * 1e-3
    chirp = 8.0 * np.sin(2 * np.pi * (1.0 + 20.0 * t) * t)
    make = lambda: ExcitationController(  # noqa: E731
        chirp, bounds=SafetyBounds(max_position=0.6), loop=WeakPositionLoop(**loop_settings)
    )
    robot = ScriptedRobot("2.5", "torque")
    loop = LoopbackRobot()
    cfg = loopback_config(loop, "torque", "2.5")
    py = make()
    session = FriSession(cfg, ControllerClient(py)).open()
    native = NativeExcitationSession(cfg, make())
    try:
        for k, step in enumerate(script()):
            d = robot.datagram(step)
            a = loop.exchange(session, d)
            b = native.process(d, k * 1_000_000)
            assert a == b, f"cycle {k}: replies differ"
            robot.apply(step, a)
    finally:
        session.close()
        loop.close()
    native.drain()
    ref = py.result()
    got = native.result()
    assert got.completed == ref.completed and got.reason == ref.reason
    assert len(ref.columns["t"]) > 200
    for name, values in ref.columns.items():
        np.testing.assert_array_equal(got.columns[name], values, err_msg=name)


def test_excitation_session_gives_the_same_commands_and_recording():
    """A chirp with the weak position loop: same replies, and the same last run recorded
    (the gap and the drop-out of the script restart the experiment on both paths)."""
    _excitation_pair({"Kp": 10.0, "Kd": 1.0})


def test_bias_velocity_carrier_gives_the_same_commands_and_recording():
    """A chirp over the weak loop's bias-velocity carrier (several reversals in the run):
    same replies and recording on both paths."""
    _excitation_pair(
        {"Kp": 10.0, "Kd": 1.0, "bias_velocity": 0.5, "bias_range": 0.02, "bias_gain": 40.0}
    )


@pytest.mark.parametrize("law", ["pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based"])
@pytest.mark.parametrize("ff", ["model", "model-following"])
def test_feedforward_on_a_square_wave_equals_the_python_law_bit_for_bit(law, ff):
    """Every law with each model feedforward on the Sec. V square wave (corners the rate limit
    cuts, friction reversals), a noisy joint, then a NaN reference: same tau_d, tau_ff, limit
    counter and internal joint on both paths, to the last bit."""
    from lbrtrack.native.build import controller_config
    from lbrtrack.trajectories import AccelSquareWave

    fr = LinkFriction(coulomb=2.0, static=3.0, stribeck_velocity=0.05, viscous=15.0)
    lim = JointLimits(torque=60.0, torque_rate=600.0)
    ctrl = make_controller(
        law,
        PAPER_A1,
        ControllerSettings(feedforward=ff, friction=fr, measurement_delay=1, limits=lim),
    )
    native = _core().Controller(controller_config(ctrl))
    state = ctrl.new_state()
    rng = random.Random(11)
    ref = Reference()
    traj = AccelSquareWave(1.2, 0.5, start=0.1)
    q = tau = 0.0
    for k in range(2600):
        t = k * 1e-3
        traj.sample(t, ref)
        if k == 2400:
            ref.vel = math.nan  # a corrupt reference latches the hold on both
        a = ctrl.step(state, t, q, tau, ref)
        b = native.step(t, q, tau, ref.pos, ref.vel, ref.acc, ref.jerk, ref.snap)
        assert a == b, k
        assert native.tau_ff == state.tau_ff, k
        assert native.fault == state.fault, k
        q += 0.001 * (a - 20.0 * q) + rng.gauss(0, 1e-5) + 0.0006 * ref.vel
        tau = 0.9 * tau + 0.1 * a + rng.gauss(0, 0.05)
    assert native.ff_limited == state.ff_limited
    assert native.ff_x == state.ff_x
    assert state.fault & 1  # the NaN latched the hold
    if ff == "model-following":
        assert state.ff_limited > 0  # the corners needed more than 600 N m/s: cut


@pytest.mark.parametrize("ff", ["model", "model-following"])
@pytest.mark.parametrize("name", ["pd", "fsf-aggressive"])
def test_feedforward_session_gives_the_same_commands_and_log(name, ff):
    """The seven joints with a model feedforward through the session loop (entry, gap,
    re-entry: each re-anchoring resets and re-primes the internal joint) on both paths."""
    params7 = (PAPER_A1, *ARM_PARAMS[1:])
    controllers = build_controllers(name, params7, feedforward=ff, measurement_delay=1)
    traj = MinimumJerk(0.0, 0.4, 0.6, start=0.1)
    table = SampledTrajectory.from_trajectory(traj, 1e-3, 2.0)

    def desired(clock):
        return AnchoredTrajectory(table), AnchoredTrajectory(table)

    client, native, cols = _run_both("1.15", "torque", desired, controllers=controllers)
    _, _, law = _run_both("1.15", "torque", desired, controllers=build_controllers(name, params7))
    assert client.anchors == native.anchors >= 3
    assert np.ptp(cols["theta_l_des"]) > 0.2
    # the feedforward acted (the commands differ from the law's own)
    assert np.max(np.abs(cols["tau_d"] - law["tau_d"])) > 1e-2


def test_a_join_starts_from_the_arm_at_rest_on_both_loops():
    """A live target that accelerates (0.1 sin 5t: up to 2.5 rad/s^2) when commanding starts:
    the monitoring cycles before it are a one-period "gap" for the rate filters, but the arm
    held there is at rest, so the join follower starts at zero acceleration on both loops
    (before: at the target's, which swung the join below a hand that stopped)."""
    from lbrtrack.live.native_loop import NativeLatestTarget

    controllers = build_controllers("fsf", (PAPER_A1, *ARM_PARAMS[1:]))
    latest_py = LatestTarget(math.nan)
    latest_nat = NativeLatestTarget(math.nan)

    def desired(clock):
        return LiveTarget(latest_py, clock), LiveTarget(latest_nat, clock)

    def publish(k, now, py_desired, native):
        if k % 4 == 0 and k < 700:  # a 250 Hz target from before commanding starts
            w = 5.0
            s, c = math.sin(w * now), math.cos(w * now)
            seg = (now, 0.1 * s, 0.1 * w * c, -0.1 * w * w * s, -0.1 * w**3 * c, "ok")
            latest_py.publish(seg)
            latest_nat.publish(seg)

    _client, _native, cols = _run_both(
        "1.15", "torque", desired, controllers=controllers, publish=publish, clock=True
    )
    active = np.flatnonzero(cols["active"] > 0)
    k0 = active[0]
    t0 = cols["t"][k0] + 100.0
    assert abs(0.1 * 5.0 * 5.0 * math.sin(5.0 * t0)) > 0.5  # the target accelerates there
    omega = cols["omega_l_des"][k0 : k0 + 5]
    # from rest: the first cycle's velocity change is the jerk-limited start's, at most
    # J dt^2 / 2 with J = JOIN_JERK + the target's 12.5 rad/s^3 (16 urad/s), not the target's
    # acceleration times the period (> 500 urad/s)
    from lbrtrack.live.desired import JOIN_JERK

    assert abs(omega[1] - omega[0]) <= 0.5 * (JOIN_JERK + 12.5) * 1e-6 * (1.0 + 1e-9)
