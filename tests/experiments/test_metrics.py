"""The metric functions on synthetic signals (the detectors the tracking tests rely on)."""

import math

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.experiments.metrics import (
    band_rms,
    dominant_frequency,
    steady_state_mask,
    tracking_metrics,
)
from lbrtrack.experiments.tracker import OpticalTracker

FS = 1000.0
T = np.arange(0.0, 3.0, 1 / FS)


def test_band_rms_picks_the_22hz_component_only():
    x = 0.3 * np.sin(2 * math.pi * 22.0 * T) + 2.0 * np.sin(2 * math.pi * 2.0 * T)
    inner = (T > 0.5) & (T < 2.5)
    assert band_rms(x, FS, (15.0, 32.0), inner) == pytest.approx(0.3 / math.sqrt(2), rel=0.03)
    assert band_rms(2.0 * np.sin(2 * math.pi * 2.0 * T), FS, (15.0, 32.0), inner) < 1e-3
    with pytest.raises(ParameterError):
        band_rms(x, FS, (30.0, 600.0))


def test_dominant_frequency_finds_a_ripple_mode():
    rng = np.random.default_rng(0)
    x = 0.01 * np.sin(2 * math.pi * 22.3 * T) + 0.002 * rng.normal(size=T.size) + 0.5 * T
    assert dominant_frequency(x, FS, (10.0, 60.0)) == pytest.approx(22.3, abs=0.5)


def test_steady_state_mask_keeps_the_settled_halves():
    t = np.linspace(0.0, 2.0, 2001)
    mask = steady_state_mask(t, [0.0, 1.0, 2.0])
    assert mask[t.searchsorted(0.75)] and not mask[t.searchsorted(0.25)]
    assert mask.mean() == pytest.approx(0.5, abs=0.01)


def test_tracker_noise_and_timing():
    tracker = OpticalTracker(frame_rate_hz=240.0, latency=0.005, noise_std=1e-4)
    cap, delivered, meas = tracker.measure(T, np.zeros_like(T), seed=3)
    assert np.diff(cap) == pytest.approx(np.full(cap.size - 1, 1 / 240.0))
    assert delivered - cap == pytest.approx(np.full(cap.size, 0.005))
    assert np.std(meas) == pytest.approx(1e-4, rel=0.1)
    with pytest.raises(ParameterError):
        OpticalTracker(frame_rate_hz=0.0)


def test_tracking_metrics_on_a_known_error():
    err = 1e-3 * np.sin(2 * math.pi * 1.0 * T)
    m = tracking_metrics(
        t=T,
        tau_d=5.0 * np.sin(2 * math.pi * 20.0 * T),
        omega_m=np.zeros_like(T),
        omega_m_des=np.zeros_like(T),
        t_frames=T,
        error_frames=err,
        motion=(0.0, 3.0),
        corners=[0.0, 1.0, 2.0, 3.0],
    )
    assert m.max_error == pytest.approx(1e-3, rel=1e-3)
    assert m.rms_error == pytest.approx(1e-3 / math.sqrt(2), rel=1e-2)
    assert m.peak_torque == pytest.approx(5.0, rel=3e-3)  # sampled peak of a 20 Hz sine
    assert m.torque_ripple == pytest.approx(5.0 / math.sqrt(2), rel=0.05)
