"""The grey-box refinement on the simulator's friction and ripple (the test bench).

Goals: Jc, Jl, K within 3 %, bc within 10 %, bl within 25 %, Coulomb levels within 20 % (an
absolute 0.1 N m where the truth is zero), under the simulator's sensor noise, delay and
quantisation; the linear result no worse on a linear log; the refined model's FRF matches the
measured H1 where the coherence is high.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from lbrtrack.identification.excitation import ChirpSpec
from lbrtrack.identification.greybox import fit_greybox
from lbrtrack.identification.nonlinearity import harmonic_content
from lbrtrack.identification.pipeline import identify_logs, save_identified
from lbrtrack.identification.spectra import LowCoherenceWarning
from lbrtrack.model.paramfile import read_param_file
from lbrtrack.testing.greybox_bench import BENCH_JOINTS, bench_log

from .conftest import OFF_JOINT, simulate

_REL = {"Jc": 0.03, "Jl": 0.03, "K": 0.03, "bc": 0.10, "bl": 0.25}


def _identify(log):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowCoherenceWarning)
        return identify_logs(log)


def _check_bench(result, joint, ripple: bool = True) -> None:
    truth = joint.truth()
    e = result.greybox.estimates
    for key, tol in _REL.items():
        assert e[key].value == pytest.approx(truth[key], rel=tol), key
        assert result.params.__getattribute__(key) == e[key].value  # the refinement applied
    for key in ("link_coulomb", "motor_coulomb"):
        assert abs(e[key].value - truth[key]) <= max(0.2 * truth[key], 0.1), key
    if ripple:
        assert e["ripple_amplitude"].value == pytest.approx(truth["ripple_amplitude"], rel=0.2)
        assert e["ripple_period"].value == pytest.approx(truth["ripple_period"], rel=0.03)


@pytest.fixture(scope="module")
def a1_result(paper_a1_identified):
    """The paper's A1 with the emulator's defaults, the full 40 s chirp log (its clamped log
    beside it: the refinement reads the free log only); shared with the clamped fit's test."""
    free, _, result = paper_a1_identified
    return free, result


def test_paper_a1_recovered_through_friction_and_ripple(a1_result):
    _, result = a1_result
    joint = BENCH_JOINTS[0]
    _check_bench(result, joint)
    # Stribeck on both sides (the link's static 3 over Coulomb 2; the motor's sticking)
    assert (result.greybox.motor_model, result.greybox.link_model) == joint.models()
    # the linear fit alone is off (the issue's +65 % bl): the refinement is what recovers it
    assert result.linear.estimates["bl"].value > 1.5 * joint.truth()["bl"]
    # ripple phase near the emulator's (0 rad), the link Coulomb within 6 % (5.3 %: the
    # motor's plateau takes a share of the reversals the Gaussian gave the link, 3.1 % then)
    e = result.greybox.estimates
    assert abs(e["ripple_phase"].value) < 0.2
    assert e["link_coulomb"].value == pytest.approx(2.0, rel=0.06)
    nl = result.nonlinearity
    assert nl.friction_dominated and "bl" in " ".join(nl.reasons)
    assert "--bias-velocity" in nl.warning()
    # the refined model's simulated FRF matches the measured one on coherent bins, better
    # than the linear fit's does
    assert nl.refined_frf_db_rms < 0.5 and nl.refined_frf_deg_rms < 5.0
    assert nl.refined_frf_db_rms < nl.linear_frf_db_rms


@pytest.mark.parametrize("index", [1, 2])
def test_bench_joints_recovered(index):
    joint = BENCH_JOINTS[index]
    # the light joint's weak ripple (0.8 N m under a 20 N m chirp) is found too: the spectrum
    # of the motor-equation residual against theta_m, not a scan around a guess
    result = _identify(bench_log(joint, repeats=5))
    _check_bench(result, joint)
    # both have a link Stribeck excess (static over Coulomb) and a sticking motor; the choice
    # is asserted on the bench's 40 s (on 24 s the light joint's motor gets Coulomb only)
    assert (result.greybox.motor_model, result.greybox.link_model) == joint.models()


def test_linear_log_keeps_the_linear_fit_and_refinement_agrees():
    log = simulate(OFF_JOINT, chirp=ChirpSpec(repeats=2))
    result = _identify(log)
    assert not result.refined
    for key in _REL:
        assert result.params.__getattribute__(key) == result.linear.estimates[key].value
        # the refinement itself lands within 0.5 % (Jc, Jl, K) / 2 % (bc, bl) of the truth
        tol = 0.005 if key in ("Jc", "Jl", "K") else 0.02
        got = result.greybox.estimates[key].value
        assert got == pytest.approx(getattr(OFF_JOINT, key), rel=tol), key
    assert not result.nonlinearity.friction_dominated
    assert result.greybox.estimates["link_coulomb"].value < 0.05


def test_json_and_parameter_file_carry_friction_and_ripple(a1_result, tmp_path):
    _, result = a1_result
    data = result.as_dict()
    for side in ("motor", "link"):
        for key in ("coulomb", "viscous", "stribeck_excess"):
            entry = data["friction"][side][key]
            assert entry["ci95"][0] <= entry["value"] <= entry["ci95"][1]
    for key in ("amplitude", "period", "phase"):
        entry = data["ripple"][key]
        assert entry["ci95"][0] <= entry["value"] <= entry["ci95"][1]
    assert data["linear_fit"]["bl"] > data["bl"]
    path = tmp_path / "identified.toml"
    save_identified(result, path)
    pf = read_param_file(path)
    assert pf.friction.coulomb == pytest.approx(data["friction"]["link"]["coulomb"]["value"])
    assert pf.friction.viscous == pytest.approx(pf.joint.bl)
    assert pf.motor_friction is not None
    assert pf.ripple.period == pytest.approx(data["ripple"]["period"]["value"])
    assert pf.ripple.amplitude[0] == pytest.approx(data["ripple"]["amplitude"]["value"])


def test_harmonics_show_an_odd_nonlinearity_only_with_friction(a1_result):
    log, _ = a1_result
    friction = harmonic_content(log)
    linear = harmonic_content(simulate(OFF_JOINT, chirp=ChirpSpec(repeats=2)))
    assert max(friction["odd_db"], friction["even_db"]) > linear["odd_db"] + 10.0
    assert math.isfinite(friction["h3_db"])


def test_too_short_a_log_is_refused():
    log = simulate(OFF_JOINT, chirp=ChirpSpec(repeats=2))
    from lbrtrack.errors import LogError
    from lbrtrack.recording import make_log

    short = make_log({k: np.asarray(v)[:1500] for k, v in log.columns.items()})
    with pytest.raises(LogError, match="too few"):
        fit_greybox(short, OFF_JOINT, 1)
