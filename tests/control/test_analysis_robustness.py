"""Robustness table: fixed gains, each plant parameter off by +-20 %."""

import numpy as np
import pytest

from lbrtrack.control.analysis import closed_loop_poles
from lbrtrack.control.design import place_fsf_poles
from lbrtrack.control.gains import PAPER_FSF_POLES_HZ, PAPER_FSF_PUBLISHED, PAPER_PD
from lbrtrack.control.robustness import VARIED_PARAMETERS, robustness_table
from lbrtrack.errors import DesignError
from lbrtrack.model import PAPER_A1


def test_rows_recompute_poles_of_the_scaled_plant():
    rows = robustness_table(PAPER_A1, PAPER_PD, sample_time=1e-3, delay_samples=1)
    assert len(rows) == 1 + 2 * len(VARIED_PARAMETERS)
    assert rows[0].parameter is None and rows[0].factor == 1.0
    for row in rows:
        plant = (
            PAPER_A1 if row.parameter is None else PAPER_A1.scaled(**{row.parameter: row.factor})
        )
        expected = closed_loop_poles(plant, PAPER_PD)
        assert np.sort_complex(row.poles) == pytest.approx(np.sort_complex(expected), rel=1e-9)
        assert row.stable == bool(np.all(expected.real < 0))
        assert row.sampled_poles is not None and len(row.sampled_poles) == 6


def test_stiffer_spring_raises_pd_resonance():
    rows = {(r.parameter, r.factor): r for r in robustness_table(PAPER_A1, PAPER_PD)}

    def resonance(r):
        return max(abs(p) for p in r.poles if p.imag > 50)

    assert resonance(rows[("K", 1.2)]) > resonance(rows[(None, 1.0)]) > resonance(rows[("K", 0.8)])


@pytest.mark.parametrize(
    "gains",
    [PAPER_PD, PAPER_FSF_PUBLISHED, place_fsf_poles(PAPER_A1, PAPER_FSF_POLES_HZ)],
)
def test_paper_controllers_stay_stable_for_twenty_percent_errors(gains):
    rows = robustness_table(PAPER_A1, gains, sample_time=1e-3, delay_samples=1)
    assert all(r.stable and r.sampled_stable for r in rows)
    assert min(r.min_zeta for r in rows) > 0.5


def test_bad_requests():
    with pytest.raises(DesignError, match="unknown parameter"):
        robustness_table(PAPER_A1, PAPER_PD, parameters=("Jm",))
    with pytest.raises(DesignError, match="factors"):
        robustness_table(PAPER_A1, PAPER_PD, factors=(0.0,))
