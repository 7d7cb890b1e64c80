"""Low-latency options degrade gracefully; histogram percentiles."""

from __future__ import annotations

import gc
import os

import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.fri.rt import RealtimeOptions, realtime
from lbrtrack.fri.stats import Histogram


def test_realtime_applies_what_it_can_and_restores() -> None:
    policy = os.sched_getscheduler(0)
    cpus = os.sched_getaffinity(0)
    first = min(cpus)
    with realtime(RealtimeOptions(fifo_priority=10, cpus=(first,), hold_gc=True)) as report:
        assert report.gc_held and not gc.isenabled()
        assert report.cpus == (first,) and os.sched_getaffinity(0) == {first}
        if report.fifo:
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
        else:
            assert any("SCHED_FIFO" in note for note in report.notes)
    assert gc.isenabled()
    assert os.sched_getaffinity(0) == cpus
    assert os.sched_getscheduler(0) == policy


def test_realtime_ignores_unavailable_cpus() -> None:
    with realtime(RealtimeOptions(cpus=(4095,), hold_gc=False)) as report:
        assert report.cpus is None and "affinity" in report.notes[0]
        assert gc.isenabled()


def test_realtime_option_validation() -> None:
    with pytest.raises(ParameterError):
        RealtimeOptions(fifo_priority=0)
    with pytest.raises(ParameterError):
        RealtimeOptions(cpus=())


def test_histogram_percentiles_from_bins() -> None:
    h = Histogram(bin_ns=10_000, n_bins=100)
    for us in range(1, 1001):  # 1 us .. 1 ms, uniform
        h.record(us * 1000)
    assert h.count == 1000
    # upper bin edge: never below the exact percentile, at most one bin (10 us) above
    assert 500e-6 <= h.percentile(50) <= 510e-6
    assert 990e-6 <= h.percentile(99) <= 1000e-6
    assert h.mean() == pytest.approx(500.5e-6)
    assert h.percentile(100) == pytest.approx(1e-3)
    assert h.fraction_above(900_000) == pytest.approx(0.1, abs=0.011)
    h.record(5_000_000)  # beyond the last bin: overflow, percentile = max
    assert h.percentile(100) == pytest.approx(5e-3)
    assert Histogram().percentile(50) is None
