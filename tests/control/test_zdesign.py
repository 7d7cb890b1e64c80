"""The sampled-loop design chain: z-placement, bounded other poles, margins, LQ, prediction."""

import math
from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.control.design import pole_pair_hz, poles_hz_to_s
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.gains import PAPER_FSF_AGGRESSIVE_POLES_HZ, PAPER_FSF_POLES_HZ, FSFGains
from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.control.sampled import sampled_closed_loop_poles, sampled_loop_gain
from lbrtrack.control.zdesign import (
    LQRWeights,
    augmented_loop,
    lq_cost,
    lqr_sampled,
    place_sampled,
    sampled_loop_report,
)
from lbrtrack.errors import DesignError
from lbrtrack.experiments.prediction import predicted_tracking, sec5_reference
from lbrtrack.experiments.runner import run_controller
from lbrtrack.model import PAPER_A1
from lbrtrack.simulation import ARM_PARAMS, NonIdealities
from lbrtrack.simulation.config import JointSimConfig, Sensors

T = 1e-3

REQUESTS = [
    PAPER_FSF_POLES_HZ,
    PAPER_FSF_AGGRESSIVE_POLES_HZ,
    (*pole_pair_hz(8.0, 0.5), *pole_pair_hz(120.0, 0.6)),
    (*pole_pair_hz(6.0, 0.7), 30.0, 35.0),
    (14.0, 15.0, 18.0, 19.0),
]


def _nearest_rel_error(got_s: np.ndarray, asked_s: np.ndarray) -> float:
    return max(float(np.min(np.abs(got_s - a)) / abs(a)) for a in asked_s)


@pytest.mark.parametrize("poles", REQUESTS)
@pytest.mark.parametrize("delay", [0, 1, 2])
def test_sampled_loop_has_the_asked_poles(poles, delay):
    gains, z = place_sampled(PAPER_A1, poles, delay_samples=delay, bound_other_poles=False)
    # recomputed on the independent minimal loop of lbrtrack.control.sampled
    check = sampled_closed_loop_poles(PAPER_A1, gains, delay_samples=delay)
    asked = poles_hz_to_s(poles)
    assert _nearest_rel_error(check.s, asked) < 1e-6  # the asked 1 % holds with room
    # the minimal loop has 4 + 1 + delay poles: the four asked and 1 + delay others
    assert len(check.z) == 5 + delay
    assert np.allclose(np.sort_complex(z), np.sort_complex(check.z), atol=1e-9)


@pytest.mark.parametrize("params", [PAPER_A1, *ARM_PARAMS[1:]], ids=lambda p: p.name)
def test_placement_on_every_joint(params):
    poles = (*pole_pair_hz(8.0, 0.5), *pole_pair_hz(120.0, 0.6))
    gains, _ = place_sampled(params, poles)
    check = sampled_closed_loop_poles(params, gains, delay_samples=1)
    assert check.stable
    assert _nearest_rel_error(check.s, poles_hz_to_s(poles)) < 0.01


def test_unplaced_poles_are_bounded_and_a_request_breaking_the_bound_is_refused():
    # 8@0.5 with a 130 Hz pair leaves an unplaced pole outside the unit circle
    with pytest.raises(DesignError, match=r"other pole\(s\).*z=1\.02"):
        place_sampled(PAPER_A1, (*pole_pair_hz(8.0, 0.5), *pole_pair_hz(130.0, 0.6)))
    # without the bound the same gains are returned, and the loop is unstable
    gains, z = place_sampled(
        PAPER_A1, (*pole_pair_hz(8.0, 0.5), *pole_pair_hz(130.0, 0.6)), bound_other_poles=False
    )
    assert np.max(np.abs(z)) > 1.0
    assert not sampled_closed_loop_poles(PAPER_A1, gains, delay_samples=1).stable


def test_bad_requests_are_refused():
    with pytest.raises(DesignError, match="Nyquist"):
        place_sampled(PAPER_A1, (9.5, 9.0, 7.5, 600.0), bound_other_poles=False)
    with pytest.raises(DesignError):
        place_sampled(PAPER_A1, (9.5, 9.0, 7.5))
    with pytest.raises(DesignError, match="delay"):
        augmented_loop(PAPER_A1, delay_samples=-1)


@pytest.mark.parametrize("method", ["sampled", "filter-aware", "ideal-derivative"])
def test_margins_agree_with_python_control_on_the_same_loop(method):
    import control

    gains = fsf_design(PAPER_A1, method=method).gains
    report = sampled_loop_report(PAPER_A1, gains)
    loop = sampled_loop_gain(PAPER_A1, gains, delay_samples=1)
    w = np.geomspace(1e-2, math.pi / T * 0.999, 40000)
    gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(
        control.frd(loop.to_control(), w), returnall=True
    )
    gm = np.atleast_1d(gm)
    nearest = gm[np.argmin(np.abs(np.log(gm)))]
    assert report.gain_margin_db == pytest.approx(20 * math.log10(nearest), abs=0.02)
    pm = np.atleast_1d(pm)
    assert report.phase_margin_deg == pytest.approx(np.min(np.abs(pm)), abs=0.05)
    dm = np.min(np.radians(np.mod(pm, 360.0)) / (np.atleast_1d(wgc) * T))
    assert report.delay_margin_samples == pytest.approx(dm, rel=2e-3)


def test_gain_margin_puts_a_pole_on_the_unit_circle():
    design = fsf_design(PAPER_A1)
    report = sampled_loop_report(PAPER_A1, design.gains)
    k = 10 ** (report.gain_margin_db / 20)
    g = design.gains
    scaled = FSFGains(Cp=k * g.Cp, Cd=k * g.Cd, Ct=k * g.Ct, Cu=k * g.Cu)
    z = sampled_closed_loop_poles(PAPER_A1, scaled, delay_samples=1).z
    assert np.max(np.abs(z)) == pytest.approx(1.0, abs=1e-6)


def test_delay_margin_counts_the_samples_the_loop_tolerates():
    # default: 2.22 samples: two more samples of delay stay stable, three do not
    gains = fsf_design(PAPER_A1).gains
    assert sampled_loop_report(PAPER_A1, gains).delay_margin_samples == pytest.approx(
        2.22, abs=0.01
    )
    assert sampled_closed_loop_poles(PAPER_A1, gains, delay_samples=3).stable
    assert not sampled_closed_loop_poles(PAPER_A1, gains, delay_samples=4).stable


def test_report_lists_every_pole_of_the_sampled_loop():
    gains = fsf_design(PAPER_A1).gains
    rows = sampled_loop_report(PAPER_A1, gains).as_dict()["sampled_poles_hz"]
    assert len(rows) == 6
    hz = sorted(round(r["hz"], 2) for r in rows)
    assert hz == pytest.approx([5.0, 5.0, 8.62, 57.04, 120.0, 120.0], abs=0.01)


def test_lq_design_lowers_its_cost_and_stabilises():
    start, _ = place_sampled(PAPER_A1, PAPER_FSF_AGGRESSIVE_POLES_HZ)
    weights = LQRWeights(link_error=1.0, torque_rate=1e-13, ripple_band=1e-2)
    gains, z = lqr_sampled(PAPER_A1, weights, start=start)
    loop = augmented_loop(PAPER_A1)
    assert lq_cost(loop, gains, weights) < lq_cost(loop, start, weights)
    assert np.max(np.abs(z)) < 1.0
    with pytest.raises(DesignError, match="weight"):
        LQRWeights(link_error=-1.0)


def test_prediction_is_the_linear_simulator_exactly():
    # the simulator with every non-ideality off but the one-sample sensor delay is the Table I
    # joint: the prediction reproduces its true link error to rounding
    ni = replace(
        NonIdealities.off(),
        sensors=Sensors(encoder_resolution=0.0, torque_noise=0.0, torque_offset=0.0),
    )
    config = JointSimConfig(params=PAPER_A1, nonideal=ni)
    for method in ("sampled", "filter-aware"):
        law = make_controller("fsf", PAPER_A1, ControllerSettings(design_method=method))
        run = run_controller(law, sec5_reference(), config)
        true = np.max(np.abs(run.theta_l_des - run.theta_l_true)[run.t >= 0.2])
        assert predicted_tracking(law).max_error == pytest.approx(true, rel=1e-9)
