"""Per-cycle cost of the whole-arm tracking client, native core against the Python reference.

One monitoring stream (the coupled emulated arm at the arm's start pose with a 2 kg tool,
seven live targets at 250 Hz, FSF gains placed on M(q), the gravity view on) goes into both
clients, in lockstep, in this process:

- native: ``NativeArmTrackingSession.process()`` per datagram (decode, seven controllers,
  g(q) by Newton-Euler, guard, encode, log row; the Python call included, no socket);
- Python: ``ArmTrackingClient.command`` (the hook alone: pinocchio's g(q), seven controllers,
  log row; no decode, encode or socket), and the whole ``FriSession.step`` (socket included).

Medians of the per-cycle wall times over the commanding cycles (p50, p99), and their ratio;
a second native session with the live gain schedule on M(q) (A1-A4, ``schedule.hpp``) gets
the same datagrams: its row gives the schedule's per-cycle cost against the unscheduled loop.
The same for the built-in position mode (seven targets streamed, no controllers), native
``NativeArmPositionSession`` against ``ArmPositionClient``.
The Python client's g(q) is pinocchio's, the core's its own Newton-Euler (within 1e-11 N m),
so replies agree to the last bits, not byte for byte (the byte-for-byte test gives both the
same g: tests/native/test_arm_differential.py); the largest torque difference is printed.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' scripted robot
from tests.native.harness import (
    ACTIVE,
    ARM_CLOCK_OFFSET,
    READY,
    WAIT,
    Step,
    arm_pair,
    arm_position_pair,
)

CYCLES = 5000


def _pct(x: list[int], q: float) -> float:
    return float(np.percentile(np.array(x), q)) * 1e-3


def _timed_hook(client) -> list[int]:  # type: ignore[no-untyped-def]
    """Time every call of ``client.command`` (the Python client's hook): the returned list
    gets each call's wall time (ns)."""
    hook = client.command
    hook_ns: list[int] = []

    def timed(state, command):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter_ns()
        hook(state, command)
        hook_ns.append(time.perf_counter_ns() - t0)

    client.command = timed  # type: ignore[method-assign]
    return hook_ns


def _print_table(title: str, rows: tuple[tuple[str, list[int]], ...]) -> float:
    """Print ``title`` and one row a figure (p50, p99 in us, p50 against the first row's);
    returns the first row's p50 (us)."""
    print(title)
    print(f"{'figure':52s} {'p50':>8s} {'p99':>8s} {'p50 / native':>13s}")
    n50 = _pct(rows[0][1], 50)
    for name, x in rows:
        print(f"{name:52s} {_pct(x, 50):8.1f} {_pct(x, 99):8.1f} {_pct(x, 50) / n50:12.1f}x")
    return n50


def position_mode() -> None:
    """The built-in position mode streaming the seven targets: ``NativeArmPositionSession.
    process()`` against ``ArmPositionClient.command`` (hook only) and ``FriSession.step``, on
    the coupled emulated arm in position mode; replies byte for byte (the same arithmetic)."""
    pair = arm_position_pair()
    robot, loop, session = pair.robot, pair.loop, pair.session
    client, native = pair.client, pair.native
    hook_ns = _timed_hook(client)
    session.open()
    steps = [Step(READY)] * 5 + [Step(WAIT)] * 3 + [Step(ACTIVE)] * CYCLES
    nat_ns, py_ns = [], []
    differ = 0
    try:
        for k, step in enumerate(steps):
            if k % 4 == 0:
                pair.publish(session.state.t + ARM_CLOCK_OFFSET)
            d = robot.datagram(step)
            t0 = time.perf_counter_ns()
            a = loop.exchange(session, d)
            t1 = time.perf_counter_ns()
            b = native.process(d, k * 1_000_000)
            t2 = time.perf_counter_ns()
            if step.state == ACTIVE:
                py_ns.append(t1 - t0)
                nat_ns.append(t2 - t1)
            differ += a != b
            robot.apply(step, a)
    finally:
        session.close()
        loop.close()
    native.drain()
    _print_table(
        f"whole-arm position mode cycle, {CYCLES} commanding cycles, in process (us)",
        (
            ("native process() (decode, 7 targets, guard, encode)", nat_ns),
            ("Python ArmPositionClient.command (hook only)", hook_ns[-CYCLES:]),
            ("Python FriSession.step (socket included)", py_ns),
        ),
    )
    print(f"replies that differ native - Python: {differ} of {len(steps)}")


def main() -> None:
    # the Python client's own gravity (pinocchio), as run_arm_session gives it
    pair = arm_pair("fsf", 2.0, core_gravity=False)
    robot, loop, session = pair.robot, pair.loop, pair.session
    client, native = pair.client, pair.native
    # the same native loop with the live gain schedule on M(q) (A1-A4), fed the same stream
    scheduled = arm_pair("fsf", 2.0, core_gravity=True, schedule=True)
    live = scheduled.native
    hook_ns = _timed_hook(client)
    session.open()
    steps = [Step(READY)] * 5 + [Step(WAIT)] * 3 + [Step(ACTIVE)] * CYCLES
    nat_ns, py_ns, live_ns = [], [], []
    worst = 0.0
    try:
        for k, step in enumerate(steps):
            if k % 4 == 0:
                pair.publish(session.state.t + ARM_CLOCK_OFFSET)
                scheduled.publish(session.state.t + ARM_CLOCK_OFFSET)
            d = robot.datagram(step)
            t0 = time.perf_counter_ns()
            a = loop.exchange(session, d)
            t1 = time.perf_counter_ns()
            b = native.process(d, k * 1_000_000)
            t2 = time.perf_counter_ns()
            live.process(d, k * 1_000_000)
            t3 = time.perf_counter_ns()
            if step.state == ACTIVE:
                py_ns.append(t1 - t0)
                nat_ns.append(t2 - t1)
                live_ns.append(t3 - t2)
            if a is not None and b is not None and step.state == ACTIVE:
                ta, tb = robot.dec.decode(a).joint_torque, robot.dec.decode(b).joint_torque
                worst = max(worst, max(abs(x - y) for x, y in zip(ta, tb, strict=True)))
            robot.apply(step, a)
    finally:
        session.close()
        loop.close()
        scheduled.session.close()
        scheduled.loop.close()
    native.drain()
    live.drain()
    n50 = _print_table(
        f"whole-arm tracking cycle, {CYCLES} commanding cycles, in process (us)",
        (
            ("native process() (decode, 7 controllers, g(q), encode)", nat_ns),
            ("native process() + live gain schedule (M_ii, A1-A4)", live_ns),
            ("Python ArmTrackingClient.command (hook only)", hook_ns[-CYCLES:]),
            ("Python FriSession.step (socket included)", py_ns),
        ),
    )
    print(f"largest torque difference native - Python (pinocchio g): {worst:.2e} N m")
    print(f"native p99 {_pct(nat_ns, 99):.1f} us")
    added = _pct(live_ns, 50) - n50
    print(
        f"live gain schedule: +{added:.2f} us per cycle (p50), {_pct(live_ns, 50) / n50:.2f}x the"
        f" unscheduled native cycle; {live.schedule_state()['updates']} cycles scheduled"
    )
    print()
    position_mode()


if __name__ == "__main__":
    main()
