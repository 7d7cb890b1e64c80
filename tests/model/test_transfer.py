"""Table I transfer functions reproduce the paper's Tables II and III; the state space agrees."""

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.model import PAPER_A1, JointParams, describe_roots, plant_state_space, plant_tf


def _close(found, expected, rel=0.005):
    """Every expected root has a found root within ``rel`` of its magnitude (3 sig. digits)."""
    found = list(found)
    for e in expected:
        dist = [abs(f - e) for f in found]
        i = int(np.argmin(dist))
        assert dist[i] <= rel * max(abs(e), 1.0), (e, found)
        found.pop(i)


def test_table2_free_space_poles_and_zeros():
    h_theta = plant_tf(PAPER_A1, "theta_m", "free")
    h_tau = plant_tf(PAPER_A1, "tau_J", "free")
    poles = [-27.8 + 143j, -27.8 - 143j, -3.01, 0.0]
    _close(h_theta.poles(), poles)
    _close(h_tau.poles(), poles)
    _close(h_tau.zeros(), [-327, 0.0, -3.57])
    _close(h_theta.zeros(), [-1.79 + 57.4j, -1.79 - 57.4j, -327])
    roots = describe_roots(h_theta.poles())
    assert roots[0].wn == pytest.approx(146, rel=0.005)
    assert roots[0].zeta == pytest.approx(0.19, abs=0.005)
    zeros = describe_roots(h_theta.zeros())
    assert zeros[1].wn == pytest.approx(57.5, rel=0.005)
    assert zeros[1].zeta == pytest.approx(0.0311, rel=0.01)


def test_table3_clamped_poles_and_zeros():
    h_theta = plant_tf(PAPER_A1, "theta_m", "fixed")
    h_tau = plant_tf(PAPER_A1, "tau_J", "fixed")
    poles = [-15.4 + 259j, -15.4 - 259j, -19.2 + 114j, -19.2 - 114j]
    _close(h_theta.poles(), poles)
    _close(h_tau.zeros(), [-7.14 + 223j, -7.14 - 223j, -327])
    _close(h_theta.zeros(), [-7.14 + 251j, -7.14 - 251j, -327])
    roots = describe_roots(h_tau.poles())
    assert [round(r.wn) for r in roots[::2]] == [260, 115]
    assert roots[0].zeta == pytest.approx(0.059, abs=0.001)
    assert roots[2].zeta == pytest.approx(0.167, abs=0.001)


def test_torque_controller_zero():
    assert PAPER_A1.torque_controller_zero == pytest.approx(-327.4, abs=0.05)


@pytest.mark.parametrize("env", ["free", "fixed"])
def test_state_space_matches_table1(env):
    ss = plant_state_space(PAPER_A1, env).to_control()
    w = np.logspace(-1, np.log10(2 * np.pi * 200), 200)
    for out in ("theta_m", "tau_J", "theta_l"):
        a = ss[ss.output_labels.index(out), 0].frequency_response(w).frdata.ravel()
        b = plant_tf(PAPER_A1, out, env).frequency_response(w).frdata.ravel()
        np.testing.assert_allclose(a, b, rtol=1e-9)


def test_link_follows_from_eq3():
    w = np.logspace(0, 3, 50)
    hm = plant_tf(PAPER_A1, "theta_m").frequency_response(w).frdata.ravel()
    ht = plant_tf(PAPER_A1, "tau_J").frequency_response(w).frdata.ravel()
    hl = plant_tf(PAPER_A1, "theta_l").frequency_response(w).frdata.ravel()
    np.testing.assert_allclose(hl, hm - ht / PAPER_A1.K, rtol=1e-9)


def test_clamped_needs_parameters():
    p = JointParams(Jc=1, bc=50, Jl=5, bl=20, K=18000)
    with pytest.raises(ParameterError, match="Jl_fixed"):
        plant_tf(p, "tau_J", "fixed")
