"""Each non-ideality's signature against the paper's observations (Figs. 4, 6, 9, 10; Sec. II)."""

from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities
from lbrtrack.simulation import experiments as ex
from lbrtrack.simulation.config import HARMONIC_DRIVE_PERIOD

PAPER = NonIdealities.paper()


@pytest.fixture(scope="module")
def ripple_trace() -> ex.Trace:
    """Fig. 9: ramp 4 N m/s for 3.5 s, then zero (paper defaults, all effects on)."""
    return ex.ripple_ramp(JointSimConfig(), rate=4.0, ramp_time=3.5, total=4.5)


def test_ripple_grows_to_about_5_nm_and_persists_after_the_ramp(ripple_trace) -> None:
    during = ex.oscillation_amplitude(ripple_trace, 0.0, 3.5)
    after = ex.oscillation_amplitude(ripple_trace, 3.6, 4.2)
    assert 3.0 < during < 7.0  # "grow in magnitude up to 5 Nm"
    assert after > 1.5  # persists after tau_d has dropped to zero
    early = ex.oscillation_amplitude(ripple_trace, 0.0, 1.0)
    assert early < 0.5 * during  # grows as the joint speeds up


def test_ripple_has_the_configured_spatial_period(ripple_trace) -> None:
    assert ex.spatial_period(ripple_trace) == pytest.approx(HARMONIC_DRIVE_PERIOD, rel=0.03)


def test_ripple_frequency_rises_with_velocity(ripple_trace) -> None:
    vel, freq = ex.ripple_frequency_vs_velocity(ripple_trace, min_velocity=0.1)
    assert len(vel) >= 6
    assert np.corrcoef(vel, freq)[0, 1] > 0.95
    # fixed spatial frequency: f = v / period (within 10 % per window)
    np.testing.assert_allclose(freq * HARMONIC_DRIVE_PERIOD / vel, 1.0, atol=0.1)


def test_no_ripple_without_the_effect() -> None:
    cfg = JointSimConfig(nonideal=PAPER.without("ripple"))
    tr = ex.ripple_ramp(cfg, rate=4.0, ramp_time=3.5, total=3.5)
    assert ex.oscillation_amplitude(tr, 1.5, 3.5) < 0.5


@pytest.mark.parametrize("rate", [2.0, 5.0])
def test_stiction_deadzone_holds_torque_until_2_nm_error(rate: float) -> None:
    """Fig. 10: sensed torque stays zero until the command error reaches ~2 N m."""
    tr = ex.torque_ramp(JointSimConfig(), rate, duration=1.4 if rate == 2.0 else 0.8)
    assert ex.breakaway_error(tr) == pytest.approx(2.0, abs=0.25)
    before = tr.t < 0.9 * 2.0 / rate
    assert np.max(np.abs(tr["true_tau_J"][before])) < 0.1


def test_no_deadzone_without_motor_friction() -> None:
    tr = ex.torque_ramp(JointSimConfig(nonideal=PAPER.without("motor_friction")), 2.0, 0.5)
    assert ex.breakaway_error(tr) < 0.2


def test_slew_rate_limit_on_the_command() -> None:
    rate = PAPER.slew.rate
    sim = JointSimulator(JointSimConfig(nonideal=PAPER.only("slew")))
    applied = []
    for _ in range(8):
        sim.step(10.0)
        applied.append(sim.tau_d_applied)
    np.testing.assert_allclose(applied[:4], rate * 1e-3 * np.arange(1, 5))
    assert applied[-1] == 10.0
    off = JointSimulator(JointSimConfig(nonideal=NonIdealities.off()))
    off.step(10.0)
    assert off.tau_d_applied == 10.0


def test_link_friction_curve_fig4() -> None:
    """Stiction below the breakaway torque, then ``(tau - coulomb) / viscous`` at speed."""
    lf = PAPER.link_friction
    cfg = JointSimConfig(nonideal=PAPER.only("link_friction", "motor_friction"))
    curve = ex.friction_curve(cfg, np.array([-10.0, 0.8 * lf.static, 10.0]), settle=2.5)
    assert abs(curve.velocity[1]) < 1e-5  # stuck (Karnopp stiction)
    expected = (10.0 - lf.coulomb) / lf.viscous
    assert curve.velocity[2] == pytest.approx(expected, rel=0.02)
    assert curve.velocity[0] == pytest.approx(-expected, rel=0.02)
    # nonlinear: the slope at speed is the viscous term, not the linear model's bl
    assert lf.viscous < cfg.params.bl


def test_sensors_quantise_offset_noise_and_delay() -> None:
    st = PAPER.sensors
    cfg = JointSimConfig(nonideal=PAPER.only("sensors"))
    sim = JointSimulator(cfg, seed=1)
    true_th, true_tau, sensed_th, sensed_tau = [], [], [], []
    for k in range(3000):
        sim.step(5.0 * np.sin(2 * np.pi * 3 * k * 1e-3))
        true_th.append(sim.true_theta_m)
        true_tau.append(sim.true_tau_J)
        sensed_th.append(sim.theta_m)
        sensed_tau.append(sim.tau_J)
    d = st.delay_samples
    th = np.array(sensed_th[d:])
    counts = th / st.encoder_resolution
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    np.testing.assert_allclose(th, np.array(true_th[:-d]), atol=st.encoder_resolution / 2 + 1e-12)
    resid = np.array(sensed_tau[d:]) - np.array(true_tau[:-d])
    assert resid.mean() == pytest.approx(st.torque_offset, abs=0.01)
    assert resid.std() == pytest.approx(st.torque_noise, rel=0.1)


def test_motor_and_link_positions_differ_fig6() -> None:
    """Fig. 6: the FRI motor position is not the link; theta_m - tau_J/K recovers it."""
    cfg = JointSimConfig()
    tr = ex.link_motion(cfg)  # the fastest feasible square wave
    diff = np.max(np.abs(tr["theta_m"] - tr["true_theta_l"]))
    est = tr["theta_m"] - tr["tau_J"] / cfg.params.K
    est_err = np.max(np.abs(est - tr["delayed_theta_l"]))
    assert diff > 2e-3  # a few mrad: millimetres at the tip
    assert est_err < 0.05 * diff


def test_position_dependent_stiffness() -> None:
    """Clamped, the torque loop holds tau_J = tau_d; the deflection follows K(theta_m)."""
    sv = replace(PAPER.stiffness, enabled=True)
    on = replace(NonIdealities.off(), stiffness=sv)
    for ni, k_eff in ((on, 1.0 + sv.relative_amplitude), (NonIdealities.off(), 1.0)):
        sim = JointSimulator(JointSimConfig(nonideal=ni, environment="fixed"))
        for _ in range(1500):
            sim.step(10.0)
        defl = sim.true_theta_m - sim.true_theta_l
        assert sim.true_tau_J == pytest.approx(10.0, rel=1e-3)
        assert defl == pytest.approx(10.0 / (k_eff * sim.config.params.K), rel=2e-3)
