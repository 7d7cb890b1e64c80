"""Ripple-compensation options of the run-time controllers: checks and the feedforward's value."""

import math

import pytest

from lbrtrack.control.runtime import ControllerSettings, make_controller
from lbrtrack.control.runtime.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import PAPER_A1
from lbrtrack.model.ripple import RippleModel

RIPPLE = RippleModel.single(1.8, 2.0 * math.pi / 320.0, 0.3)


def test_compensation_needs_a_model_and_a_known_mode():
    with pytest.raises(ParameterError, match="needs a 'ripple'"):
        make_controller("fsf", PAPER_A1, ControllerSettings(ripple_compensation="feedforward"))
    with pytest.raises(ParameterError, match="ripple_compensation"):
        make_controller(
            "pd", PAPER_A1, ControllerSettings(ripple=RIPPLE, ripple_compensation="notch")
        )
    with pytest.raises(ParameterError, match="ripple_delay"):
        make_controller(
            "pd",
            PAPER_A1,
            ControllerSettings(ripple=RIPPLE, ripple_compensation="feedforward", ripple_delay=-1),
        )


def test_feedforward_is_the_ripple_ahead_through_the_eq6_lag():
    ctrl = make_controller(
        "pd", PAPER_A1, ControllerSettings(ripple=RIPPLE, ripple_compensation="feedforward")
    )
    plain = make_controller("pd", PAPER_A1)
    s, p = ctrl.new_state(), plain.new_state()
    ref = Reference()
    w = 0.4  # rad/s: ripple at 20.4 Hz
    for k in range(400):
        th = w * k * 1e-3
        ref.pos, ref.vel = th, w
        a = ctrl.step(s, k * 1e-3, th, 0.0, ref)
        b = plain.step(p, k * 1e-3, th, 0.0, ref)
    omega = s.omega_m
    assert omega == pytest.approx(w, rel=1e-6)
    kk = 2.0 * math.pi / RIPPLE.period
    x = kk * omega * PAPER_A1.bc / PAPER_A1.K
    lead = th + omega * 1.5e-3
    expected = 1.8 * math.sin(kk * lead + 0.3 - math.atan(x)) / math.sqrt(1.0 + x * x)
    assert b - a == pytest.approx(expected, abs=1e-9)
    assert s.ripple_ff == pytest.approx(expected, abs=1e-9)
