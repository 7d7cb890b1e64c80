"""The whole arm's identification poses and the rigid model's M(q) as the link inertia's prior."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from lbrtrack.errors import ParameterError
from lbrtrack.identification.arm import (
    ARM_IDENTIFICATION_POSES,
    IDENTIFICATION_TOOL,
    ParameterRow,
    choose_pose,
    compare_parameters,
    decoupling,
    format_parameter_table,
    score_pose,
)
from lbrtrack.model.params import PAPER_A1
from lbrtrack.model.rigid import ArmDynamics, Payload
from lbrtrack.model.robot import load_robot_model
from lbrtrack.simulation import ARM_PARAMS

START = (0.0, 0.6201, 0.0, -1.4767, 0.0, 1.0449, 0.0)  # the tracking start pose


@pytest.fixture(scope="module")
def dyn():
    mass, com = IDENTIFICATION_TOOL
    return ArmDynamics(load_robot_model("iiwa14"), payload=Payload(mass, com))


def test_decoupling_is_one_for_a_diagonal_mass_matrix_and_the_shared_share_otherwise() -> None:
    assert decoupling(np.diag([1.0, 2, 3, 4, 5, 6, 7]), 3) == pytest.approx(1.0)
    M = np.eye(7)
    M[3, 1] = M[1, 3] = 0.6  # two unit links sharing 0.6: 1/(M^-1)_jj = 1 - 0.36
    assert decoupling(M, 3) == pytest.approx(0.64)
    with pytest.raises(ParameterError, match="joint must be an index"):
        decoupling(M, 7)
    with pytest.raises(ParameterError, match="finite 7x7"):
        decoupling(np.eye(6), 0)


def test_a4_at_the_start_pose_shares_its_link_with_a2_and_a6(dyn) -> None:
    # why the start pose's fit saw 55 % of M_44: there A2, A4 and A6 turn about parallel axes,
    # so the held arm's A4 moves a link that is 0.52 of M_44 with the others free
    bare = ArmDynamics(load_robot_model("iiwa14"))
    assert decoupling(bare.mass_matrix(np.array(START)), 3) == pytest.approx(0.619, abs=0.002)
    assert decoupling(dyn.mass_matrix(np.array(START)), 3) == pytest.approx(0.522, abs=0.002)


@pytest.mark.parametrize("joint", sorted(ARM_IDENTIFICATION_POSES))
def test_each_chosen_pose_decouples_its_joint_inside_the_range(dyn, joint) -> None:
    pose = ARM_IDENTIFICATION_POSES[joint]
    score = score_pose(dyn, joint, pose)
    robot = dyn.robot
    assert all(
        0.8 * lo - 1e-3 <= q <= 0.8 * hi + 1e-3
        for q, lo, hi in zip(pose, robot.position_min, robot.position_max, strict=True)
    )
    assert score.decoupling > 0.998
    assert score.gravity < 20.0  # N m on any joint (A2 upright, its full load 73 N m)
    assert score.m_jj > 0.1 * ARM_PARAMS[joint].Jc  # the link not vanishing against the motor
    assert score.sensitivity < 0.4  # kg m^2/rad: the chirp's motion barely moves M_jj


def test_choose_pose_finds_the_tabled_pose_for_a4(dyn) -> None:
    found = choose_pose(dyn, 3, ARM_PARAMS[3].Jc)
    assert found.decoupling > 0.999
    assert found.m_jj == pytest.approx(
        score_pose(dyn, 3, ARM_IDENTIFICATION_POSES[3]).m_jj, rel=0.02
    )
    with pytest.raises(ParameterError, match="A2-A7"):
        choose_pose(dyn, 0, 1.0)


def test_parameter_rows_and_table() -> None:
    truth = PAPER_A1
    ident = PAPER_A1.scaled(Jc=1.05, bl=1.3)
    rows = compare_parameters(0, ident, truth)
    assert [r.name for r in rows] == ["Jc", "bc", "Jl", "bl", "K"]
    assert rows[0].error == pytest.approx(0.05) and rows[0].ok
    assert rows[3].error == pytest.approx(0.3) and not rows[3].ok
    table = format_parameter_table(rows)
    assert "| A1 | bl | 20 | 26 | +30.0 % | 10 % (missed) |" in table
    assert not ParameterRow(1, "K", 1.0, float("nan")).ok


def test_fit_with_inertia_prior_holds_jl_and_finds_the_drive() -> None:
    from lbrtrack.identification.arm import fit_with_inertia_prior
    from lbrtrack.identification.arm_pose import identification_bins
    from lbrtrack.identification.response import zoh_response
    from lbrtrack.identification.spectra import FrequencyResponse, ResponseSet

    true = ARM_PARAMS[3].scaled(Jl=2.0)  # A4 with a 2.8 kg m^2 link
    f = identification_bins()
    H = zoh_response(true, f, 1e-3, "free", 1)
    parts = [FrequencyResponse(o, f, H[i], np.ones_like(f), 1, np.array([])) for i, o in
             enumerate(("theta_m", "tau_J"))]  # fmt: skip
    rs = ResponseSet(parts[0], parts[1], 1e-3, (0.5, 50.0), "tau_exc", "model", "boxcar", "free")
    start = true.scaled(Jc=1.3, bc=0.7, bl=1.5, K=0.8)
    fit = fit_with_inertia_prior(rs, start, true.Jl)
    assert fit.params.Jl == true.Jl and not fit.estimates["Jl"].fitted
    for name in ("Jc", "bc", "bl", "K"):
        assert getattr(fit.params, name) == pytest.approx(getattr(true, name), rel=1e-3), name
    with pytest.raises(ParameterError, match="M_jj must be > 0"):
        fit_with_inertia_prior(rs, start, 0.0)
