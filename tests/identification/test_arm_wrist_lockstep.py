"""A7, the lightest joint, identified at its pose on the coupled emulated arm (lockstep, FRI,
every non-ideality): a shortened run of what ``demo --arm`` does, all five parameters within the
10 % goal (about 40 s on a loaded machine)."""

from __future__ import annotations

import pytest

pytest.importorskip("pinocchio")

from lbrtrack.demo.arm_identification import identify_joint
from lbrtrack.identification.arm import PARAMETER_GOAL, SLEW_SHARE, FrictionSweep


@pytest.fixture(scope="module")
def a7():
    # two chirp periods (16 s) with the frequency-domain fit alone (the wrist's drive is its
    # fit either way) and a sweep of two speeds, two legs each (demo --arm: five periods, the
    # refinement, four speeds of four legs)
    return identify_joint(
        6, repeats=2, refine=False, sweep=FrictionSweep(speeds=(0.15, 0.6), legs=2)
    )


@pytest.mark.heavy
def test_a7_every_parameter_within_ten_percent(a7) -> None:
    # lockstep, the same numbers every run: Jc -5.1, bc -4.9, Jl +0.2, bl -2.6, K +2.0 %
    # (before: bc -10.6 % at a 75 % rate taper, bl -90.5 % from the chirp's refinement)
    assert a7.completed
    assert SLEW_SHARE == 0.5 and a7.chirp[3] == pytest.approx(0.5 * 300.0)  # A7's slew limit
    for row in a7.rows:
        assert abs(row.error) <= PARAMETER_GOAL, row
    assert a7.choice["bl"] == "steady-state velocities"
    assert a7.choice["drive"] == "frequency-domain fit"


@pytest.mark.heavy
def test_a7_link_coulomb_and_viscous_apart_from_steady_velocities(a7) -> None:
    # under the chirp's one-speed carrier Coulomb and viscous were one signal (the refinement:
    # 0.336 and 0.014 against 0.3 and 0.15); at two constant speeds they are two
    friction = a7.friction
    assert friction["speeds"] == [0.15, 0.6] and friction["points"] == 4
    assert friction["completed"] == "yes"
    true = friction["true"]
    assert friction["coulomb"] == pytest.approx(true["coulomb"], rel=0.05)
    assert friction["viscous"] == pytest.approx(true["viscous"], rel=0.05)
    assert friction["rms_residual"] < 0.01  # N m: the line through the points


def test_a_sweep_that_would_leave_the_joint_range_is_refused_before_any_session() -> None:
    from dataclasses import replace

    from lbrtrack.demo.arm_identification import friction_sweep
    from lbrtrack.errors import ParameterError
    from lbrtrack.harness.emulated import default_emulator

    template = default_emulator(arm_dynamics="coupled", robot_model="iiwa14")
    pose = (0.0, 0.0, 0.0, 0.0, 0.0, 1.9, 0.0)  # A6 0.19 rad inside its 2.094 rad limit
    template = replace(template, arm=replace(template.arm, initial_position=pose))
    with pytest.raises(ParameterError, match=r"A6 at 1.900 rad \+- 0.3 rad leaves less than"):
        friction_sweep(5, template, 0.4, 0.1)


def test_a_sweep_without_a_fit_reports_why_and_no_terms() -> None:
    from lbrtrack.demo.arm_identification import friction_summary

    s = friction_summary(6, None, "no: friction fit needs >= 3 moving steady states", (0.15, 0.6))
    assert s["completed"].startswith("no: ") and "coulomb" not in s and "viscous" not in s
    assert s["true"] == pytest.approx({"coulomb": 0.3, "viscous": 0.15, "static": 0.45})
