"""Bad input never reaches tau_d: hold and report; torque and slew limits."""

import itertools
import math

import pytest

from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import CONTROLLER_NAMES, make_controller
from lbrtrack.control.runtime.limits import (
    FAULT_MEASUREMENT,
    FAULT_REF_ACCELERATION,
    FAULT_REF_NONFINITE,
    FAULT_REF_POSITION,
    FAULT_REF_VELOCITY,
    JointLimits,
    describe_fault,
)
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.model import PAPER_A1

BAD = [
    (Reference(math.nan), FAULT_REF_NONFINITE),
    (Reference(0.0, math.inf), FAULT_REF_NONFINITE),
    (Reference(0.0, 0.0, -math.inf), FAULT_REF_NONFINITE),
    (Reference(0.0, 0.0, 0.0, math.nan), FAULT_REF_NONFINITE),
    (Reference(3.5), FAULT_REF_POSITION),
    (Reference(0.0, -2.0), FAULT_REF_VELOCITY),
    (Reference(0.0, 0.0, 1e6), FAULT_REF_ACCELERATION),
]


def _settle(ctrl, state, theta_m=0.05, tau_J=0.0, n=50):
    ref = Reference(0.05)
    tau = 0.0
    for k in range(n):
        tau = ctrl.step(state, k * 1e-3, theta_m, tau_J, ref)
    return tau


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
@pytest.mark.parametrize("bad, code", BAD)
def test_bad_reference_holds_and_reports(name, bad, code):
    ctrl = make_controller(name, PAPER_A1)
    state = ctrl.new_state()
    tau_before = _settle(ctrl, state, theta_m=0.05, tau_J=1.0)
    tau = ctrl.step(state, 0.05, 0.05, 1.0, bad)
    assert math.isfinite(tau)
    assert state.fault & code
    assert state.bad_samples == 1
    # hold = the estimated link position (eq. 3) at the fault, at rest
    assert state.hold.pos == pytest.approx(0.05 - 1.0 / PAPER_A1.K)
    assert abs(tau - tau_before) <= ctrl.limits.torque_rate * ctrl.dt + 1e-9
    # latched: a good reference afterwards is still ignored until the fault is cleared
    for k in range(30):
        tau = ctrl.step(state, 0.051 + k * 1e-3, 0.05, 1.0, Reference(1.0, 0.5))
    assert state.fault & code
    assert abs(tau) < 25.0  # not the ~2000 N m the 1 rad reference would ask for
    ctrl.clear_fault(state)
    assert ctrl.step(state, 0.1, 0.05, 1.0, Reference(1.0, 0.5)) > tau
    assert describe_fault(code)


def test_nonfinite_measurement_uses_last_valid_sample_and_faults():
    ctrl = make_controller("fsf", PAPER_A1)
    state = ctrl.new_state()
    _settle(ctrl, state)
    omega = state.omega_m
    tau = ctrl.step(state, 0.1, math.nan, math.inf, Reference(0.05))
    assert math.isfinite(tau)
    assert state.fault == FAULT_MEASUREMENT
    assert state.omega_m == omega
    assert state.theta_m_prev == 0.05


def test_torque_is_clamped_and_slew_limited():
    limits = JointLimits(torque=50.0, torque_rate=5000.0)
    ctrl = make_controller("pd", PAPER_A1, ControllerSettings(limits=limits))
    state = ctrl.new_state()
    taus = [ctrl.step(state, k * 1e-3, 0.0, 0.0, Reference(0.5)) for k in range(20)]
    assert taus[0] == pytest.approx(5.0)  # 5000 N m/s * 1 ms from zero
    assert all(b - a <= 5.0 + 1e-9 for a, b in itertools.pairwise(taus))
    assert max(taus) == pytest.approx(50.0)
    default = make_controller("pd", PAPER_A1)
    state = default.new_state()
    taus = [default.step(state, k * 1e-3, 0.0, 0.0, Reference(1.0)) for k in range(100)]
    assert max(taus) == pytest.approx(320.0)  # iiwa 14 A1 limit


@pytest.mark.parametrize("field", ["torque", "torque_rate", "position", "velocity"])
def test_limits_must_be_positive(field):
    with pytest.raises(ParameterError):
        JointLimits(**{field: 0.0})
