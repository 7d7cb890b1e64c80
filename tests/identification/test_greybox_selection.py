"""The refinement's model selection, ripple spectrum and failure path.

Goals (the identification's): each side's chosen friction model is the true one; Jc, Jl, K
within 3 %, bc within 10 %, viscous bl within 25 %, Coulomb within 20 %, ripple amplitude
within 10 % and period within 2 %; a log whose content is implausible ends with exit 1 and one
line (JSON under --json), never a traceback.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from lbrtrack.cli.main import main
from lbrtrack.errors import FitError, ParameterError
from lbrtrack.identification.excitation import ChirpSpec
from lbrtrack.identification.greybox import GreyBoxOptions, fit_greybox
from lbrtrack.identification.pipeline import identify_logs
from lbrtrack.identification.ripple import ripple_period_candidates
from lbrtrack.identification.selection import (
    FrictionModel,
    autocorrelation_time,
    information_criterion,
)
from lbrtrack.identification.spectra import LowCoherenceWarning
from lbrtrack.model import PAPER_A1
from lbrtrack.recording import make_log, write_log
from lbrtrack.testing.greybox_bench import BENCH_JOINTS, bench_log, unseen_joints

from .conftest import OFF_JOINT, simulate

NO_STRIBECK = BENCH_JOINTS[3]
FAR_RIPPLE = BENCH_JOINTS[4]
_REL = {"Jc": 0.03, "Jl": 0.03, "K": 0.03, "bc": 0.10, "bl": 0.25}


def _identify(log):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowCoherenceWarning)
        return identify_logs(log)


def _check(result, joint) -> None:
    truth = joint.truth()
    gb = result.greybox
    e = gb.estimates
    for key, tol in _REL.items():
        assert e[key].value == pytest.approx(truth[key], rel=tol), key
    for key in ("link_coulomb", "motor_coulomb"):
        assert abs(e[key].value - truth[key]) <= max(0.2 * truth[key], 0.1), key
    assert e["ripple_amplitude"].value == pytest.approx(truth["ripple_amplitude"], rel=0.10)
    assert e["ripple_period"].value == pytest.approx(truth["ripple_period"], rel=0.02)
    low, high = e["ripple_period"].low, e["ripple_period"].high
    assert low < e["ripple_period"].value < high


def test_a_joint_without_stribeck_gets_coulomb_only_on_both_sides():
    """Link Coulomb 3 N m (no Stribeck) on a viscous 14 N m s/rad link, motor Coulomb 0.8."""
    result = _identify(bench_log(NO_STRIBECK, repeats=2))
    gb = result.greybox
    assert (gb.motor_model, gb.link_model) == NO_STRIBECK.models()
    assert NO_STRIBECK.models() == (FrictionModel.COULOMB, FrictionModel.COULOMB)
    assert not gb.estimates["link_stribeck"].fitted and gb.estimates["link_stribeck"].value == 0
    _check(result, NO_STRIBECK)
    sel = result.as_dict()["refinement"]["model_selection"]
    assert sel["motor"] == "viscous+coulomb" and sel["link"] == "viscous+coulomb"
    runner = sel["runner_up"]
    assert runner["bic_margin"] > 0.0 or not runner["supported"]
    assert len(sel["candidates"]) >= 5  # V, C, S on each side around the middle candidate


@pytest.fixture(scope="module")
def far_ripple():
    """The far-ripple joint's full 40 s bench log, identified (shared by the tests below)."""
    return _identify(bench_log(FAR_RIPPLE, repeats=5))


def test_a_ripple_far_from_a1s_period_is_found(far_ripple):
    """A ripple of 0.126 rad of motor travel (A1's: 0.0196 rad)."""
    _check(far_ripple, FAR_RIPPLE)


def test_the_sticking_motor_is_not_taken_for_a_link_stribeck_effect(far_ripple):
    """The 40 s log of the far-ripple joint: the link has Coulomb 3 N m and no Stribeck term,
    the motor the simulator's stuck band (its compensation off below 0.01 rad/s). With a
    Gaussian motor excess the link took a supported 0.55 N m excess [0.17, 0.93] that the
    held-back segments preferred by 556 in BIC; the plateau shape leaves it nothing to absorb."""
    gb = far_ripple.greybox
    assert FAR_RIPPLE.models() == (FrictionModel.STRIBECK, FrictionModel.COULOMB)
    assert (gb.motor_model, gb.link_model) == FAR_RIPPLE.models()
    assert not gb.estimates["link_stribeck"].fitted and gb.estimates["link_stribeck"].value == 0
    # the motor's plateau: height (referred to tau_d) between the moving and the break-away
    # level without compensation (1.2 and 2 N m), its edge near the deadzone's 0.01 rad/s
    assert 1.2 <= gb.estimates["motor_stribeck"].value <= 2.0
    assert 0.007 <= gb.estimates["motor_stribeck_velocity"].value <= 0.015
    sel = far_ripple.as_dict()["refinement"]["model_selection"]
    link_stribeck = [c for c in sel["candidates"] if c["link"] == "viscous+coulomb+stribeck"]
    assert link_stribeck and all(c["bic"] > sel["bic"] or not c["supported"] for c in link_stribeck)
    motor = far_ripple.as_dict()["friction"]["motor"]
    assert motor["stribeck_exponent"] == 8.0 and motor["model"] == "viscous+coulomb+stribeck"


def test_the_motor_excess_shape_is_checked():
    assert GreyBoxOptions().motor_stribeck_exponent == 8.0
    assert GreyBoxOptions(motor_stribeck_exponent=2).motor_stribeck_exponent == 2.0
    for bad in (0.5, 40.0, True, "8", math.nan):
        with pytest.raises(ParameterError, match="motor_stribeck_exponent"):
            GreyBoxOptions(motor_stribeck_exponent=bad)


def test_the_spectrum_offers_each_period_with_an_interval():
    """Two position-periodic torques plus velocity-dependent friction and noise."""
    rng = np.random.default_rng(1)
    t = np.arange(40000) * 1e-3
    theta = 0.15 * np.sin(2 * np.pi * 0.3 * t) + 0.05 * np.sin(2 * np.pi * 2.1 * t)
    speed = np.gradient(theta, 1e-3)
    periods = (0.0196, 0.09)
    y = 1.5 * np.sin(2 * np.pi * theta / periods[0] + 0.3) + 0.8 * np.sin(
        2 * np.pi * theta / periods[1] - 1.0
    )
    y += 2.0 * np.tanh(speed / 0.005) + 0.3 * rng.standard_normal(len(t))
    found = ripple_period_candidates(theta, y, speed, (2 * math.pi / 1000, 2 * math.pi / 20))
    assert 2 <= len(found) <= 3
    for period, amp in zip(periods, (1.5, 0.8), strict=True):
        best = min(found, key=lambda c: abs(c.period / period - 1))
        assert best.period == pytest.approx(period, rel=0.01)
        assert best.amplitude == pytest.approx(amp, rel=0.15)
        assert best.period_ci95[0] < period < best.period_ci95[1]
    assert found[0].period == pytest.approx(periods[0], rel=0.01)  # the stronger first


def test_the_criterion_counts_correlated_samples_once():
    rng = np.random.default_rng(2)
    white = rng.standard_normal((4000, 8))
    assert autocorrelation_time(white) == pytest.approx(1.0, abs=0.3)
    ar = np.zeros((4000, 8))
    for k in range(1, 4000):
        ar[k] = 0.9 * ar[k - 1] + white[k]
    assert autocorrelation_time(ar) == pytest.approx((1 + 0.9) / (1 - 0.9), rel=0.25)
    # one more parameter must buy at least ln(n_eff)/n_eff of relative RSS
    n, n_eff = 10000, 500.0
    base = information_criterion(1.0 * n, n, 10, n_eff)
    assert information_criterion(0.995 * n, n, 11, n_eff) > base
    assert information_criterion(0.98 * n, n, 11, n_eff) < base


@pytest.fixture(scope="module")
def implausible(tmp_path_factory):
    """A chirp log of plausible format whose theta_m is tau_d / 1000."""
    log = simulate(OFF_JOINT, chirp=ChirpSpec(repeats=2))
    cols = {k: np.asarray(v) for k, v in log.columns.items()}
    cols["theta_m"] = cols["tau_d"] / 1000.0
    path = tmp_path_factory.mktemp("implausible") / "free.csv"
    write_log(path, cols, dict(log.metadata))
    return path, make_log(cols, metadata=dict(log.metadata), source=str(path))


def test_an_implausible_log_ends_with_exit_1_and_one_line(implausible, capsys):
    path, log = implausible
    with pytest.raises(FitError, match="plausible"):
        fit_greybox(log, PAPER_A1.scaled(Jl=1e13), 1)
    capsys.readouterr()
    assert main(["identify", str(path)]) == 1
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lbrtrack identify: error: ")
    assert "plausible" in lines[0] and "Traceback" not in captured.err
    assert main(["identify", str(path), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["exit"] == 1 and "plausible" in data["error"]


def test_the_unseen_joints_are_drawn_reproducibly_within_their_ranges():
    """``bench_greybox.py --unseen``: the same seed, the same joints; the first has a real link
    Stribeck effect; every true model occurs on the link, Stribeck and Coulomb on the motor."""
    joints = unseen_joints(4, seed=2026)
    assert joints == unseen_joints(4, seed=2026) and joints != unseen_joints(4, seed=7)
    models = [j.models() for j in joints]
    assert models[0][1] is FrictionModel.STRIBECK
    assert {m[1] for m in models} == {FrictionModel.STRIBECK, FrictionModel.COULOMB}
    assert {m[0] for m in models} == {FrictionModel.STRIBECK, FrictionModel.COULOMB}
    for j in joints:
        truth = j.truth()
        for key in ("Jc", "bc", "Jl", "K"):
            assert 0.75 <= truth[key] / getattr(PAPER_A1, key) <= 1.35, key
        assert 0.5 <= truth["link_coulomb"] <= 4.0 and 8.0 <= truth["bl"] <= 25.0
        assert 0.008 <= truth["ripple_period"] <= 0.15
        j.config()  # a valid simulator configuration
