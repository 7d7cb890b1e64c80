"""The run-time controllers (eq. 11-14, model-based) against the ZOH-discretised Table I joint."""

import math

import numpy as np
import pytest

from lbrtrack.control.design import place_fsf_poles
from lbrtrack.control.gains import PAPER_FSF_POLES_HZ, PAPER_PD
from lbrtrack.control.runtime.factory import CONTROLLER_NAMES, make_controller
from lbrtrack.control.runtime.laws import FullStateFeedback, ModelBased, PDInertial
from lbrtrack.control.sampled import sampled_closed_loop_poles
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.model import PAPER_A1, describe_roots
from lbrtrack.trajectories import AccelSquareWave, MinimumJerk, Sinusoid

from .plant_helper import closed_loop_matrix, run_closed_loop


def _continuous(z: np.ndarray, dt: float = 1e-3) -> list:
    z = z[np.abs(z) > 1e-6]
    return describe_roots(np.log(z.astype(complex)) / dt)


def test_link_position_estimate_is_eq3():
    K = PAPER_A1.K
    ctrl = make_controller("pd", PAPER_A1)
    ref = Reference()
    for theta_m, tau_J, theta_l in ((0.1, 18.5, 0.1 - 18.5 / K), (0.0, -K * 0.002, 0.002)):
        state = ctrl.new_state()
        ctrl.step(state, 0.0, theta_m, tau_J, ref)
        assert state.theta_l_est == pytest.approx(theta_l)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_every_controller_tracks_a_minimum_jerk_move(name):
    ctrl = make_controller(name, PAPER_A1)
    traj = MinimumJerk(0.0, 0.3, 1.0, start=0.1)
    out, state = run_closed_loop(ctrl, traj, 2.5)
    err = out[1] - out[2]
    assert state.fault == 0
    assert abs(err[-1]) < 2e-5  # converged at rest
    assert np.max(np.abs(err)) < 1e-2  # PD: bl v / Cp = 5.6 mrad at the peak velocity
    # the eq. 3 estimate is the true link angle on the linear plant
    assert state.theta_l_est == pytest.approx(out[2, -1], abs=1e-9)


def test_pd_closed_loop_poles_match_the_paper_and_the_sampled_analysis():
    ctrl = PDInertial(params=PAPER_A1)
    phi = closed_loop_matrix(ctrl)
    mine = _continuous(np.linalg.eigvals(phi))
    ref = sampled_closed_loop_poles(PAPER_A1, PAPER_PD, delay_samples=0, derivative_cutoff_hz=50.0)
    for r in describe_roots(ref.s):
        assert min(abs(m.value - r.value) for m in mine) < 1e-3 * r.wn + 1e-6
    # the paper (Sec. V.A, continuous): 22.3 Hz zeta 0.64, 2.9 Hz zeta 0.687, 48.5 Hz real
    pair = [m for m in mine if m.value.imag > 1.0]
    hz = sorted((m.hz, m.zeta) for m in pair)
    assert hz[0][0] == pytest.approx(2.9, rel=0.05) and hz[0][1] == pytest.approx(0.687, abs=0.03)
    assert hz[1][0] == pytest.approx(22.3, rel=0.06) and hz[1][1] == pytest.approx(0.64, abs=0.05)


@pytest.mark.parametrize("poles", [PAPER_FSF_POLES_HZ, (11.5, 11.0, 7.5, 7.0)])
def test_fsf_closed_loop_matches_the_sampled_analysis(poles):
    gains = place_fsf_poles(PAPER_A1, poles)
    ctrl = FullStateFeedback(params=PAPER_A1, gains=gains)
    mine = _continuous(np.linalg.eigvals(closed_loop_matrix(ctrl)))
    ref = sampled_closed_loop_poles(PAPER_A1, gains, delay_samples=0, derivative_cutoff_hz=50.0)
    for r in describe_roots(ref.s):
        assert min(abs(m.value - r.value) for m in mine) < 1e-3 * r.wn + 1e-6
    assert all(m.value.real < 0 for m in mine)


def test_fsf_with_raw_differences_matches_the_sampled_analysis_at_10_khz():
    """Without the 50 Hz filter the table1 design's feedthrough (a4/(Jc Jl) ~ 2) leaves a pole
    at the Nyquist frequency on or outside the unit circle: the filter is not optional."""
    gains = place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ)
    dt = 1e-4
    ctrl = FullStateFeedback(
        params=PAPER_A1,
        gains=gains,
        dt=dt,
        velocity_cutoff_hz=math.inf,
        torque_rate_cutoff_hz=math.inf,
    )
    z = np.linalg.eigvals(closed_loop_matrix(ctrl, dt=dt))
    ref = sampled_closed_loop_poles(PAPER_A1, gains, sample_time=dt, derivative_cutoff_hz=None)
    for zr in ref.z:
        assert np.min(np.abs(z - zr)) < 1e-6
    assert np.max(np.abs(z)) > 0.999


def test_stiffness_feedforward_reduces_the_constant_acceleration_error():
    traj = AccelSquareWave(1.0, 0.5, start=0.1)
    errs = {}
    for name in ("pd", "pd-stiffness", "model-based"):
        out, _ = run_closed_loop(make_controller(name, PAPER_A1), traj, 2.4)
        errs[name] = np.max(np.abs(out[1] - out[2]))
    assert errs["pd-stiffness"] < 0.95 * errs["pd"]
    assert errs["model-based"] < 0.2 * errs["pd-stiffness"]


def test_model_based_inverts_the_linear_joint():
    """On the exact linear plant the feedforward alone nearly makes the error vanish."""
    ctrl = make_controller("model-based", PAPER_A1)
    traj = Sinusoid(0.2, 1.0, phase=-math.pi / 2, offset=0.2, duration=3.0)
    out, state = run_closed_loop(ctrl, traj, 3.0)
    err = np.abs(out[1] - out[2])[500:]
    pd, _ = run_closed_loop(make_controller("pd", PAPER_A1), traj, 3.0)
    assert np.max(err) < 0.01 * np.max(np.abs(pd[1] - pd[2])[500:])
    # feedback correction stays tiny compared with the feedforward
    assert abs(state.tau_d - state.tau_ff) < 0.05 * np.max(np.abs(out[3]))


def test_measurement_delay_compensation_uses_delayed_desired_states():
    ctrl = ModelBased(
        params=PAPER_A1, gains=place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ), measurement_delay=2
    )
    state = ctrl.new_state()
    ref = Reference()
    seen = []
    for k in range(6):
        ref.set(0.01 * k)
        ctrl.step(state, k * 1e-3, 0.0, 0.0, ref)
        seen.append(state.theta_m_des)
    assert seen[2:] == pytest.approx([0.0, 0.01, 0.02, 0.03])
    with pytest.raises(ParameterError):
        ModelBased(
            params=PAPER_A1,
            gains=place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ),
            measurement_delay=-1,
        )


def test_descriptions_are_immutable_and_validated():
    ctrl = make_controller("fsf", PAPER_A1)
    with pytest.raises(AttributeError):
        ctrl.Cp = 1.0
    with pytest.raises(ParameterError):
        make_controller("pid", PAPER_A1)
    with pytest.raises(ParameterError):
        PDInertial(params=PAPER_A1, gains="fast")
    with pytest.raises(ParameterError):
        PDInertial(params=PAPER_A1, velocity_cutoff_hz=-1.0)
    assert ctrl.describe()["gains"]["Cp"] == pytest.approx(ctrl.gains.Cp)
