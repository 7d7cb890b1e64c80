"""The filtered backward difference (Sec. V.A: 50 Hz cut-off) and its use in the controllers."""

import math

import numpy as np
import pytest

from lbrtrack.control.filters import DerivativeFilter, lowpass_alpha
from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.model import PAPER_A1


def test_ramp_derivative_converges_to_slope():
    f = DerivativeFilter(50.0, 1e-3)
    s = f.new_state()
    out = [f.step(s, 0.3 * k * 1e-3) for k in range(200)]
    assert out[0] == 0.0
    assert out[-1] == pytest.approx(0.3, rel=1e-9)
    # first-order lag: after one time constant (3.2 ms) ~63 % of the slope
    assert 0.5 * 0.3 < out[4] < 0.8 * 0.3


@pytest.mark.parametrize("freq, expected", [(5.0, 0.995), (50.0, 1 / math.sqrt(2)), (200.0, 0.24)])
def test_gain_against_true_derivative(freq, expected):
    dt = 1e-3
    f = DerivativeFilter(50.0, dt)
    s = f.new_state()
    t = np.arange(4000) * dt
    y = np.array([f.step(s, math.sin(2 * math.pi * freq * tk)) for tk in t])
    tail = y[2000:]
    gain = np.max(np.abs(tail)) / (2 * math.pi * freq)
    # discrete backward difference: within 12 % of the continuous first-order low-pass
    assert gain == pytest.approx(expected, rel=0.12)


def test_infinite_cutoff_is_raw_backward_difference():
    assert lowpass_alpha(math.inf, 1e-3) == 1.0
    f = DerivativeFilter(math.inf, 1e-3)
    s = f.new_state()
    f.step(s, 1.0)
    assert f.step(s, 1.002) == pytest.approx(2.0)


@pytest.mark.parametrize("cutoff, dt", [(0.0, 1e-3), (-5.0, 1e-3), (math.nan, 1e-3), (50.0, 0.0)])
def test_bad_filter_settings_are_refused(cutoff, dt):
    with pytest.raises(ParameterError):
        DerivativeFilter(cutoff, dt)


def test_controller_inline_filters_match_reference_filter():
    ctrl = make_controller(
        "pd", PAPER_A1, ControllerSettings(velocity_cutoff_hz=30.0, torque_rate_cutoff_hz=80.0)
    )
    state = ctrl.new_state()
    fv = DerivativeFilter(30.0, 1e-3)
    ft = DerivativeFilter(80.0, 1e-3)
    sv, st = fv.new_state(), ft.new_state()
    ref = Reference()
    rng = np.random.default_rng(1)
    for k in range(300):
        theta = 0.01 * math.sin(0.05 * k) + 1e-5 * rng.normal()
        tau = 3.0 * math.cos(0.03 * k)
        ctrl.step(state, k * 1e-3, theta, tau, ref)
        assert state.omega_m == pytest.approx(fv.step(sv, theta), abs=1e-12)
        assert state.tau_J_dot == pytest.approx(ft.step(st, tau), abs=1e-9)
