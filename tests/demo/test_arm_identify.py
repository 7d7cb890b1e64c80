"""A2-A7 identified at their chosen poses on the coupled emulated arm (lockstep, FRI).

The heavy ones (a 16-40 s chirp through FRI and the fits: 30-180 s each on a loaded machine) are
marked ``heavy``; they run in the suite. The wrist (A5, through ``demo --arm``) is checked in
``test_arm_demo.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from lbrtrack.demo.arm import IDENTIFICATION_POSES
from lbrtrack.demo.arm_identification import at_pose, design_params, identify_joint
from lbrtrack.identification.arm import ARM_IDENTIFICATION_POSES, IDENTIFICATION_TOOL, decoupling
from lbrtrack.model.rigid import ArmDynamics, Payload
from lbrtrack.model.robot import load_robot_model


def _mass(q) -> np.ndarray:
    mass, com = IDENTIFICATION_TOOL
    dyn = ArmDynamics(load_robot_model("iiwa14"), payload=Payload(mass, com))
    return dyn.mass_matrix(np.array(q))


@pytest.mark.heavy
def test_a4_on_the_linear_arm_sees_m44_at_its_pose() -> None:
    # the explanation of the 55 %, its first part: at the start pose A4 shares its link with
    # A2 and A6 (r = 0.52 with the tool; the linear held arm's fit 0.70 of M_44); at its
    # chosen pose (r = 0.9998) the same fit is M_44 within 1 %, and so are Jc, bc, K
    assert decoupling(_mass(IDENTIFICATION_POSES["start"]), 3) < 0.55
    row = identify_joint(3, ideal=True, repeats=2)  # 16 s: the linear arm needs no more
    assert row.completed
    assert row.decoupling > 0.999
    for r in row.rows:
        if r.name != "bl":  # the linear bl from 1.5 Hz up: its pole bl/Jl is at 0.4 Hz
            assert abs(r.error) < 0.01, r
    # moved to the start pose through M(q): M_44 there times the fit's ratio to the model
    start = _mass(IDENTIFICATION_POSES["start"])
    moved = at_pose(row, start)
    assert moved.Jl == pytest.approx(start[3, 3] * row.params.Jl / row.m_jj)
    assert moved.K == row.params.K
    assert design_params(moved) == moved  # a link heavier than its motor: as it is


def test_design_params_puts_a_light_link_on_its_motor() -> None:
    from lbrtrack.simulation import ARM_PARAMS

    light = ARM_PARAMS[4].scaled(Jl=0.02)  # A5's link a fiftieth of its motor
    designed = design_params(light)
    assert designed.Jl >= light.Jc
    assert designed.Jl < 1.25**12 * light.Jc
    assert (designed.Jc, designed.bc, designed.K) == (light.Jc, light.bc, light.K)


@pytest.fixture(scope="module")
def a4():
    return identify_joint(3)


@pytest.mark.heavy
def test_a4_drive_and_link_inertia_within_ten_percent_with_every_nonideality(a4) -> None:
    # lockstep: the same numbers every run (Jc +3.8, bc -3.4, Jl -0.7, K -0.5 %)
    assert a4.completed
    assert a4.choice["drive"] == "frequency-domain fit"
    for r in a4.rows:
        if r.name != "bl":
            assert abs(r.error) <= 0.10, r


@pytest.mark.heavy
def test_a4_link_viscous_slope_within_ten_percent(a4) -> None:
    bl = next(r for r in a4.rows if r.name == "bl")
    assert abs(bl.error) <= 0.10, bl


def test_every_chosen_pose_is_another_than_the_start_pose() -> None:
    start = np.array(IDENTIFICATION_POSES["start"])
    for joint, pose in ARM_IDENTIFICATION_POSES.items():
        r_start = decoupling(_mass(start), joint)
        r_pose = decoupling(_mass(pose), joint)
        assert r_pose > r_start, joint
