"""The built-in position mode (Sec. II, Fig. 3; Sec. V's 0.003 rad reference)."""

import pytest

from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities
from lbrtrack.simulation import experiments as ex


def test_square_wave_link_error_of_the_paper_order() -> None:
    """Sec. V: the paper-like acceleration square wave gives ~0.003 rad link error."""
    cfg = JointSimConfig()
    wave = ex.square_wave(cfg.dt, acceleration=1.2, half_period=0.5, cycles=1)
    err = ex.position_mode_tracking_error(cfg, wave)
    assert 0.002 < err < 0.004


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
