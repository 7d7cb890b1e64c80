"""The link friction from steady-state velocities on the held arm (the carrier sweep)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.identification.arm import FRICTION_SWEEP, FrictionSweep, fit_link_friction
from lbrtrack.recording.log import make_log


def _session(sweep: FrictionSweep, speed: float, fc: float, bv: float, gravity):
    """One speed's log of a joint that follows the carrier's direction with a speed that
    overshoots by 40 % after each reversal and decays back in 0.5 s (a heavy link catching up),
    and whose ``tau_J`` is its friction ``fc sign(v) + bv v`` (N m) plus ``gravity(x)`` and a
    0.2 N m sensor offset, with 5 mN m of noise."""
    dt = 1e-3
    n = round(sweep.seconds(speed) / dt)
    loop = sweep.loop(speed, 1.0)
    sign = np.array([math.copysign(1.0, loop.carrier(k, dt)[1]) for k in range(n)])
    since = np.zeros(n)
    for k in range(1, n):
        since[k] = 0.0 if sign[k] != sign[k - 1] else since[k - 1] + dt
    vel = sign * speed * (1.0 + 0.4 * np.exp(-since / 0.5))
    pos = np.concatenate([[0.0], np.cumsum(vel[:-1]) * dt])
    x0 = 0.4  # the pose's position, rad
    rng = np.random.default_rng(round(speed * 100))
    tau_j = fc * sign + bv * vel + 0.2 + gravity(pos) + rng.normal(0.0, 5e-3, n)
    cols = {"t": np.arange(n) * dt, "tau_d": np.zeros(n), "theta_m": x0 + pos, "tau_J": tau_j}
    return make_log(cols)


def test_the_sweep_recovers_coulomb_and_viscous_under_a_gravity_torque() -> None:
    # a 30 N m/rad gravity gradient (A2 at its pose: 8 N m RMS over the band) and a speed that
    # is not constant over a window (a window's mean in time is not its mean over the band):
    # the shared polynomial in the position takes gravity out, the window constants are the
    # friction alone
    sweep = FRICTION_SWEEP
    fc, bv = 2.0, 12.0
    gravity = lambda x: 30.0 * np.sin(x) + 4.0 * x**2  # noqa: E731
    speeds = sweep.speeds_for(math.inf, 1.0, 40.0)
    assert speeds == sweep.speeds
    runs = [(_session(sweep, v, fc, bv, gravity), v) for v in speeds]
    points = sweep.points(runs, link_inertia=0.0)
    assert len(points) == sweep.legs * len(speeds)
    assert {p.omega > 0 for p in points} == {True, False}
    fit = fit_link_friction(points)
    assert fit.curve.coulomb == pytest.approx(fc, rel=0.02)
    assert fit.curve.viscous == pytest.approx(bv, rel=0.02)
    assert fit.torque_offset == pytest.approx(0.2, abs=0.02)


def test_each_window_lies_in_the_same_band_for_both_signs() -> None:
    sweep = FRICTION_SWEEP
    log = _session(sweep, 0.3, 1.0, 1.0, np.zeros_like)
    band = (1.0 - 2.0 * sweep.settle) * sweep.travel
    windows = sweep.windows(log, 0.3)
    assert len(windows) == sweep.legs  # the first, half leg left out
    for s, e in windows:
        x = log.theta_m[s:e] - log.theta_m[0]
        assert np.all(np.abs(x) <= band + 1e-12)
        assert x.max() - x.min() == pytest.approx(2.0 * band, abs=1e-3)


def test_speeds_a_heavy_link_cannot_settle_at_are_dropped() -> None:
    sweep = FRICTION_SWEEP
    # A2 with the tool at its pose: 7.7 kg m^2 under the 40 N m bound: steady up to
    # sqrt(0.25 * 0.3 * 40 / (4 * 7.7)) = 0.31 rad/s
    assert sweep.speeds_for(1.48, 7.7, 40.0) == (0.15, 0.3)
    # the velocity limit caps the rest (at most half of it)
    assert sweep.speeds_for(1.0, 0.2, 40.0) == (0.15, 0.3, 0.45, 0.5)
    with pytest.raises(ParameterError, match="fewer than two speeds"):
        sweep.speeds_for(1.48, 40.0, 40.0)
    assert sweep.seconds(0.3) == pytest.approx((1 + 2 * sweep.legs + 0.2) * sweep.travel / 0.3)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("speeds", (0.3,), "at least two speeds"),
        ("speeds", (0.3, -0.1), "at least two speeds"),
        ("travel", 0.0, "travel must be > 0"),
        ("gain", math.nan, "gain must be > 0"),
        ("legs", 1, "legs must be an integer >= 2"),
        ("settle", 0.5, r"settle must be in \[0, 0.45\)"),
    ],
)
def test_a_sweep_that_cannot_measure_is_refused(field, value, match) -> None:
    with pytest.raises(ParameterError, match=match):
        FrictionSweep(**{field: value})
