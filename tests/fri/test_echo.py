"""The echo floor answers with the right counters and a consistent torque-mode command."""

from __future__ import annotations

import threading
import time

from lbrtrack.fri.schema import ClientCommandMode, SessionState
from lbrtrack.testing.echo import run_echo

from .fake_robot import Q0, FakeRobot
from .test_with_emulator import free_port


def wait_until_bound(port: int, timeout: float = 30.0) -> None:
    """Return once some socket holds UDP port ``port`` (read from ``/proc/net/udp``, Linux)."""
    suffix = f":{port:04X}"
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with open("/proc/net/udp") as table:
            next(table)
            if any(line.split()[1].endswith(suffix) for line in table):
                return
        time.sleep(0.005)
    raise AssertionError(f"nothing bound UDP port {port} within {timeout} s")


def test_echo_floor_reflects_counters_and_measured_position() -> None:
    robot = FakeRobot("2.7")
    port = free_port()
    robot.client = ("127.0.0.1", port)
    result: dict = {}
    worker = threading.Thread(
        target=lambda: result.update(
            run_echo(("127.0.0.1", port), "2.7", duration_s=3.0, robot=robot.address)
        )
    )
    worker.start()
    wait_until_bound(port)
    try:
        replies = []
        for k in range(40):
            if k == 20:
                robot.commanding(SessionState.COMMANDING_ACTIVE, ClientCommandMode.TORQUE)
            robot.send()
            replies.append(robot.receive(timeout=0.5))
    finally:
        worker.join()
        robot.close()
    assert all(r is not None for r in replies)
    assert [r.reflected_sequence_counter for r in replies] == list(range(40))
    assert [r.sequence_counter for r in replies] == list(range(40))
    assert all(r.joint_position is None for r in replies[:20])
    assert all(r.joint_position == Q0 and r.joint_torque == [0.0] * 7 for r in replies[20:])
    assert result["sent"] == 40 and result["errors"] == 0
