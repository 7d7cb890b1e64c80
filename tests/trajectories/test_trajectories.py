"""Trajectories: the acceleration square wave, sinusoid, minimum jerk, CSV replay."""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from lbrtrack.core.reference import Reference
from lbrtrack.errors import LogError, ParameterError
from lbrtrack.trajectories import (
    AccelSquareWave,
    MinimumJerk,
    Sinusoid,
    load_csv_trajectory,
    replay_from_samples,
)


def _assert_consistent(traj, t, orders=4, rtol=2e-3):
    """Each row integrates to the row above (derivatives consistent with the position)."""
    x = traj.evaluate(t)
    for i in range(orders):
        integral = x[i, 0] + cumulative_trapezoid(x[i + 1], t, initial=0.0)
        scale = np.max(np.abs(x[i])) + 1e-12
        assert np.max(np.abs(integral - x[i])) < rtol * scale, f"row {i + 1} vs {i}"


def test_accel_square_shape():
    A, T = 2.0, 0.4
    traj = AccelSquareWave(A, T, cycles=2, start=0.1, offset=0.05)
    ref = Reference()
    assert traj.sample(0.1 + 0.5 * T, ref).acc == A
    assert traj.sample(0.1 + 1.5 * T, ref).acc == -A
    assert traj.sample(0.1 + 2.5 * T, ref).acc == -A
    assert traj.sample(0.1 + 3.5 * T, ref).acc == A
    assert traj.sample(0.1 + T, ref).vel == pytest.approx(A * T)
    assert traj.sample(0.1 + 2 * T, ref).pos == pytest.approx(0.05 + A * T * T)
    end = traj.sample(traj.duration + 1.0, ref)
    assert end.as_tuple() == pytest.approx((0.05, 0.0, 0.0, 0.0, 0.0))
    assert traj.peak_velocity == pytest.approx(A * T)
    assert traj.corner_times() == pytest.approx([0.1, 0.5, 1.3, 2.1, 2.9, 3.3])


@pytest.mark.parametrize("rise", [0.0, 0.02])
def test_accel_square_derivatives_are_consistent(rise):
    traj = AccelSquareWave(1.5, 0.3, cycles=2, rise_time=rise)
    t = np.arange(0.0, traj.duration + 0.2, 1e-4)
    # trapezoidal integration across a jerk step errs by dt/2 * jerk: 0.0075 rad/s^2 here
    _assert_consistent(traj, t, orders=3 if rise else 2, rtol=6e-3)


def test_rise_time_bounds_the_jerk():
    traj = AccelSquareWave(2.0, 0.5, rise_time=0.02)
    x = traj.evaluate(np.arange(0.0, 2.5, 1e-4))
    assert np.max(np.abs(x[3])) == pytest.approx(2 * 2.0 / 0.02)
    assert np.max(np.abs(x[2])) == pytest.approx(2.0)


@pytest.mark.parametrize(
    "kwargs",
    [{"amplitude": math.nan}, {"half_period": 0.0}, {"cycles": 0}, {"rise_time": 0.9}],
)
def test_accel_square_bad_parameters(kwargs):
    args = {"amplitude": 1.0, "half_period": 0.5, **kwargs}
    with pytest.raises(ParameterError):
        AccelSquareWave(args.pop("amplitude"), args.pop("half_period"), **args)


def test_sinusoid_and_minimum_jerk_are_consistent():
    t = np.arange(0.0, 2.2, 1e-4)
    _assert_consistent(Sinusoid(0.2, 1.5, phase=0.3, duration=2.0), t[t < 2.0])
    mj = MinimumJerk(0.1, 0.6, 1.2, start=0.3)
    _assert_consistent(mj, t, orders=3, rtol=5e-3)  # jerk steps at both ends (no snap impulse)
    ref = Reference()
    assert mj.sample(0.3 + 0.6, ref).pos == pytest.approx(0.35)
    assert ref.vel == pytest.approx(1.875 * 0.5 / 1.2)
    assert mj.sample(5.0, ref).as_tuple() == (0.6, 0.0, 0.0, 0.0, 0.0)


def test_replay_recovers_derivatives_of_a_recorded_sinusoid():
    ts = np.arange(0.0, 2.0, 1 / 120)  # motion capture at 120 Hz
    w = 2 * math.pi * 0.8
    traj = replay_from_samples(ts, 0.3 * np.sin(w * ts), dt=1e-3)
    t = np.arange(0.2, 1.8, 1e-3)
    x = traj.evaluate(t)
    assert np.max(np.abs(x[1] - 0.3 * w * np.cos(w * t))) < 1e-3 * 0.3 * w
    assert np.max(np.abs(x[2] + 0.3 * w * w * np.sin(w * t))) < 1e-2 * 0.3 * w * w
    _assert_consistent(traj, np.arange(0.0, traj.duration, 1e-3), rtol=5e-3)


def test_replay_smoothing_tames_noise():
    rng = np.random.default_rng(0)
    ts = np.arange(0.0, 2.0, 1 / 120)
    noisy = 0.3 * np.sin(2.0 * ts) + rng.normal(0.0, 1e-4, ts.size)
    rough = replay_from_samples(ts, noisy)
    smooth = replay_from_samples(ts, noisy, noise_std=1e-4)
    t = np.arange(0.2, 1.8, 1e-3)
    true_acc = -1.2 * np.sin(2.0 * t)
    err_rough = np.max(np.abs(rough.evaluate(t)[2] - true_acc))
    err_smooth = np.max(np.abs(smooth.evaluate(t)[2] - true_acc))
    assert err_smooth < 0.2 * err_rough


def test_csv_replay_and_its_errors(tmp_path):
    path = tmp_path / "hand.csv"
    ts = np.arange(0.0, 1.0, 0.01)
    rows = "\n".join(f"{t:.3f},{0.1 * t * t:.9f}" for t in ts)
    path.write_text("# source = mocap\nt,theta_l_des\n" + rows + "\n")
    traj = load_csv_trajectory(path)
    assert traj.sample(0.5, Reference()).acc == pytest.approx(0.2, rel=1e-3)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,theta_l_des\n0,0\n0.01,0\n0.02,x\n")
    with pytest.raises(LogError, match="line 4"):
        load_csv_trajectory(bad)
    back = tmp_path / "back.csv"
    back.write_text("t,pos\n" + "\n".join(f"{t},{t}" for t in (0, 0.1, 0.2, 0.15, 0.3, 0.4, 0.5)))
    with pytest.raises(LogError, match="increase"):
        load_csv_trajectory(back)
    with pytest.raises(LogError, match="no column 'q'"):
        load_csv_trajectory(path, column="q")
