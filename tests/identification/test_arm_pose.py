"""The linear prediction of a joint's identification on the held coupled arm."""

from __future__ import annotations

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.identification.arm_pose import (
    ArmHold,
    held_arm_response,
    hold_spectral_radius,
    predict_pose_identification,
)
from lbrtrack.identification.response import zoh_response
from lbrtrack.simulation import ARM_PARAMS

#: The iiwa 14's M(q) diagonal at the tracking start pose, without coupling (kg m^2).
DIAGONAL = np.diag([2.161, 2.917, 0.769, 0.721, 0.020, 0.010, 0.0005])


def test_a_decoupled_arm_with_locked_motors_is_the_single_joint() -> None:
    # no off-diagonal M: the excited joint is exactly Table I with Jl = M_ii, whatever the hold
    f = np.linspace(0.5, 50.0, 60)
    for hold in (None, ArmHold.scaled(ARM_PARAMS, 11.1, 1.04)):
        H = held_arm_response(ARM_PARAMS, DIAGONAL, 3, f, hold, delay=1)
        params = ARM_PARAMS[3].scaled(Jl=DIAGONAL[3, 3] / ARM_PARAMS[3].Jl)
        assert np.allclose(H, zoh_response(params, f, 1e-3, "free", 1), rtol=1e-6)
    fit = predict_pose_identification(ARM_PARAMS, DIAGONAL, 0, None)
    assert fit.jl_expected == pytest.approx(2.161, rel=1e-3)
    k_fit = fit.params.K
    assert k_fit == pytest.approx(18500.0, rel=1e-3)  # A1's K


def test_one_gain_pair_on_every_motor_is_unstable_on_the_wrist() -> None:
    uniform = ArmHold.uniform(5000.0, 150.0)
    scaled = ArmHold.scaled(ARM_PARAMS, 11.1, 1.04)
    assert scaled.stiffness[0] == pytest.approx(5000.0, rel=0.01)  # A1-A4 as before
    assert scaled.damping[0] == pytest.approx(150.0, rel=0.01)
    assert hold_spectral_radius(ARM_PARAMS, DIAGONAL, 0, uniform) > 1.5
    assert hold_spectral_radius(ARM_PARAMS, DIAGONAL, 0, scaled) < 1.0
    with pytest.raises(ParameterError, match="stiffness"):
        ArmHold((1.0,) * 6, (0.0,) * 7)
