"""The FSF design of a link lighter than its motor (the wrist at a pose), robust to +-20 % Jl."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.control.analysis import closed_loop_poles
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.light_link import inertia_robustness, light_link_design
from lbrtrack.control.scheduling import asked_poles, pole_deviation
from lbrtrack.errors import ParameterError
from lbrtrack.simulation import ARM_PARAMS

POLES = (9.5, 9.0, 7.5, 7.0)
A5, A6, A7 = ARM_PARAMS[4], ARM_PARAMS[5], ARM_PARAMS[6]
#: M_ii of the iiwa 14's wrist with a 2 kg tool at 0.06 m (start pose: A5; any pose: A6, A7
#: with the tool 0.1 m off the flange axis) and without a tool (A6).
M55_TOOL, M66_TOOL, M77_TOOL, M66_BARE = 0.0720, 0.0796, 0.0205, 0.0104


def test_the_plain_design_on_a_light_link_is_fragile_to_its_inertia() -> None:
    # the reason for the rule: the default poles on A6's pose inertia need 1 + Ct = -3.2 and a
    # link 20 % heavier than designed for is unstable
    gains = fsf_design(replace(A6, Jl=M66_TOOL), POLES, stuck_link_fraction=None).gains
    assert 1.0 + gains.Ct < -3.0
    damping, sampled_ok = inertia_robustness(replace(A6, Jl=M66_TOOL), gains, M66_TOOL, 0.2)
    assert damping < 0.0 and not sampled_ok


@pytest.mark.parametrize(
    ("params", "jl", "rule"),
    [
        (A5, M55_TOOL, "scaled poles"),
        (A6, M66_TOOL, "scaled poles"),
        (A7, M77_TOOL, "heavier design inertia"),
    ],
)
def test_light_links_get_a_design_that_tolerates_20_percent_inertia_error(params, jl, rule) -> None:
    design = light_link_design(params, jl, POLES, tolerance=0.2, min_damping=0.3)
    assert design.rule == rule and design.robust
    assert design.min_damping >= 0.3
    # checked independently: every closed-loop pole damped >= 0.3 at 0.8, 1.0 and 1.2 jl
    for factor in (0.8, 1.0, 1.2):
        poles = closed_loop_poles(replace(params, Jl=jl * factor), design.gains)
        assert np.min(-poles.real / np.abs(poles)) >= 0.3 - 1e-9
    if rule == "scaled poles":
        # the poles placed on the pose's inertia are where the design says, within 1 %
        assert design.jl_design == jl and 1.0 < design.scale <= 2.5
        poles = closed_loop_poles(replace(params, Jl=jl), design.gains)
        assert pole_deviation(poles, asked_poles(design.poles_hz)) < 0.01
    else:
        assert jl < design.jl_design <= params.Jc


def test_the_bare_wrist_is_only_lightly_damped_by_any_design_inertia() -> None:
    # A6 without a tool (M_66 = 0.0104 kg m^2, a thirtieth of Jc): no scale passes and the best
    # heavier design inertia is Jc, stable over +-20 % but damped 0.16, reported as not robust
    design = light_link_design(A6, M66_BARE, POLES, min_damping=0.3)
    assert design.rule == "heavier design inertia" and not design.robust
    assert design.jl_design == pytest.approx(A6.Jc) and 0.15 < design.min_damping < 0.3
    assert light_link_design(A6, M66_BARE, POLES, min_damping=0.15).robust


def test_a_heavy_link_keeps_the_asked_poles_on_its_pose_inertia() -> None:
    a1 = ARM_PARAMS[0]
    design = light_link_design(a1, 2.16, POLES)
    assert design.rule == "heavy" and design.scale == 1.0 and design.jl_design == 2.16
    poles = closed_loop_poles(replace(a1, Jl=2.16), design.gains)
    assert pole_deviation(poles, asked_poles(POLES)) < 0.01
    with pytest.raises(ParameterError, match="jl"):
        light_link_design(a1, 0.0, POLES)
