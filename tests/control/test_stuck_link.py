"""FSF pole sets must leave the loop stable when the link sticks (sim-A7's standstill hunting)."""

from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.control.design import place_fsf_poles
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.gains import PAPER_FSF_AGGRESSIVE_POLES_HZ, PAPER_FSF_POLES_HZ
from lbrtrack.control.runtime.factory import (
    STUCK_LINK_STIFFNESS_FRACTION,
    ControllerSettings,
    fsf_poles_for,
    make_controller,
    stuck_link_stiffness,
)
from lbrtrack.control.runtime.limits import IIWA14_LIMITS
from lbrtrack.control.sampled import sampled_closed_loop_poles
from lbrtrack.core.reference import Reference
from lbrtrack.errors import DesignError
from lbrtrack.model import PAPER_A1
from lbrtrack.simulation import ARM_PARAMS, JointSimulator, default_arm_configs
from lbrtrack.trajectories import MinimumJerk

A7 = ARM_PARAMS[6]


def _stuck_poles(params, gains, delay_samples=1):
    """Sampled loop with the link held: the clamped joint with an environment 1000x stiffer."""
    held = replace(params, Jl_fixed=params.Jl, Ke=1e3 * params.K)
    return sampled_closed_loop_poles(held, gains, delay_samples=delay_samples, env="fixed")


@pytest.mark.parametrize("poles", [PAPER_FSF_POLES_HZ, PAPER_FSF_AGGRESSIVE_POLES_HZ])
def test_ideal_derivative_placement_keeps_the_papers_poles_on_a1_to_a6(poles):
    for p in ARM_PARAMS[:6]:
        assert fsf_poles_for(p, poles, derivative_cutoff_hz=None) == poles
    gains = make_controller("fsf", PAPER_A1, ControllerSettings(design_cutoff_hz=None)).gains
    assert gains == place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ)


@pytest.mark.parametrize(
    ("poles", "steps"),
    [
        (PAPER_FSF_POLES_HZ, (0, 0, 0, 0, 19, 37, 74)),
        (PAPER_FSF_AGGRESSIVE_POLES_HZ, (0, 0, 0, 0, 8, 26, 64)),
    ],
)
def test_filter_aware_design_scales_a5_to_a7(poles, steps):
    # the filter-aware placement needs more negative Ct (A1: -0.474 instead of +0.143), so
    # the lighter wrist joints need faster poles to keep the held loop stiff
    for p, n in zip(ARM_PARAMS, steps, strict=True):
        placed = fsf_poles_for(p, poles, method="filter-aware")
        assert placed == pytest.approx(tuple(1.01**n * f for f in poles))
        g = place_fsf_poles(p, placed, derivative_cutoff_hz=50.0)
        assert stuck_link_stiffness(p, g) >= STUCK_LINK_STIFFNESS_FRACTION * p.K
        assert sampled_closed_loop_poles(p, g, delay_samples=1).stable
    gains = make_controller("fsf", PAPER_A1, ControllerSettings(design_method="filter-aware")).gains
    assert gains == place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ, derivative_cutoff_hz=50.0)


def test_stuck_link_stiffness_predicts_the_held_loop():
    # A1: Cp = 4437, Ct = 0.143 -> 25585 N m/rad; the held loop is stable
    g1 = place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ)
    assert stuck_link_stiffness(PAPER_A1, g1) == pytest.approx(4437.4 + 1.1431 * 18500, rel=1e-3)
    assert _stuck_poles(PAPER_A1, g1).stable
    # sim-A7 (41 Hz torque loop, Jl < Jc): the paper's poles need Ct = -1.58 -> -1545 N m/rad,
    # a real pole outside the unit circle once the link is held (free loop: stable)
    g7 = place_fsf_poles(A7, PAPER_FSF_POLES_HZ)
    assert g7.Ct == pytest.approx(-1.58, abs=0.01)
    assert stuck_link_stiffness(A7, g7) == pytest.approx(-1545, rel=0.01)
    assert sampled_closed_loop_poles(A7, g7, delay_samples=1).stable
    held = _stuck_poles(A7, g7)
    worst = held.z[np.argmax(np.abs(held.z))]
    assert abs(worst.imag) < 1e-9 and 1.01 < worst.real < 1.03


def test_a7_poles_are_scaled_until_the_held_loop_is_stiff():
    poles = fsf_poles_for(A7, PAPER_FSF_POLES_HZ, derivative_cutoff_hz=None)
    scale = poles[0] / PAPER_FSF_POLES_HZ[0]
    assert scale == pytest.approx(1.01**12)
    assert poles == pytest.approx(tuple(scale * f for f in PAPER_FSF_POLES_HZ))
    g = place_fsf_poles(A7, poles)
    assert stuck_link_stiffness(A7, g) >= STUCK_LINK_STIFFNESS_FRACTION * A7.K
    assert 1.0 + g.Ct > 0.0  # the held loop stays stable for any true K
    assert _stuck_poles(A7, g).stable
    assert sampled_closed_loop_poles(A7, g, delay_samples=1).stable
    assert make_controller("fsf", A7, ControllerSettings(design_cutoff_hz=None)).gains == g
    unchecked = make_controller(
        "fsf", A7, ControllerSettings(design_cutoff_hz=None, stuck_link_fraction=None)
    ).gains
    assert unchecked == place_fsf_poles(A7, PAPER_FSF_POLES_HZ)


def test_no_scale_up_to_the_cap_is_refused():
    # the paper's design model on sim-A6 stays negative-stiffness up to 1.3x
    with pytest.raises(DesignError, match=r"sim-A6.*stuck-link"):
        fsf_poles_for(ARM_PARAMS[5], PAPER_FSF_POLES_HZ, model="paper", derivative_cutoff_hz=None)


def _rest_error_a7(**kwargs) -> np.ndarray:
    """Link error (rad) of sim-A7 from 1.5 s to 3 s after a 0.35 rad minimum-jerk move."""
    ctrl = make_controller("fsf", A7, ControllerSettings(limits=IIWA14_LIMITS[6], **kwargs))
    state = ctrl.new_state()
    move = MinimumJerk(0.0, 0.35, 0.8, start=0.1)
    sim = JointSimulator(default_arm_configs()[6], seed=6000)
    sim.reset(0.0)
    ref = Reference()
    err = []
    for k in range(3000):
        t = k * 1e-3
        move.sample(t, ref)
        sim.step(ctrl.step(state, t, sim.theta_m, sim.tau_J, ref))
        if k >= 1500:
            err.append(sim.true_theta_l - 0.35)
    assert state.fault == 0
    return np.array(err)


def test_a7_no_longer_hunts_at_rest():
    hunting = _rest_error_a7(stuck_link_fraction=None, design_method="filter-aware")
    assert np.ptp(hunting) > 5e-3  # stick-slip limit cycle with the paper's poles
    settled = _rest_error_a7(design_method="filter-aware")
    assert np.max(np.abs(settled)) < 2e-3
    assert np.ptp(settled) < 2e-3  # measured 0.83 mrad (hunting: 13.9 mrad)


def test_a7_default_sampled_design_settles_without_scaling():
    # the sampled default leaves sim-A7's stuck-link stiffness above 0.25 K unscaled
    assert fsf_poles_for(A7, fsf_design(A7).requested_poles_hz) == fsf_design(A7).poles_hz
    settled = _rest_error_a7()
    assert np.max(np.abs(settled)) < 2e-3
    assert np.ptp(settled) < 2e-3  # measured 0.67 mrad, still settling (hunting: 13.9 mrad)
