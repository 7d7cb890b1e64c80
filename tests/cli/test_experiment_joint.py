"""``experiment tracking --joint``: the simulated arm's joints A1-A7 (their parameters and their
drive-scaled non-idealities), refused beside ``--params``; the ripple identified on each
joint from a ramp scaled to it."""

from __future__ import annotations

import json

import pytest

from lbrtrack.cli.main import main
from lbrtrack.simulation.arm import ARM_PARAMS

SHORT = ["experiment", "tracking", "--half-period", "0.2", "--json"]


def test_a_joint_of_the_arm_runs_on_its_own_parameters(capsys):
    assert main([*SHORT, "--joint", "A3", "--controllers", "fsf,position-mode"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["joint"] == "A3"
    a3 = ARM_PARAMS[2]
    # the design placed on sim-A3, its dominant pair scaled to the joint (6.77 Hz against A1's
    # 5 Hz: Cp 2734 against A1's 6538), the ripple identified on it
    assert out["gains"]["fsf"]["Cp"] == pytest.approx(2734, rel=2e-3)
    dominant = complex(*out["law_designs"]["fsf"]["poles_hz"][0])
    assert abs(dominant) == pytest.approx(6.77, abs=0.01)  # Hz, A1's 5 Hz x 1.35
    assert out["design"]["joint"] == a3.name
    assert out["ripple"]["model"]["amplitude"][0] == pytest.approx(0.97, abs=0.05)  # 0.55 x A1
    c = out["controllers"]
    assert c["fsf"]["faults"] == 0 and c["fsf"]["max_error"] < c["position-mode"]["max_error"]


def test_joint_and_params_together_are_refused(capsys):
    assert main([*SHORT, "--joint", "A2", "--params", "joint.toml"]) == 2
    assert "--joint and --params name the joint twice" in capsys.readouterr().err
    assert main(["experiment", "tracking", "--joint", "A9"]) == 2
    assert "argument --joint: invalid choice: 'A9'" in capsys.readouterr().err


def test_a7s_ripple_is_identified_from_a_ramp_scaled_to_it(capsys):
    """A1's ramp torque levels spin sim-A7 past the ramp's 2 rad/s bound before 200 samples
    are fitted; the ramp scaled to the joint holds A1's speeds and identifies its ripple
    (1.35 N m on the motor, 0.27 N m referred to tau_d) within 3 %."""
    assert main([*SHORT, "--joint", "A7", "--controllers", "pd,position-mode"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ripple_compensation"] == "feedforward"
    assert out["ripple"]["model"]["amplitude"][0] == pytest.approx(0.27, rel=0.03)
    assert out["controllers"]["pd"]["description"]["ripple_compensation"] == "feedforward"
