"""Closed-loop analysis (Sec. V.A-C): PD poles of the paper, two routes agree, margins, sampling."""

import math

import numpy as np
import pytest

from lbrtrack.control.analysis import (
    as_fsf_gains,
    closed_loop_poles,
    closed_loop_polynomial,
    continuous_equivalent,
    is_stable,
    loop_gain,
    stability_margins,
)
from lbrtrack.control.design import place_fsf_poles
from lbrtrack.control.gains import (
    PAPER_FSF_POLES_HZ,
    PAPER_FSF_PUBLISHED,
    PAPER_PD,
    FSFGains,
    PDGains,
)
from lbrtrack.control.plants import loop_plant
from lbrtrack.control.sampled import filter_pole, sampled_closed_loop_poles, sampled_loop_gain
from lbrtrack.errors import DesignError
from lbrtrack.model import PAPER_A1, describe_roots

TWO_PI = 2.0 * math.pi


def _match(found, expected, rel):
    found = list(found)
    for e in expected:
        dist = [abs(f - e) for f in found]
        i = int(np.argmin(dist))
        assert dist[i] <= rel * abs(e), (e, found)
        found.pop(i)
    assert not found, f"unexpected extra poles {found}"


def test_pd_poles_reproduce_section_5a_within_one_percent():
    poles = closed_loop_poles(PAPER_A1, PAPER_PD, derivative_cutoff_hz=50.0)
    _match(poles, [-304.7, -89.9 + 108j, -89.9 - 108j, -12.6 + 13.3j, -12.6 - 13.3j], 0.01)
    roots = describe_roots(poles)
    assert roots[0].hz == pytest.approx(48.5, rel=0.01)
    assert roots[1].hz == pytest.approx(22.3, rel=0.01)
    assert roots[1].zeta == pytest.approx(0.64, rel=0.01)
    assert roots[3].hz == pytest.approx(2.9, rel=0.01)
    assert roots[3].zeta == pytest.approx(0.687, rel=0.01)


def test_pd_without_filter_has_no_fast_real_pole():
    poles = closed_loop_poles(PAPER_A1, PAPER_PD, derivative_cutoff_hz=None)
    assert len(poles) == 4 and np.all(np.abs(poles) < 150)


@pytest.mark.parametrize("model", ["table1", "paper"])
@pytest.mark.parametrize("cutoff", [None, 50.0, 20.0])
@pytest.mark.parametrize(
    "gains",
    [PAPER_PD, PAPER_FSF_PUBLISHED, FSFGains(Cp=4437.0, Cd=306.7, Ct=0.143, Cu=-0.00228)],
)
def test_state_space_and_polynomial_routes_agree(model, cutoff, gains):
    for env in ("free", "fixed"):
        eig = closed_loop_poles(PAPER_A1, gains, model=model, env=env, derivative_cutoff_hz=cutoff)
        poly = closed_loop_polynomial(loop_plant(PAPER_A1, model, env), gains, cutoff)
        roots = np.roots(poly)
        _match(eig, roots, 1e-7)


def test_gain_margin_is_where_the_loop_goes_unstable():
    for gains in (PAPER_PD, PAPER_FSF_PUBLISHED):
        margins = stability_margins(loop_gain(PAPER_A1, gains))
        assert margins.closed_loop_stable
        if math.isinf(margins.gain_margin):
            continue
        scaled = _times(as_fsf_gains(gains), margins.gain_margin)
        poles = closed_loop_poles(PAPER_A1, scaled)
        assert np.max(poles.real) == pytest.approx(0.0, abs=1e-6 * np.max(np.abs(poles)))
        assert not is_stable(closed_loop_poles(PAPER_A1, _times(scaled, 1.01)))


def _times(g, k):
    return FSFGains(Cp=k * g.Cp, Cd=k * g.Cd, Ct=k * g.Ct, Cu=k * g.Cu)


def test_phase_margin_matches_loop_frequency_response():
    loop = loop_gain(PAPER_A1, PAPER_PD)
    m = stability_margins(loop)
    plant = loop_plant(PAPER_A1)
    wf = TWO_PI * 50.0
    s = 1j * m.gain_crossover
    # L = (P - (s + wf) den) / ((s + wf) den) with P the filtered characteristic polynomial
    open_poly = np.polymul([1.0, wf], plant.den)
    L = np.polyval(closed_loop_polynomial(plant, PAPER_PD), s) / np.polyval(open_poly, s) - 1.0
    assert abs(L) == pytest.approx(1.0, rel=1e-6)
    assert 180.0 + math.degrees(np.angle(L)) == pytest.approx(m.phase_margin_deg, abs=1e-4)
    assert 30.0 < m.phase_margin_deg < 90.0


def test_sampled_loop_converges_to_continuous_as_sampling_gets_fast():
    for gains, T, rel in ((PAPER_PD, 1e-5, 1e-3), (PAPER_FSF_PUBLISHED, 1e-6, 3e-3)):
        cont = closed_loop_poles(PAPER_A1, gains)
        fast = sampled_closed_loop_poles(PAPER_A1, gains, sample_time=T)
        _match(fast.s, cont, rel)
    slow = sampled_closed_loop_poles(PAPER_A1, PAPER_PD, sample_time=1e-3)
    assert slow.stable and len(slow.z) == 5
    # at 1 kHz the dominant PD poles stay within 10 % of the continuous ones
    dominant = [-89.65 + 108.03j, -89.65 - 108.03j, -12.58 + 13.32j, -12.58 - 13.32j]
    for p in dominant:
        assert np.min(np.abs(slow.s - p)) < 0.1 * abs(p)


def test_delay_adds_poles_and_erodes_margins():
    phase = []
    for delay in (0, 1, 2, 3):
        loop = sampled_loop_gain(PAPER_A1, PAPER_PD, delay_samples=delay)
        assert len(loop.closed_loop_poles()) == 5 + delay
        phase.append(stability_margins(loop).phase_margin_deg)
    # each 1 ms sample at the 22.3 rad/s gain crossover costs 22.3e-3 rad = 1.28 deg
    assert np.diff(phase) == pytest.approx([-math.degrees(22.27e-3)] * 3, rel=0.01)
    # the zero-order hold alone (half a sample) costs about half of that vs. continuous
    cont = stability_margins(loop_gain(PAPER_A1, PAPER_PD)).phase_margin_deg
    assert cont - phase[0] == pytest.approx(math.degrees(22.27e-3) / 2, rel=0.1)


def test_sampled_gain_margin_puts_a_pole_on_the_unit_circle():
    loop = sampled_loop_gain(PAPER_A1, PAPER_PD, delay_samples=1)
    k = stability_margins(loop).gain_margin
    assert 1.0 < k < 100.0
    g = PDGains(Cp=k * PAPER_PD.Cp, Cd=k * PAPER_PD.Cd)
    z = sampled_closed_loop_poles(PAPER_A1, g, delay_samples=1).z
    assert np.max(np.abs(z)) == pytest.approx(1.0, abs=1e-6)


def test_filter_pole_and_continuous_equivalent():
    assert filter_pole(50.0, 1e-3) == pytest.approx(math.exp(-TWO_PI * 0.05))
    assert filter_pole(None, 1e-3) == 0.0
    s = continuous_equivalent(np.array([math.exp(-0.1), 0.0]), 1e-3)
    assert s[0] == pytest.approx(-100.0)
    assert s[1].real == -np.inf


def test_table1_design_accounting_for_filter_places_its_four_poles():
    gains = place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ, derivative_cutoff_hz=50.0)
    poles = closed_loop_poles(PAPER_A1, gains, derivative_cutoff_hz=50.0)
    targets = [-TWO_PI * f for f in PAPER_FSF_POLES_HZ]
    for t in targets:
        assert np.min(np.abs(poles - t)) < 1e-6 * abs(t)
    assert is_stable(poles)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"derivative_cutoff_hz": 0.0}, "cut-off"),
        ({"derivative_cutoff_hz": -5.0}, "cut-off"),
        ({"model": "rigid"}, "not one of"),
    ],
)
def test_bad_analysis_requests(kwargs, message):
    with pytest.raises(DesignError, match=message):
        closed_loop_poles(PAPER_A1, PAPER_PD, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"sample_time": 0.0}, "sample time"), ({"delay_samples": -1}, "delay"),
     ({"delay_samples": 1.5}, "delay")],
)  # fmt: skip
def test_bad_sampling_requests(kwargs, message):
    with pytest.raises(DesignError, match=message):
        sampled_closed_loop_poles(PAPER_A1, PAPER_PD, **kwargs)


def test_paper_pd_numbers_need_table1_zero_and_filter():
    # the paper's Sec. V.A poles are not those of the zero-free model nor of ideal derivatives
    paper_resonance = -89.9 + 108j
    for kwargs in ({"model": "paper"}, {"derivative_cutoff_hz": None}):
        poles = closed_loop_poles(PAPER_A1, PAPER_PD, **kwargs)
        assert np.min(np.abs(poles - paper_resonance)) > 0.1 * abs(paper_resonance)
