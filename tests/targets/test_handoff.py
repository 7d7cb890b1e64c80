"""The lock-free hand-off the 1 kHz loop reads."""

import math
import threading

import pytest

from lbrtrack.targets.handoff import NO_TARGET, PUBLISHER_LATE, LatestTarget


def test_read_evaluates_the_published_cubic_and_its_derivatives():
    lt = LatestTarget(max_age=0.05)
    lt.publish((10.0, 0.3, 0.5, -2.0, 40.0, "ok"))
    tau = 0.004
    th, om, al, je, st = lt.read(10.0 + tau)
    assert th == pytest.approx(0.3 + 0.5 * tau - 1.0 * tau**2 + 40.0 * tau**3 / 6.0, abs=1e-12)
    assert om == pytest.approx(0.5 - 2.0 * tau + 20.0 * tau**2, abs=1e-12)
    assert al == pytest.approx(-2.0 + 40.0 * tau, abs=1e-12)
    assert je == 40.0 and st == "ok"
    assert lt.read(9.0)[:4] == (0.3, 0.5, -2.0, 40.0)  # reads before t0 do not extrapolate back


def test_before_any_publication_the_initial_angle_holds():
    lt = LatestTarget(theta0=0.7)
    assert lt.read(123.0) == (0.7, 0.0, 0.0, 0.0, NO_TARGET)


def test_a_stalled_publisher_freezes_the_target_with_the_reason():
    lt = LatestTarget(max_age=0.05)
    lt.publish((1.0, 0.0, 1.0, 0.0, 0.0, "ok"))
    th, om, al, je, st = lt.read(2.0)
    assert (th, om, al, je, st) == (pytest.approx(0.05), 0.0, 0.0, 0.0, PUBLISHER_LATE)


def test_concurrent_publications_are_never_torn():
    """Readers see whole segments only: every field of one publication belongs together."""
    lt = LatestTarget()
    stop = threading.Event()

    def writer():
        k = 0
        while not stop.is_set():
            k += 1
            lt.publish((0.0, float(k), float(k), float(k), float(k), str(k)))

    thread = threading.Thread(target=writer)
    thread.start()
    try:
        for _ in range(20000):
            seg = lt.segment
            assert seg[1] == seg[2] == seg[3] == seg[4] == float(seg[5])
    finally:
        stop.set()
        thread.join()
    assert math.isfinite(lt.read(0.0)[0])


def test_sample_fills_a_controller_reference_like_read():
    from lbrtrack.core.reference import Reference

    lt = LatestTarget(max_age=0.05)
    lt.publish((2.0, 0.1, 0.2, 0.3, 4.0, "velocity limited"))
    ref = Reference(snap=9.0)
    for t in (1.9, 2.003, 2.049, 2.5):
        assert lt.sample(t, ref) is ref
        th, om, al, je, st = lt.read(t)
        assert ref.as_tuple() == (th, om, al, je, 0.0)
        assert lt.status == st
    assert lt.status == PUBLISHER_LATE
    fresh = LatestTarget(theta0=0.4)
    assert fresh.sample(0.0, ref).as_tuple() == (0.4, 0.0, 0.0, 0.0, 0.0)
    assert fresh.status == NO_TARGET
