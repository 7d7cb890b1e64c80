"""The target thread's scheduling: applied in the thread, refused without harm, reported."""

from __future__ import annotations

import os
import threading

import pytest

from lbrtrack.fri.rt import RealtimeOptions
from lbrtrack.live.arm_session import python_thread_realtime
from lbrtrack.targets.conditioning import ConditioningConfig, TargetConditioner, TargetPump
from lbrtrack.targets.mapping import A1PointingMapping


class _Source:
    """No samples; notes the scheduling policy of the thread that reads it."""

    status = "ok"

    def __init__(self) -> None:
        self.policy: int | None = None
        self.read_once = threading.Event()

    def read(self, timeout: float) -> None:
        if self.policy is None:
            self.policy = os.sched_getscheduler(0)
        self.read_once.set()
        return None

    def close(self) -> None:
        pass


def _pump(options: RealtimeOptions | None) -> tuple[TargetPump, _Source]:
    source = _Source()
    cond = TargetConditioner(A1PointingMapping(tip_radius=0.8), ConditioningConfig(), theta0=0.3)
    pump = TargetPump(source, cond, realtime=options).start()
    assert source.read_once.wait(10.0)
    pump.stop()
    return pump, source


def test_the_arm_sessions_python_threads_follow_the_loops_fifo_request() -> None:
    assert python_thread_realtime(RealtimeOptions()) is None
    rt = python_thread_realtime(RealtimeOptions(fifo_priority=70, cpus=(0,)))
    assert rt == RealtimeOptions(fifo_priority=69, cpus=None, hold_gc=False)
    assert python_thread_realtime(RealtimeOptions(fifo_priority=1)).fifo_priority == 1


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no sched_setscheduler")
def test_a_refused_fifo_leaves_the_thread_running_and_says_why(monkeypatch) -> None:
    def refuse(*args: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    pump, source = _pump(RealtimeOptions(fifo_priority=10, hold_gc=False))
    report = pump.realtime_report
    assert report is not None and report.fifo is False
    assert report.notes == ["SCHED_FIFO not applied: Operation not permitted"]
    assert source.policy == os.SCHED_OTHER
    assert pump.error is None


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no sched_setscheduler")
def test_fifo_is_applied_in_the_target_thread_when_permitted() -> None:
    pump, source = _pump(RealtimeOptions(fifo_priority=1, hold_gc=False))
    report = pump.realtime_report
    assert report is not None
    if not report.fifo:
        pytest.skip(f"SCHED_FIFO not permitted here: {report.notes}")
    assert source.policy == os.SCHED_FIFO
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the caller's thread is untouched
