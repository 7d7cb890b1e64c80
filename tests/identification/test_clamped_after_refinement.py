"""The clamped fit after the time-domain refinement: it stands beside the free-space linear fit,
so a refined (friction-free) bl and K never make Jl_fixed collapse."""

from __future__ import annotations

import warnings

import pytest

from lbrtrack.identification.pipeline import IdentificationOptions, identify_logs
from lbrtrack.model import PAPER_A1


def test_the_clamped_parameters_do_not_depend_on_the_refinement(paper_a1_identified):
    free, fixed, refined = paper_a1_identified  # the session's one refinement of these logs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        linear = identify_logs(free, fixed, options=IdentificationOptions(greybox=False))
    assert refined.refined  # the paper's friction is not negligible: the refinement is used
    assert refined.params.bl != pytest.approx(linear.params.bl, rel=0.05)
    # before: Jl_fixed ~ 6e-7 kg m^2 with the refined start; now the linear clamped fit's value
    assert refined.params.Jl_fixed == pytest.approx(linear.params.Jl_fixed, rel=1e-9)
    assert refined.params.Ke == pytest.approx(linear.params.Ke, rel=1e-9)
    assert refined.params.Jl_fixed > 0.5 * PAPER_A1.Jl_fixed
