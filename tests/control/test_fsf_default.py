"""The default FSF design: the sweep's winner placed in z on the loop that runs (docs/design.md);
the filter-aware placement (the previous default) stays available by name."""

import numpy as np
import pytest

from lbrtrack.control.analysis import closed_loop_poles
from lbrtrack.control.design import DesignMethod, pole_pair_hz, poles_hz_to_s
from lbrtrack.control.fsf import (
    DEFAULT_AGGRESSIVE_POLES_HZ,
    DEFAULT_DESIGN_CUTOFF_HZ,
    DEFAULT_DESIGN_METHOD,
    DEFAULT_POLES_HZ,
    fsf_design,
)
from lbrtrack.control.gains import PAPER_DERIVATIVE_CUTOFF_HZ, PAPER_FSF_POLES_HZ
from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.control.sampled import sampled_closed_loop_poles
from lbrtrack.control.zdesign import sampled_loop_report
from lbrtrack.errors import DesignError
from lbrtrack.model import PAPER_A1


def _dominant_hz(poles: np.ndarray, n: int = 4) -> list[float]:
    """The ``n`` slowest poles' magnitudes, Hz, ascending."""
    finite = poles[np.isfinite(poles)]
    return sorted(abs(p) / (2 * np.pi) for p in finite)[:n]


def test_default_is_the_sampled_placement_of_the_swept_poles():
    assert DEFAULT_DESIGN_CUTOFF_HZ == PAPER_DERIVATIVE_CUTOFF_HZ == 50.0
    assert DEFAULT_DESIGN_METHOD is DesignMethod.SAMPLED
    assert (*pole_pair_hz(5.0, 0.65), *pole_pair_hz(120.0, 0.6)) == DEFAULT_POLES_HZ
    # the sweep's aggressive rule picks its own, stiffer design (docs/design.md)
    assert (*pole_pair_hz(9.0, 0.4), *pole_pair_hz(115.0, 0.7)) == DEFAULT_AGGRESSIVE_POLES_HZ
    design = fsf_design(PAPER_A1)
    assert design.name is DesignMethod.SAMPLED and design.pole_scale == 1.0
    # the sampled loop (1 kHz, delay 1, 50 Hz filters) has the asked poles within 1 %
    sampled = sampled_closed_loop_poles(PAPER_A1, design.gains, delay_samples=1)
    z_asked = np.exp(poles_hz_to_s(DEFAULT_POLES_HZ) * 1e-3)
    for z in z_asked:
        assert np.min(np.abs(sampled.z - z)) < 0.01 * abs(np.log(z))
    # the gains of the default (pinned: a change of default must show here)
    g = design.gains
    assert g.Cp == pytest.approx(6537.881, rel=1e-5)
    assert g.Cd == pytest.approx(346.7659, rel=1e-5)
    assert g.Ct == pytest.approx(0.6172488, rel=1e-5)
    assert g.Cu == pytest.approx(-1.02655e-4, rel=1e-4)
    assert make_controller("fsf", PAPER_A1).gains == g
    assert make_controller("model-based", PAPER_A1).gains == g


@pytest.mark.parametrize(
    ("aggressive", "margins", "peak"),
    [(False, (8.325, 54.28, 2.221), 1.772), (True, (9.334, 59.13, 2.680), 1.644)],
    ids=["default", "aggressive"],
)
def test_default_meets_the_margins(aggressive, margins, peak):
    design = fsf_design(PAPER_A1, aggressive=aggressive)
    report = sampled_loop_report(PAPER_A1, design.gains)
    assert report.stable
    assert report.meets(gain_margin_db=6.0, phase_margin_deg=35.0, delay_margin_samples=2.0)
    # measured: 8.33 dB, 54.3 deg, 2.22 samples, sensitivity peak 1.77 (aggressive: 9.33 dB,
    # 59.1 deg, 2.68 samples, 1.64)
    got = (report.gain_margin_db, report.phase_margin_deg, report.delay_margin_samples)
    assert got == pytest.approx(margins, abs=0.01)
    if peak is not None:
        assert report.sensitivity_peak == pytest.approx(peak, abs=0.001)


def test_the_aggressive_design_is_stiffer_and_placed_where_asked():
    design = fsf_design(PAPER_A1, aggressive=True)
    assert design.name is DesignMethod.SAMPLED
    assert design.poles_hz == design.requested_poles_hz == DEFAULT_AGGRESSIVE_POLES_HZ
    sampled = sampled_closed_loop_poles(PAPER_A1, design.gains, delay_samples=1)
    for z in np.exp(poles_hz_to_s(DEFAULT_AGGRESSIVE_POLES_HZ) * 1e-3):
        assert np.min(np.abs(sampled.z - z)) < 0.01 * abs(np.log(z))
    g = design.gains  # pinned: Cp 15266 against the default's 6538
    assert g.Cp == pytest.approx(15266.3, rel=1e-4) and g.Cd == pytest.approx(525.2, rel=1e-3)
    assert g.Ct == pytest.approx(-0.06539, abs=1e-4)
    assert g.Cp > 2.0 * fsf_design(PAPER_A1).gains.Cp
    assert make_controller("fsf-aggressive", PAPER_A1).gains == g


def test_a_joint_the_aggressive_design_does_not_suit_runs_the_default():
    """sim-A7 (a link lighter than its motor): the aggressive 9 Hz pair leaves the stuck link
    too soft even scaled; A2-A6 take it with the margins kept."""
    from lbrtrack.simulation import ARM_PARAMS

    a7 = ARM_PARAMS[6]
    with pytest.raises(DesignError, match="stuck-link"):
        fsf_design(a7, DEFAULT_AGGRESSIVE_POLES_HZ)
    design = fsf_design(a7, aggressive=True)
    assert design.requested_poles_hz == DEFAULT_AGGRESSIVE_POLES_HZ
    assert design.gains == fsf_design(a7).gains
    for p in ARM_PARAMS[1:6]:
        d = fsf_design(p, aggressive=True)
        assert d.poles_hz == DEFAULT_AGGRESSIVE_POLES_HZ, p.name
        r = sampled_loop_report(p, d.gains)
        assert r.meets(gain_margin_db=6.0, phase_margin_deg=35.0, delay_margin_samples=2.0)


def test_filter_aware_placement_puts_the_continuous_filtered_poles_where_asked():
    design = fsf_design(PAPER_A1, method="filter-aware")
    assert design.name is DesignMethod.FILTER_AWARE
    poles = closed_loop_poles(PAPER_A1, design.gains, derivative_cutoff_hz=50.0)
    assert np.all(np.abs(poles.imag) < 1e-6 * np.abs(poles))  # four real poles, as asked
    assert _dominant_hz(poles) == pytest.approx(sorted(PAPER_FSF_POLES_HZ), rel=0.01)
    assert max(abs(poles)) / (2 * np.pi) == pytest.approx(47.8, abs=0.1)
    # sampled at 1 kHz with one sample of delay it is stable but not where asked
    sampled = sampled_closed_loop_poles(PAPER_A1, design.gains, delay_samples=1)
    assert sampled.stable
    assert _dominant_hz(sampled.s, 3) == pytest.approx([4.00, 6.75, 6.75], abs=0.05)
    assert (
        make_controller("fsf", PAPER_A1, ControllerSettings(design_method="filter-aware")).gains
        == design.gains
    )


def test_ideal_derivative_placement_lands_elsewhere_on_the_filtered_loop():
    ideal = fsf_design(PAPER_A1, derivative_cutoff_hz=None)
    assert ideal.name is DesignMethod.IDEAL
    poles = closed_loop_poles(PAPER_A1, ideal.gains, derivative_cutoff_hz=50.0)
    slow = sorted(poles[np.isfinite(poles)], key=abs)
    pair, real = slow[1], slow[0]
    assert abs(pair) / (2 * np.pi) == pytest.approx(7.0, abs=0.05)
    assert -pair.real / abs(pair) == pytest.approx(0.63, abs=0.01)
    assert abs(real) / (2 * np.pi) == pytest.approx(3.4, abs=0.05)
    assert not np.allclose(_dominant_hz(poles), sorted(PAPER_FSF_POLES_HZ), rtol=0.01)


def test_paper_design_is_the_published_gains():
    design = fsf_design(PAPER_A1, method="paper", stuck_link_fraction=None)
    assert design.gains.as_dict() == {"Cp": 2180.0, "Cd": 157.0, "Ct": -0.447, "Cu": 0.00023}
    assert tuple(design.poles_hz) == PAPER_FSF_POLES_HZ


def test_default_lowers_its_fast_pair_where_the_placement_needs_it():
    # the 120 Hz pair sits near the edge the sampled placement allows (125 Hz on A1); a joint
    # with a faster torque-controller zero K/bc gets the pair lowered in 5 % steps, reported
    for scaled, fast_hz in ((PAPER_A1.scaled(bc=0.8), 92.9), (PAPER_A1.scaled(K=1.2), 102.9)):
        design = fsf_design(scaled)
        assert design.requested_poles_hz == DEFAULT_POLES_HZ
        got = sorted(abs(complex(p)) for p in design.poles_hz)
        assert got == pytest.approx([5.0, 5.0, fast_hz, fast_hz], abs=0.05)
        report = sampled_loop_report(scaled, design.gains)
        assert report.meets(gain_margin_db=6.0, phase_margin_deg=35.0, delay_margin_samples=2.0)
    # asked poles are placed as asked or refused, never moved
    with pytest.raises(DesignError, match="other pole"):
        fsf_design(PAPER_A1.scaled(bc=0.8), DEFAULT_POLES_HZ)
    # on A1 itself nothing moves
    assert fsf_design(PAPER_A1).poles_hz == DEFAULT_POLES_HZ
