"""``experiment tracking`` on the light wrist joints: the ripple identified from a ramp scaled to
the joint, the fsf, fsf-aggressive and model-based designs scaled to the joint by one rule
(``lbrtrack.experiments.lawdefaults.joint_scaled_design``), and the goals (max link error
against the position mode: fsf <= 0.33x, fsf-aggressive <= 0.25x, model-based <= 0.2x) on
sim-A6 and sim-A7, lockstep simulated time."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lbrtrack.cli.main import main
from lbrtrack.control.design import poles_hz_to_s
from lbrtrack.control.fsf import DEFAULT_AGGRESSIVE_POLES_HZ, DEFAULT_POLES_HZ
from lbrtrack.control.zdesign import sampled_loop_report
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.lawdefaults import (
    MAX_STIFF_CP_PER_K,
    design_scale,
    joint_pole_scale,
    joint_scaled_design,
)
from lbrtrack.experiments.ripple_compensation import (
    RAMP_LEVELS,
    identify_simulated_ripple,
    joint_ramp_levels,
    joint_ramp_speeds,
    simulated_ripple_ramp,
)
from lbrtrack.identification.ripple import identify_ripple
from lbrtrack.simulation.arm import ARM_PARAMS, default_arm_configs

CONFIGS = default_arm_configs()
#: The hidden torque loop's 1 + Kp (the simulator's Kp = 4): the motor ripple referred to tau_d.
ONE_PLUS_KP = 5.0


def test_the_ramp_is_a1s_on_a1_and_scaled_to_each_joints_friction():
    assert joint_ramp_levels(CONFIGS[0]) == RAMP_LEVELS  # bit for bit: A1's figures unchanged
    v = joint_ramp_speeds(CONFIGS[0])
    assert v == pytest.approx(((4.0 - 2.0) / 15.0, (8.0 - 2.0) / 15.0), rel=1e-12)
    for c in CONFIGS[1:]:
        lf = c.nonideal.link_friction
        want = tuple(lf.coulomb + lf.viscous * s for s in v)  # the joint's c + b v at A1's speeds
        assert joint_ramp_levels(c) == pytest.approx(want, rel=1e-12), c.params.name
    # sim-A6: 0.68 and 0.84 N m (A1's 4 and 8 N m would run it at 5.7 and 12 rad/s)
    assert joint_ramp_levels(CONFIGS[5]) == pytest.approx((0.68, 0.84), rel=1e-9)


@pytest.mark.parametrize("index", [4, 6])
def test_the_scaled_ramp_identifies_the_light_joints_ripple(index):
    """sim-A5 and sim-A7 stick below the breakaway at their slow level: the ramp holds A1's
    speeds by a slow speed loop and the fit finds the simulator's ripple within 4 % and
    0.05 rad (with A1's levels: sim-A7 refused, too few slow samples)."""
    c = CONFIGS[index]
    model = identify_simulated_ripple(c).model
    assert model.amplitude[0] == pytest.approx(c.nonideal.ripple.amplitude / ONE_PLUS_KP, rel=0.04)
    assert abs(model.phase[0] - c.nonideal.ripple.phase) < 0.05
    assert max(model.amplitude[1:]) < 0.05 * model.amplitude[0]
    if index == 6:
        log = simulated_ripple_ramp(c, levels=RAMP_LEVELS)
        with pytest.raises(ParameterError, match=r"move faster than 0\.02 rad/s; need >= 200"):
            identify_ripple(log, c.observable_params())


def test_a1s_levels_misidentify_sim_a6s_ripple():
    """At A1's torque levels sim-A6 runs at up to 2.2 rad/s (the ripple past 100 Hz): the fit's
    phase is off by more than 1 rad (the compensation then made fsf worse, 2.82 against 2.01
    mrad); the scaled ramp's within 0.05 rad."""
    c = CONFIGS[5]
    fit = identify_ripple(simulated_ripple_ramp(c, levels=RAMP_LEVELS), c.observable_params())
    assert abs(fit.model.phase[0]) > 1.0
    assert abs(identify_simulated_ripple(c).model.phase[0]) < 0.05


@pytest.mark.parametrize("aggressive", [False, True])
def test_joint_scaled_designs_keep_the_margins_on_every_joint(aggressive):
    default = DEFAULT_AGGRESSIVE_POLES_HZ if aggressive else DEFAULT_POLES_HZ
    assert joint_scaled_design(ARM_PARAMS[0], aggressive=aggressive) is None  # A1: the default
    for p in ARM_PARAMS[1:]:
        d = joint_scaled_design(p, aggressive=aggressive)
        assert d is not None, p.name
        k = design_scale(d, aggressive=aggressive)
        assert 1.0 < k <= joint_pole_scale(p) + 1e-9, p.name
        assert d.poles_hz == d.requested_poles_hz
        assert d.poles_hz[0] == pytest.approx(complex(default[0]) * k, rel=1e-12)  # same zeta
        assert d.gains.Cp <= MAX_STIFF_CP_PER_K * p.K, p.name
        report = sampled_loop_report(p, d.gains)
        assert report.meets(gain_margin_db=6.0, phase_margin_deg=35.0, delay_margin_samples=2.0)
        for z in np.exp(poles_hz_to_s(d.poles_hz) * 1e-3):
            assert np.min(np.abs(report.z - z)) < 0.01 * abs(np.log(z)), p.name
    assert joint_pole_scale(ARM_PARAMS[6]) == pytest.approx(3.873, abs=1e-3)


def _run(capsys, joint: str, *extra: str) -> dict[str, float]:
    """Each law's max link error over the position mode's, per-law defaults (``--json``)."""
    assert main(["experiment", "tracking", "--joint", joint, "--json", *extra]) == 0
    c = json.loads(capsys.readouterr().out)["controllers"]
    for name, m in c.items():
        assert m["faults"] == 0 and m["outcome"] == [], name
    pm = c["position-mode"]["max_error"]
    return {name: m["max_error"] / pm for name, m in c.items()}


GOALS = {"fsf": 0.33, "fsf-aggressive": 0.25, "model-based": 0.2}


def test_goals_on_sim_a6_and_the_compensation_helps(capsys):
    """Sec. V square wave on sim-A6: fsf 0.089x, fsf-aggressive 0.054x, model-based 0.064x
    the position mode (shared designs and A1's ramp: 0.991x, 0.543x, 0.194x), each better
    with the ripple compensated than without."""
    laws = "fsf,fsf-aggressive,model-based,position-mode"
    got = _run(capsys, "A6", "--controllers", laws)
    none = _run(capsys, "A6", "--controllers", laws, "--ripple-compensation", "none")
    want = {"fsf": 0.089, "fsf-aggressive": 0.054, "model-based": 0.064}
    for law, goal in GOALS.items():
        assert got[law] <= goal, law
        assert got[law] == pytest.approx(want[law], abs=0.01), law
        assert got[law] < none[law], law


def test_goals_on_sim_a7_every_law_clean(capsys):
    """sim-A7, the lightest link: every law runs clean (pd with its gains carried over by motor
    inertia; A1's gains saturated pd-stiffness there once the ripple was compensated) and the
    goals hold: fsf 0.112x, fsf-aggressive 0.073x, model-based 0.099x (before 3.0x, 1.46x,
    0.204x)."""
    got = _run(capsys, "A7")
    for law, goal in GOALS.items():
        assert got[law] <= goal, law
    assert got["fsf"] == pytest.approx(0.112, abs=0.01)
    assert got["pd"] < 1.0 and got["pd-stiffness"] < 1.0
