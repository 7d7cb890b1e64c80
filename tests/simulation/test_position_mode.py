"""The built-in position mode (Sec. II, Fig. 3; Sec. V's 0.003 rad reference)."""

import numpy as np
import pytest

from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities
from lbrtrack.simulation import experiments as ex


def test_square_wave_link_error_of_the_paper_order() -> None:
    """Sec. V: the paper-like acceleration square wave gives ~0.003 rad link error."""
    cfg = JointSimConfig()
    wave = ex.square_wave(cfg.dt, acceleration=1.2, half_period=0.5, cycles=1)
    err = ex.position_mode_tracking_error(cfg, wave)
    assert 0.002 < err < 0.004


def test_interpolator_smooths_reverses_and_lags() -> None:
    """Fig. 3: velocity step -> smooth start, small initial reversal, constant lag while moving."""
    cfg = JointSimConfig(nonideal=NonIdealities.off())
    pm = cfg.position_mode
    v, n = 0.5, 1500
    sim = JointSimulator(cfg)
    cmd = np.concatenate([np.zeros(10), v * np.arange(1, n + 1) * cfg.dt])
    out = np.empty(len(cmd))
    for k, c in enumerate(cmd.tolist()):
        sim.step_position(c)
        out[k] = sim.interpolated_position
    assert out[10:20].min() < 0.0  # initial direction reversal
    assert out.min() > -0.1 * v * pm.reversal  # ... and a small one
    vel = np.diff(out) / cfg.dt
    assert np.max(np.abs(np.diff(vel))) < 0.5 * v  # the velocity step is smoothed
    lag = cmd - out
    expected = v * (2 * pm.smoothing + pm.reversal - cfg.dt / 2)  # vs. the held samples
    moving = slice(10 + 50, None)
    np.testing.assert_allclose(lag[moving], expected, rtol=0.02)  # never re-converges
    # the stiff motor loop follows the interpolator closely
    assert abs(sim.true_theta_m - out[-1]) < 0.1 * expected


def test_position_mode_holds_still() -> None:
    sim = JointSimulator(JointSimConfig())
    sim.reset(0.3)
    for _ in range(500):
        sim.step_position(0.3)
    assert sim.true_theta_l == pytest.approx(0.3, abs=1e-4)
    assert abs(sim.true_omega_l) < 1e-3


def test_switching_modes_is_smooth() -> None:
    """Torque mode -> position mode -> torque mode: no jump in joint torque or link velocity."""
    sim = JointSimulator(JointSimConfig(nonideal=NonIdealities.off()))
    for _ in range(200):
        sim.step(5.0)
    start = sim.true_theta_m
    for k in range(300):
        before = (sim.true_tau_J, sim.true_omega_l)
        sim.step_position(start + 1e-4 * k)
        if k == 0:
            assert abs(sim.true_tau_J - before[0]) < 1.0
            assert abs(sim.true_omega_l - before[1]) < 1e-3
    # the command whose eq. 4 motor torque equals the position loop's: (tau_m + Kp tau_J)/(1+Kp)
    kp = sim.gains.Kp
    tau = (sim.tau_d_applied + kp * sim.true_tau_J) / (1.0 + kp)
    before = (sim.true_tau_J, sim.true_omega_l)
    sim.step(tau)
    assert abs(sim.true_tau_J - before[0]) < 1.0
    assert abs(sim.true_omega_l - before[1]) < 1e-3
