"""The default FSF design puts the filtered loop's poles where they were asked (docs/design.md)."""

import numpy as np
import pytest

from lbrtrack.control.analysis import closed_loop_poles
from lbrtrack.control.fsf import DEFAULT_DESIGN_CUTOFF_HZ, fsf_design
from lbrtrack.control.gains import PAPER_DERIVATIVE_CUTOFF_HZ, PAPER_FSF_POLES_HZ
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.control.sampled import sampled_closed_loop_poles
from lbrtrack.model import PAPER_A1


def _dominant_hz(poles: np.ndarray, n: int = 4) -> list[float]:
    """The ``n`` slowest poles' magnitudes, Hz, ascending."""
    finite = poles[np.isfinite(poles)]
    return sorted(abs(p) / (2 * np.pi) for p in finite)[:n]


def test_default_is_filter_aware_and_its_poles_are_where_asked():
    assert DEFAULT_DESIGN_CUTOFF_HZ == PAPER_DERIVATIVE_CUTOFF_HZ == 50.0
    design = fsf_design(PAPER_A1)
    assert design.derivative_cutoff_hz == 50.0 and design.pole_scale == 1.0
    # the controllers' loop: Table I plant, both rates through the 50 Hz filter
    poles = closed_loop_poles(PAPER_A1, design.gains, derivative_cutoff_hz=50.0)
    assert np.all(np.abs(poles.imag) < 1e-6 * np.abs(poles))  # four real poles, as asked
    got = _dominant_hz(poles)
    assert got == pytest.approx(sorted(PAPER_FSF_POLES_HZ), rel=0.01)
    # the fifth (filter) pole: 47.8 Hz
    assert max(abs(poles)) / (2 * np.pi) == pytest.approx(47.8, abs=0.1)
    # the controller the loop builds runs exactly these gains
    assert make_controller("fsf", PAPER_A1).gains == design.gains


def test_ideal_derivative_placement_lands_elsewhere_on_the_filtered_loop():
    ideal = fsf_design(PAPER_A1, derivative_cutoff_hz=None)
    poles = closed_loop_poles(PAPER_A1, ideal.gains, derivative_cutoff_hz=50.0)
    slow = sorted(poles[np.isfinite(poles)], key=abs)
    pair, real = slow[1], slow[0]
    assert abs(pair) / (2 * np.pi) == pytest.approx(7.0, abs=0.05)
    assert -pair.real / abs(pair) == pytest.approx(0.63, abs=0.01)
    assert abs(real) / (2 * np.pi) == pytest.approx(3.4, abs=0.05)
    assert not np.allclose(_dominant_hz(poles), sorted(PAPER_FSF_POLES_HZ), rtol=0.01)


def test_sampled_loop_of_the_default_is_stable_but_not_exact():
    # 1 kHz, filtered backward differences, one sample of delay: the four clustered real poles
    # split (docs/design.md "Not done here": a discrete-time placement would fix it)
    design = fsf_design(PAPER_A1)
    sampled = sampled_closed_loop_poles(PAPER_A1, design.gains, delay_samples=1)
    assert sampled.stable
    assert _dominant_hz(sampled.s, 3) == pytest.approx([4.00, 6.75, 6.75], abs=0.05)
