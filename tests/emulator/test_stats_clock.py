"""Response-time histogram and the two clocks' schedules."""

import pytest

from lbrtrack.emulator.clock import LockstepClock, RealTimeClock
from lbrtrack.emulator.stats import ResponseHistogram
from lbrtrack.errors import ParameterError


def test_histogram_quantiles_to_bin_resolution():
    h = ResponseHistogram()
    for i in range(1, 1001):  # 1 .. 1000 us
        h.record(i * 1e-6 - 0.5e-6)
    assert h.count == 1000
    assert h.quantile(0.5) == pytest.approx(500e-6)
    assert h.quantile(0.99) == pytest.approx(990e-6)
    assert h.mean_s == pytest.approx(500e-6)
    assert h.count_above(900e-6) == 100
    rows = h.distribution((0.0, 100e-6, 500e-6))
    assert [n for _, _, n in rows] == [100, 400, 500]


def test_histogram_overflow_bin_reports_the_max():
    h = ResponseHistogram(span_s=1e-3)
    h.record(0.5)
    h.record(10e-6)
    assert h.quantile(1.0) == 0.5 and h.count_above(1e-3) == 1


def test_realtime_clock_deadlines_and_overrun_reanchor():
    c = RealTimeClock(1e-3)
    c.start(10.0)
    assert c.deadline(0, 10.0) == pytest.approx(10.001)
    assert c.deadline(5, 10.0052) == pytest.approx(10.006)
    # sent 3 periods late: re-anchored to the send time, no burst of catch-up cycles
    assert c.deadline(6, 10.0095) == pytest.approx(10.0105)
    assert c.overruns == 1
    assert c.deadline(7, 10.0105) == pytest.approx(10.0115)


def test_lockstep_clock_deadline_is_the_timeout():
    c = LockstepClock(1e-3, timeout_s=0.2)
    assert c.deadline(123, 5.0) == pytest.approx(5.2)


@pytest.mark.parametrize(("period", "spin"), [(0.0, 0.0), (1e-3, 1e-3), (1e-3, -1e-6)])
def test_clock_arguments_validated(period, spin):
    with pytest.raises(ParameterError):
        RealTimeClock(period, spin)
