"""The FRI client session against a fake robot on 127.0.0.1."""

from __future__ import annotations

import math
import os
import signal
import socket
import threading
from collections.abc import Callable, Iterator, Sequence

import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.fri.client import (
    ClientConfig,
    ControllerClient,
    FriSession,
    LBRClient,
    RobotCommand,
    RobotState,
)
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.fri.protocol import encode_monitoring
from lbrtrack.fri.rt import RealtimeOptions
from lbrtrack.fri.schema import ClientCommandMode, SessionState

from .fake_robot import Q0, FakeRobot

TORQUE = ClientCommandMode.TORQUE
POSITION = ClientCommandMode.POSITION


class RecordingController:
    """Commands ``value`` N m on every joint; records resets and the inputs it saw."""

    def __init__(self, value: float = 1.0) -> None:
        self.value = value
        self.resets: list[tuple[float, list[float], list[float]]] = []
        self.steps: list[tuple[float, list[float], list[float]]] = []

    def reset(self, t: float, theta_m: Sequence[float], tau_J: Sequence[float]) -> None:
        self.resets.append((t, list(theta_m), list(tau_J)))

    def step(
        self, t: float, theta_m: Sequence[float], tau_J: Sequence[float], tau_d: list[float]
    ) -> None:
        self.steps.append((t, list(theta_m), list(tau_J)))
        for i in range(7):
            tau_d[i] = self.value


def make(
    version: str = "2.5", client: LBRClient | None = None, **config: object
) -> tuple[FriSession, FakeRobot]:
    robot = FakeRobot(version)
    cfg = ClientConfig(
        robot_host="127.0.0.1",
        port=0,
        robot_port=robot.address[1],
        bind_host="127.0.0.1",
        version=version,
        **config,
    )
    session = FriSession(cfg, client).open()
    robot.client = session.local_address
    return session, robot


@pytest.fixture
def pair_factory() -> Iterator:
    made: list[tuple[FriSession, FakeRobot]] = []

    def factory(*args: object, **kwargs: object) -> tuple[FriSession, FakeRobot]:
        pair = make(*args, **kwargs)
        made.append(pair)
        return pair

    yield factory
    for session, robot in made:
        session.close()
        robot.close()


def cycle(session: FriSession, robot: FakeRobot, **changes: object):
    robot.send(**changes)
    assert session.step(1.0)
    return robot.receive()


def test_monitoring_replies_2x_header_only_1x_echo(pair_factory) -> None:
    session, robot = pair_factory("2.7")
    cmd = cycle(session, robot)
    assert (cmd.sequence_counter, cmd.reflected_sequence_counter) == (0, 0)
    assert cmd.joint_position is None and cmd.joint_torque is None
    session1, robot1 = pair_factory("1.15")
    cmd = cycle(session1, robot1)
    assert cmd.joint_position == Q0 and cmd.joint_torque is None


def test_idle_is_not_answered(pair_factory) -> None:
    session, robot = pair_factory("2.5")
    robot.send(session_state=SessionState.IDLE)
    assert session.step(1.0)
    assert robot.receive(timeout=0.05) is None
    assert session.stats.sent == 0 and session.stats.accepted == 1


@pytest.mark.parametrize("version", ["1.11", "1.15", "2.5", "2.7"])
def test_torque_mode_carries_position_and_torque_waiting_included(pair_factory, version) -> None:
    controller = RecordingController(value=0.5)
    session, robot = pair_factory(version, ControllerClient(controller))
    cycle(session, robot)
    robot.commanding(SessionState.COMMANDING_WAIT, TORQUE)
    waiting = cycle(session, robot)
    assert waiting.joint_position == Q0
    assert waiting.joint_torque == [0.0] * 7
    assert controller.resets and controller.resets[-1][1] == Q0
    robot.data.session_state = SessionState.COMMANDING_ACTIVE
    active = [cycle(session, robot) for _ in range(3)]
    assert [c.joint_torque for c in active] == [[0.5] * 7] * 3
    assert all(c.joint_position == Q0 for c in active)
    # counters: ours rise by one per command sent, theirs are reflected
    assert [c.sequence_counter for c in active] == [2, 3, 4]
    assert [c.reflected_sequence_counter for c in active] == [2, 3, 4]
    # robot time advances one send period per message
    assert [round(s[0], 9) for s in controller.steps] == [0.003, 0.004, 0.005]


def test_receive_multiplier_answers_every_nth(pair_factory) -> None:
    class Counting(LBRClient):
        calls = 0

        def command(self, state: RobotState, command: RobotCommand) -> None:
            Counting.calls += 1

    session, robot = pair_factory("2.5", Counting())
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    robot.data.receive_multiplier = 3
    answers = []
    for _ in range(7):
        robot.send()
        assert session.step(1.0)
        answers.append(robot.receive(timeout=0.02))
    got = [a is not None for a in answers]
    assert got == [True, False, False, True, False, False, True]
    assert Counting.calls == 7
    assert [a.reflected_sequence_counter for a in answers if a] == [0, 3, 6]
    assert [a.sequence_counter for a in answers if a] == [0, 1, 2]


def test_rate_limit_per_reply_with_receive_multiplier(pair_factory) -> None:
    limits = GuardLimits(max_torque=100.0, max_torque_rate=2000.0)
    session, robot = pair_factory("2.5", ControllerClient(RecordingController(50.0)), guard=limits)
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    robot.data.receive_multiplier = 2
    torques = []
    for _ in range(8):
        robot.send()
        assert session.step(1.0)
        reply = robot.receive(timeout=0.02)
        if reply is not None:
            torques.append(reply.joint_torque[0])
    # a command every 2 ms: 2000 N m/s allows 4 N m per command
    assert torques == pytest.approx([4.0, 8.0, 12.0, 16.0])


def test_foreign_and_bad_datagrams_are_ignored_and_counted(pair_factory) -> None:
    session, robot = pair_factory("2.5")
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(("127.0.0.1", 0))
    try:
        intruder.sendto(encode_monitoring(robot.data, "2.5"), session.local_address)
        assert not session.step(0.5) or session.stats.accepted == 0
        robot.sock.sendto(b"\x0a\x02\xff\xff", session.local_address)
        session.step(0.5)
        assert robot.receive(timeout=0.05) is None
        assert session.stats.foreign == 1
        assert session.stats.rejected["parse"] == 1
        assert session.stats.accepted == 0
        assert cycle(session, robot) is not None
    finally:
        intruder.close()


def test_guard_clamps_rate_limits_and_never_sends_nan(pair_factory) -> None:
    limits = GuardLimits(max_torque=10.0, max_torque_rate=2000.0, max_position_offset=0.1)
    controller = RecordingController(value=1000.0)
    session, robot = pair_factory("2.7", ControllerClient(controller), guard=limits)
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    torques = [cycle(session, robot).joint_torque[0] for _ in range(7)]
    # 2000 N m/s at 1 ms: 2 N m per cycle from 0, then the 10 N m clamp
    assert torques == pytest.approx([2.0, 4.0, 6.0, 8.0, 10.0, 10.0, 10.0])
    controller.value = math.nan
    after_nan = [cycle(session, robot).joint_torque for _ in range(6)]
    assert all(math.isfinite(x) for tau in after_nan for x in tau)
    assert [tau[0] for tau in after_nan] == pytest.approx([8.0, 6.0, 4.0, 2.0, 0.0, 0.0])
    assert session.guard.non_finite == 6 * 7
    assert session.guard.torque_clamped > 0 and session.guard.rate_limited > 0


def test_position_offset_guard_and_dither(pair_factory) -> None:
    class FarAway(LBRClient):
        def command(self, state: RobotState, command: RobotCommand) -> None:
            command.joint_position[0] += 5.0

    session, robot = pair_factory("2.5", FarAway(), dither_rad=0.05, dither_hz=1.0)
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    q = [cycle(session, robot).joint_position for _ in range(300)]
    assert max(row[0] - Q0[0] for row in q) == pytest.approx(0.1)
    # the dither on the other joints: 0.05 rad sin(2 pi t), t = 1..300 ms
    assert max(row[1] - Q0[1] for row in q) == pytest.approx(0.05, abs=1e-4)
    assert q[-1][1] - Q0[1] == pytest.approx(0.05 * math.sin(2 * math.pi * 0.3))


def test_gap_resyncs_from_measured_state_without_jump(pair_factory) -> None:
    controller = RecordingController(value=10.0)
    limits = GuardLimits(max_torque_rate=1000.0)
    session, robot = pair_factory("1.15", ControllerClient(controller), guard=limits)
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    before = [cycle(session, robot).joint_torque[0] for _ in range(5)]
    assert before == pytest.approx([1.0, 2.0, 3.0, 4.0, 5.0])
    resets = len(controller.resets)
    # 20 messages lost; meanwhile the arm moved and the robot applies 0.5 N m
    moved = [x + 0.01 for x in Q0]
    robot.data.measured_joint_position = moved
    robot.data.commanded_torque = [0.5] * 7
    cmd = cycle(session, robot, skip=20)
    assert len(controller.resets) == resets + 1
    assert controller.resets[-1][1] == moved
    assert cmd.joint_torque[0] == pytest.approx(1.5)  # anchored at 0.5, +1 N m per ms
    assert cmd.joint_position == moved
    assert session.stats.missed == 20 and session.stats.resyncs == 2
    # a small gap (max_missed = 2) keeps going without resync
    cmd = cycle(session, robot, skip=2)
    assert len(controller.resets) == resets + 1
    assert cmd.joint_torque[0] == pytest.approx(2.5)


def test_robot_restart_resets_counters_and_resyncs(pair_factory) -> None:
    controller = RecordingController()
    session, robot = pair_factory("2.7", ControllerClient(controller))
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    for _ in range(50):
        cycle(session, robot)
    resets = len(controller.resets)
    robot.seq = 0  # the emulator restarts its counter
    # a counter that runs backwards is not trusted on one message (it could be forged) ...
    assert cycle(session, robot) is None
    assert session.stats.implausible == 1 and len(controller.resets) == resets
    # ... the next one confirms the restart: answered, and the session resyncs
    cmd = cycle(session, robot)
    assert cmd is not None and cmd.reflected_sequence_counter == 1
    assert len(controller.resets) == resets + 1


def test_duplicates_reordered_and_backlog_are_not_answered_twice(pair_factory) -> None:
    session, robot = pair_factory("2.5")
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    for _ in range(5):
        cycle(session, robot)
    # a duplicate and an old reordered datagram
    robot.seq -= 1
    robot.send()
    assert session.step(0.5)
    assert robot.receive(timeout=0.05) is None
    robot.seq -= 3
    robot.send()
    assert session.step(0.5)
    assert robot.receive(timeout=0.05) is None
    robot.seq += 2
    assert session.stats.skipped_stale == 2
    # three queued messages: only the newest is answered
    for _ in range(3):
        robot.send()
    assert session.step(1.0)
    cmd = robot.receive()
    assert cmd.reflected_sequence_counter == robot.seq - 1
    assert robot.receive(timeout=0.05) is None
    assert session.stats.skipped_stale == 4


def test_position_mode_hold_and_step_limit(pair_factory) -> None:
    class Jump(LBRClient):
        def command(self, state: RobotState, command: RobotCommand) -> None:
            command.joint_position[2] = state.ipo_joint_position[2] + 1.0

    session, robot = pair_factory("2.5", Jump(), mode="position")
    robot.commanding(SessionState.COMMANDING_WAIT, POSITION)
    wait = cycle(session, robot)
    assert wait.joint_position == Q0 and wait.joint_torque is None
    robot.data.session_state = SessionState.COMMANDING_ACTIVE
    q2 = [cycle(session, robot).joint_position[2] for _ in range(3)]
    # 1 rad/s default velocity limit at 1 ms
    assert q2 == pytest.approx([Q0[2] + 0.001, Q0[2] + 0.002, Q0[2] + 0.003])


def test_mode_mismatch_only_holds(pair_factory) -> None:
    controller = RecordingController(value=3.0)
    session, robot = pair_factory("2.5", ControllerClient(controller), mode="torque")
    robot.commanding(SessionState.COMMANDING_ACTIVE, POSITION)
    cmd = cycle(session, robot)
    assert cmd.joint_position == Q0 and cmd.joint_torque is None
    assert controller.steps == [] and session.stats.mode_mismatch == 1


def test_hook_exception_sends_safe_command_and_resyncs(pair_factory) -> None:
    class Broken(RecordingController):
        def step(self, t, theta_m, tau_J, tau_d) -> None:
            tau_d[0] = 99.0
            raise RuntimeError("controller bug")

    controller = Broken()
    session, robot = pair_factory("2.5", ControllerClient(controller))
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    cmd = cycle(session, robot)
    assert cmd.joint_torque == [0.0] * 7
    resets = len(controller.resets)
    cycle(session, robot)
    assert len(controller.resets) == resets + 1
    assert session.stats.hook_errors == 2


def test_torque_sign_maps_measured_torque(pair_factory) -> None:
    controller = RecordingController()
    session, robot = pair_factory("2.5", ControllerClient(controller), torque_sign=-1.0)
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    cycle(session, robot, measured_torque=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    assert controller.steps[-1][2] == [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0, -7.0]


def test_statistics_of_a_session(pair_factory) -> None:
    session, robot = pair_factory("2.5")
    for _ in range(20):
        cycle(session, robot, quality=2 if robot.seq < 10 else 3)
    s = session.stats.summary()
    assert s["sent"] == s["accepted"] == 20
    assert s["quality_seen"] == {"POOR": 0, "FAIR": 0, "GOOD": 10, "EXCELLENT": 10}
    assert s["latency"]["count"] == 20 and 0 < s["latency"]["p50_s"] < 0.05
    assert s["period"]["count"] == 19
    assert s["late"] == round(session.stats.latency.fraction_above(1_000_000) * 20)


def test_config_validation() -> None:
    with pytest.raises(ParameterError, match="mode"):
        ClientConfig(robot_host="127.0.0.1", mode="wrench")
    with pytest.raises(ParameterError, match="torque_sign"):
        ClientConfig(robot_host="127.0.0.1", torque_sign=2.0)
    with pytest.raises(ParameterError, match="version"):
        ClientConfig(robot_host="127.0.0.1", version="1.5")
    with pytest.raises(ParameterError, match="guard limit"):
        GuardLimits(max_torque=(1.0,) * 6)


class ThreadRobot(threading.Thread):
    """Sends a monitoring message every ``period`` s and counts replies; ``on_reply(n)`` is
    called after the ``n``-th reply."""

    def __init__(
        self,
        robot: FakeRobot,
        period: float = 0.001,
        on_reply: Callable[[int], None] | None = None,
    ) -> None:
        super().__init__(daemon=True)
        self.robot = robot
        self.period = period
        self.on_reply = on_reply
        self.halt = threading.Event()
        self.replies = 0

    def run(self) -> None:
        self.robot.sock.settimeout(self.period)
        while not self.halt.is_set():
            self.robot.send()
            try:
                self.robot.sock.recvfrom(2048)
            except (TimeoutError, OSError):
                pass
            else:
                self.replies += 1
                if self.on_reply is not None:
                    self.on_reply(self.replies)
            self.halt.wait(self.period)


def test_run_stops_on_sigint_cleanly() -> None:
    session, robot = make("2.7", realtime=RealtimeOptions(hold_gc=True))
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    interrupt_after = 25  # replies: Ctrl-C arrives mid-run, however slow the machine

    def interrupt(n: int) -> None:
        if n == interrupt_after:
            os.kill(os.getpid(), signal.SIGINT)

    sender = ThreadRobot(robot, on_reply=interrupt)
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN when the tests run as a background job
    sender.start()
    try:
        stats = session.run(duration_s=60.0)
    finally:
        sender.halt.set()
        sender.join()
        session.close()
        robot.close()
    assert stats.sent >= interrupt_after
    assert stats.sent >= sender.replies
    assert session.realtime_report.gc_held
    assert signal.getsignal(signal.SIGINT) is before  # restored


def test_run_max_cycles_and_duration(pair_factory) -> None:
    import time

    session, robot = pair_factory("2.5")
    sender = ThreadRobot(robot)
    sender.start()
    try:
        stats = session.run(max_cycles=30)
        assert stats.accepted == 30
    finally:
        sender.halt.set()
        sender.join()
    for _ in range(10):  # queued before the run: one cycle answers the newest, whatever the load
        robot.send()
    t0 = time.monotonic()
    stats = session.run(duration_s=0.3)
    elapsed = time.monotonic() - t0
    if stats.accepted == 30:  # a stalled process can pass the deadline before its first cycle
        assert session.step(5.0)
    # never before the duration; after it within one poll timeout (50 ms) on an idle machine,
    # the bound leaves room for a loaded one but not for a run that ignores the duration
    assert 0.3 <= elapsed < 0.3 + 2.0
    assert stats.accepted == 31  # the queue answered once (its newest message)


def test_session_survives_fuzzed_datagrams_and_counts_them(pair_factory) -> None:
    import random

    from lbrtrack.testing.fuzz import mutate

    controller = RecordingController(value=0.0)
    session, robot = pair_factory("2.7", ControllerClient(controller))
    robot.commanding(SessionState.COMMANDING_ACTIVE, TORQUE)
    good = robot.encoder.encode(robot.data)
    rng = random.Random(3)
    for _ in range(300):
        robot.sock.sendto(mutate(rng, good, [good], framed=True), session.local_address)
        session.step(0.2)
        while (cmd := robot.receive(timeout=0.0005)) is not None:
            assert all(math.isfinite(x) for x in cmd.joint_torque + cmd.joint_position)
    s = session.stats
    assert s.received == 300
    assert s.accepted + s.rejected_total + s.skipped_stale + s.implausible == 300
    assert s.rejected_total > 150
    # a valid message after the storm is answered (a fresh counter: mutations may have moved it)
    robot.seq = (session.state.sequence_counter + 100) & 0xFFFFFFFF
    assert cycle(session, robot).reflected_sequence_counter == robot.seq - 1
