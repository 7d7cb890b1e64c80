"""The synthetic hand: deterministic per seed, human-like reaches, pauses and tremor."""

import math

import numpy as np
import pytest
from scipy import signal

from lbrtrack.targets.mapping import FrameTransform
from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig, minimum_jerk

FS = 1000.0


def test_same_seed_same_hand_other_seed_other_hand():
    t = np.arange(0.0, 10.0, 0.01)
    a = SyntheticHand(SyntheticHandConfig(seed=3, duration=10.0)).positions(t)
    b = SyntheticHand(SyntheticHandConfig(seed=3, duration=10.0)).positions(t)
    c = SyntheticHand(SyntheticHandConfig(seed=4, duration=10.0)).positions(t)
    assert np.array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.1


def test_minimum_jerk_profile():
    u = np.linspace(0.0, 1.0, 100001)
    s = minimum_jerk(u)
    v = np.gradient(s, u)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert v.max() == pytest.approx(1.875, rel=1e-6)  # Flash & Hogan's peak/mean speed ratio
    assert np.argmax(v) == pytest.approx(50000, abs=1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reaches_have_human_speeds_and_durations(seed):
    hand = SyntheticHand(SyntheticHandConfig(seed=seed, duration=60.0, tremor_rms=0.0))
    t = np.arange(0.0, 60.0, 1.0 / FS)
    p = hand.base_positions(t)
    speed = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
    omega = np.gradient(hand.cylindrical(t)[:, 0], t)
    peaks = [speed[(t >= t0) & (t <= t1)].max() for t0, t1 in hand.reaches[:, :2]]
    durations = hand.reaches[:, 1] - hand.reaches[:, 0]
    assert len(peaks) > 25
    assert min(peaks) > 0.3 and max(peaks) < 1.6  # m/s, reaching in the literature: 0.5-1.5
    assert durations.min() > 0.5 and durations.max() < 2.0  # s
    assert np.max(np.abs(omega)) < 1.48  # within the iiwa's A1 rating, 85 deg/s
    resting = np.mean(speed < 0.01)
    assert 0.2 < resting < 0.6  # pauses between reaches


def test_tremor_sits_in_the_physiological_band_with_the_set_amplitude():
    cfg = SyntheticHandConfig(seed=5, duration=40.0, tremor_rms=4e-4)
    hand = SyntheticHand(cfg)
    t = np.arange(0.0, 40.0, 1.0 / FS)
    p = hand.positions(t)  # voluntary motion and tremor together
    sos = signal.butter(4, 5.0, "highpass", fs=FS, output="sos")
    hp = signal.sosfiltfilt(sos, p, axis=0)
    f, psd = signal.welch(hp, fs=FS, nperseg=4096, axis=0)
    total = psd[f > 5.0].sum(axis=0)
    in_band = psd[(f >= 7.5) & (f <= 12.5)].sum(axis=0)
    assert np.all(in_band > 0.9 * total)
    assert np.all((f[np.argmax(psd, axis=0)] >= 8.0) & (f[np.argmax(psd, axis=0)] <= 12.0))
    rms = np.sqrt(np.mean(hp[2000:-2000] ** 2, axis=0))
    assert np.allclose(rms, 4e-4, rtol=0.3)


def test_hand_is_reported_in_the_tracker_frame():
    T = FrameTransform.optitrack_y_up((0.1, 0.2, 0.3)).inverse()
    hand = SyntheticHand(SyntheticHandConfig(seed=1, duration=5.0, tracker_from_base=T))
    t = np.linspace(0.0, 5.0, 7)
    base = hand.base_positions(t)
    tracker = hand.positions(t)
    for b, k in zip(base, tracker, strict=True):
        assert T.apply(b) == pytest.approx(tuple(k), abs=1e-12)
    assert math.hypot(base[0, 0], base[0, 1]) > 0.5
