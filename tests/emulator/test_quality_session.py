"""Connection-quality rule and session state machine of the emulator (pure logic)."""

import pytest

from lbrtrack.emulator import (
    ConnectionQuality,
    QualityEstimator,
    QualityThresholds,
    SessionMachine,
    SessionPolicy,
    SessionState,
)
from lbrtrack.errors import ParameterError

Q = ConnectionQuality
S = SessionState


def test_quality_is_poor_until_min_samples_then_excellent():
    est = QualityEstimator(QualityThresholds(window=100, min_samples=20))
    qualities = [est.add(True) for _ in range(25)]
    assert qualities[:19] == [Q.POOR] * 19
    assert qualities[19:] == [Q.EXCELLENT] * 6


def test_quality_thresholds_on_miss_fraction_and_runs():
    est = QualityEstimator(QualityThresholds())
    for _ in range(100):
        est.add(True)
    assert est.add(False) is Q.GOOD  # 1 % misses, run 1: not EXCELLENT (run > 0)
    assert est.add(True) is Q.EXCELLENT  # 1 miss in the last 100 and the run is over
    assert est.miss_fraction == pytest.approx(0.01)
    assert est.add(False) is Q.GOOD
    assert est.add(False) is Q.GOOD  # run 2 < good_run 3, 3 % <= 5 %
    assert est.add(False) is Q.FAIR  # run 3
    for _ in range(6):
        est.add(False)
    assert est.consecutive_misses == 9
    assert est.quality is Q.FAIR
    assert est.add(False) is Q.POOR  # run 10 = poor_run
    assert est.miss_fraction == pytest.approx(11 / 100)


def test_quality_fraction_rule_without_runs():
    # every 10th reply missing: 10 % misses, runs of 1 -> FAIR (5 % < m <= 20 %)
    est = QualityEstimator(QualityThresholds())
    for i in range(300):
        est.add(i % 10 != 9)
    assert est.miss_fraction == pytest.approx(0.10)
    assert est.quality is Q.FAIR  # the last sample (i = 299) was a miss
    assert est.add(True) is Q.FAIR  # 10 % is above good_miss whatever the run
    # every 30th missing: 3-4 % -> GOOD while a miss is in the last cycle
    est.reset()
    assert est.quality is Q.POOR
    for i in range(300):
        est.add(i % 30 != 29)
    assert est.quality is Q.GOOD


@pytest.mark.parametrize(
    "kwargs",
    [
        {"window": 0},
        {"min_samples": 200},
        {"excellent_miss": 0.1, "good_miss": 0.05},
        {"fair_miss": 1.5},
        {"good_run": 20, "poor_run": 10},
    ],
)
def test_quality_thresholds_are_validated(kwargs):
    with pytest.raises(ParameterError):
        QualityThresholds(**kwargs)


def _drive(machine, qualities_and_replies, start=0):
    out = []
    for i, (q, ok) in enumerate(qualities_and_replies):
        t = machine.step(start + i, q, ok)
        if t is not None:
            out.append((t.cycle, t.new, t.safety_stop))
    return out


def test_session_walks_to_commanding_active_and_back():
    m = SessionMachine(SessionPolicy(wait_cycles=5))
    t = m.open(0)
    assert (t.old, t.new) == (S.IDLE, S.MONITORING_WAIT)
    assert _drive(m, [(Q.FAIR, True)] * 3) == []
    assert _drive(m, [(Q.GOOD, True)], 3) == [(3, S.MONITORING_READY, False)]
    assert _drive(m, [(Q.EXCELLENT, True)] * 2, 4) == []  # no motion queued
    m.request_motion()
    assert _drive(m, [(Q.EXCELLENT, True)], 6) == [(6, S.COMMANDING_WAIT, False)]
    # 5 valid commands needed; an invalid one does not count
    trans = _drive(m, [(Q.EXCELLENT, True)] * 2 + [(Q.GOOD, False)] + [(Q.EXCELLENT, True)] * 3, 7)
    assert trans == [(12, S.COMMANDING_ACTIVE, False)]
    m.end_motion()
    assert _drive(m, [(Q.EXCELLENT, True)], 13) == [(13, S.MONITORING_READY, False)]
    assert m.close(14).new is S.IDLE


def test_session_safety_stop_when_quality_stays_poor():
    m = SessionMachine(SessionPolicy(wait_cycles=1, stop_poor_cycles=20, reply_timeout_cycles=50))
    m.open(0)
    m.request_motion()
    _drive(m, [(Q.EXCELLENT, True)] * 3)
    assert m.state is S.COMMANDING_ACTIVE
    # POOR with replies still arriving: stop after exactly 20 POOR cycles
    trans = _drive(m, [(Q.POOR, True)] * 25, 100)
    assert trans == [(119, S.MONITORING_WAIT, True)]
    assert not m.motion_requested  # the motion was aborted


def test_session_safety_stop_when_replies_stop():
    m = SessionMachine(SessionPolicy(wait_cycles=1, stop_poor_cycles=1000, reply_timeout_cycles=50))
    m.open(0)
    m.request_motion()
    _drive(m, [(Q.EXCELLENT, True)] * 3)
    trans = _drive(m, [(Q.GOOD, False)] * 60, 10)
    assert trans == [(59, S.MONITORING_READY, True)]


def test_session_does_not_enter_commanding_below_good():
    m = SessionMachine()
    m.open(0)
    m.request_motion()
    assert _drive(m, [(Q.FAIR, True)] * 50) == []
    assert m.state is S.MONITORING_WAIT
