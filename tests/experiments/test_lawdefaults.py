"""``experiment tracking``'s per-law defaults (``lbrtrack.experiments.lawdefaults``): the robust
design is placed exactly in z with the margins, the options reach the laws, and on A1 the
goals and the order of the laws hold with a parameter 20 % off (the worst cases of
``benchmarks/robustness_tracking.py --defaults``)."""

from __future__ import annotations

import numpy as np
import pytest

from lbrtrack.cli.feedforwardargs import RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ
from lbrtrack.control.design import poles_hz_to_s
from lbrtrack.control.fsf import ROBUST_POLES_HZ, fsf_design
from lbrtrack.control.runtime.feedforward import Feedforward
from lbrtrack.control.zdesign import sampled_loop_report
from lbrtrack.errors import ParameterError
from lbrtrack.experiments import EXPERIMENT_CONTROLLERS, OpticalTracker, run_tracking
from lbrtrack.experiments.lawdefaults import (
    LAW_FEEDFORWARD,
    MAX_STIFF_CP_PER_K,
    joint_pole_scale,
    robust_design,
    tracking_law_options,
)
from lbrtrack.experiments.ripple_compensation import identify_simulated_ripple
from lbrtrack.model.params import PAPER_A1
from lbrtrack.simulation import NonIdealities
from lbrtrack.simulation.arm import ARM_PARAMS
from lbrtrack.simulation.config import JointSimConfig
from lbrtrack.trajectories import AccelSquareWave


def test_robust_design_places_its_poles_in_z_with_the_margins():
    d = robust_design(PAPER_A1)
    assert d.poles_hz == d.requested_poles_hz == ROBUST_POLES_HZ
    assert d.gains.Cp == pytest.approx(17486, rel=1e-3)
    report = sampled_loop_report(PAPER_A1, d.gains)
    assert report.meets(gain_margin_db=6.0, phase_margin_deg=35.0, delay_margin_samples=2.0)
    assert report.gain_margin_db == pytest.approx(9.16, abs=0.02)
    assert report.stable
    for z in np.exp(poles_hz_to_s(ROBUST_POLES_HZ) * 1e-3):
        # every asked pole where asked: within 1 % of its distance from z = 1 (as s)
        assert np.min(np.abs(report.z - z)) < 0.01 * abs(np.log(z))


def test_robust_design_on_the_arm_joints_keeps_the_margins_and_scales_to_the_joint():
    """A1 keeps the set validated on A1; sim-A2..A7 take its dominant pair scaled to the joint
    (``joint_scaled_design``: never beyond the joint's K/Jl scale), placed exactly, with
    Cp <= K and the margins."""
    for i, p in enumerate(ARM_PARAMS):
        d = robust_design(p)
        report = sampled_loop_report(p, d.gains)
        assert report.meets(gain_margin_db=6.0, phase_margin_deg=35.0, delay_margin_samples=2.0)
        assert d.poles_hz == d.requested_poles_hz, p.name
        if i == 0:
            assert d.poles_hz == ROBUST_POLES_HZ
            continue
        assert d.gains.Cp <= MAX_STIFF_CP_PER_K * p.K, p.name
        k = abs(d.poles_hz[0]) / abs(ROBUST_POLES_HZ[0])
        assert 1.0 < k <= joint_pole_scale(p) + 1e-9, p.name
        for z in np.exp(poles_hz_to_s(d.poles_hz) * 1e-3):
            assert np.min(np.abs(report.z - z)) < 0.01 * abs(np.log(z)), p.name
    # sim-A7: about 20 Hz (A1's 9 Hz x 2.25 of its 3.87), Cp 0.41 K
    a7 = robust_design(ARM_PARAMS[6])
    assert abs(a7.poles_hz[0]) == pytest.approx(20.28, abs=0.05)
    assert a7.gains.Cp / ARM_PARAMS[6].K == pytest.approx(0.407, abs=0.005)


def test_law_options_reach_each_law_and_a_design_asked_wins():
    opts = tracking_law_options(PAPER_A1)
    assert {k: v["feedforward"] for k, v in opts.items()} == LAW_FEEDFORWARD
    assert opts["model-based"]["design"].gains == robust_design(PAPER_A1).gains
    asked = fsf_design(PAPER_A1)
    assert tracking_law_options(PAPER_A1, design=asked)["model-based"]["design"] is asked
    with pytest.raises(ParameterError, match="law_options: unknown controller"):
        run_tracking(
            ("fsf",),
            AccelSquareWave(1.2, 0.2, start=0.1),
            JointSimConfig(params=PAPER_A1),
            law_options={"fsf-slow": {}},
        )


@pytest.fixture(scope="module")
def nominal():
    return JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.paper())


@pytest.mark.parametrize("case", [None, ("Jl", 0.8), ("Jl", 1.2), ("K", 0.8), ("K", 1.2)])
def test_goals_and_order_hold_with_a_parameter_20_percent_off(nominal, case):
    """Designed on the nominal joint, run on the joint with one parameter off (the cases that
    broke the shared defaults: Jl -20 % model-based 0.235x, Jl +20 % and K -20 % reordered)."""
    params = PAPER_A1 if case is None else PAPER_A1.scaled(**{case[0]: case[1]})
    cfg = JointSimConfig(params=params, nonideal=nominal.nonideal)
    p = nominal.observable_params()
    ripple = identify_simulated_ripple(nominal, seed=0).model
    from lbrtrack.control.runtime import ControllerSettings
    from lbrtrack.control.runtime.factory import make_controller
    from lbrtrack.experiments.runner import friction_from_simulation, run_controller

    base = ControllerSettings(
        friction=friction_from_simulation(nominal),
        measurement_delay=1,
        ripple=ripple,
        ripple_compensation="feedforward",
        feedforward=Feedforward.MODEL_FOLLOWING,
        following_poles_hz=RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ,
    )
    per_law = tracking_law_options(p)
    traj = AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)
    err = {}
    for name in EXPERIMENT_CONTROLLERS:
        ctrl = (
            name
            if name == "position-mode"
            else make_controller(name, p, base.updated(per_law[name]))
        )
        m = run_controller(ctrl, traj, cfg, tracker=OpticalTracker()).metrics
        assert m.faults == 0, name
        err[name] = m.max_error
    pm = err["position-mode"]
    assert err["fsf"] <= 0.33 * pm
    assert err["fsf-aggressive"] <= 0.25 * pm
    assert err["model-based"] <= 0.2 * pm
    order = ("model-based", "fsf-aggressive", "fsf", "position-mode", "pd-stiffness", "pd")
    assert sorted(err, key=err.get) == list(order)
