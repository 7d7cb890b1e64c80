"""Parametric fit accuracy on simulator logs (issue goals) and convergence from the paper preset."""

import numpy as np
import pytest

from lbrtrack.identification.excitation import ChirpSpec, WeakPositionLoop
from lbrtrack.identification.fit import fit_fixed, fit_free, fit_joint, residual_report
from lbrtrack.identification.spectra import estimate_responses
from lbrtrack.model import PAPER_A1

from .conftest import OFF_JOINT, simulate
from .linear_sim import LinearJoint, record

BAND = (0.5, 50.0)


def _err(fitted, true, name):
    return getattr(fitted, name) / getattr(true, name) - 1.0


def _check(fitted, true, tolerances):
    errors = {k: round(100 * _err(fitted, true, k), 2) for k in tolerances}
    for name, tol in tolerances.items():
        assert abs(_err(fitted, true, name)) < tol, (name, errors)


ISSUE_TOLERANCES = {"Jc": 0.02, "Jl": 0.02, "K": 0.02, "bc": 0.05, "bl": 0.15}


def test_free_space_fit_meets_the_issue_goals(off_free_log):
    rs = estimate_responses(off_free_log, BAND)
    fit = fit_free(rs)  # starts from the paper's preset
    _check(fit.params, OFF_JOINT, ISSUE_TOLERANCES)
    assert fit.delay == 1  # the simulator's sensors lag one sample
    # intervals: narrow and consistent with the error (errors within ~4 sigma)
    for name in ("Jc", "Jl", "K", "bc", "bl"):
        est = fit.estimates[name]
        assert est.low < est.value < est.high
        assert est.relative_std < 0.05
        assert abs(_err(fit.params, OFF_JOINT, name)) < 4 * est.relative_std + 0.003, name
    # residuals are at the noise level: no worse than those of the true parameters
    truth = residual_report(OFF_JOINT, [(rs, "free")], delay=1)
    for r, t in zip(fit.residuals, truth, strict=True):
        assert r.magnitude_db_rms < 1.05 * t.magnitude_db_rms, (r, t)
        assert r.phase_deg_rms < 1.05 * t.phase_deg_rms, (r, t)
    assert fit.residuals[1].output == "tau_J" and fit.residuals[1].magnitude_db_rms < 0.5


@pytest.mark.parametrize(
    "factors",
    [
        {"Jc": 0.7, "bc": 1.3, "Jl": 0.7, "bl": 1.3, "K": 0.7},
        {"Jc": 1.3, "bc": 0.7, "Jl": 0.75, "bl": 0.8, "K": 1.3},
        {"Jc": 0.75, "bc": 1.2, "Jl": 1.3, "bl": 1.25, "K": 0.72},
    ],
)
def test_other_joints_from_the_paper_preset(factors):
    true = PAPER_A1.scaled(**factors)
    log = simulate(true, seed=3)
    fit = fit_free(estimate_responses(log, BAND), start=PAPER_A1)
    _check(fit.params, true, ISSUE_TOLERANCES)


def test_a_wrist_sized_joint_from_the_paper_preset():
    """The simulator's A5 (Jl 17x, K 3.3x smaller than A1): the excitation scaled, not the fit."""
    from lbrtrack.simulation import ARM_PARAMS

    true = ARM_PARAMS[4]
    scale = (true.Jc + true.Jl) / (PAPER_A1.Jc + PAPER_A1.Jl)
    chirp = ChirpSpec(repeats=5, amplitude=30 * scale, max_rate=1500 * scale)
    log = simulate(true, chirp=chirp, loop_kp=10 * scale)
    fit = fit_free(estimate_responses(log, BAND), start=PAPER_A1)
    _check(fit.params, true, ISSUE_TOLERANCES)


def test_converges_from_generic_defaults_far_from_the_answer():
    """Noise-free linear joint, start 2x away in K and the inertias: the restarts find it."""
    true = PAPER_A1.scaled(Jc=1.3, Jl=0.7, K=1.3, bc=0.7, bl=1.3)
    start = PAPER_A1.scaled(Jc=0.6, Jl=1.6, K=0.5, bc=1.5, bl=0.6)
    joint = LinearJoint(true, encoder_resolution=0.0, torque_noise=0.0, delay=2)
    log, _ = record(joint, ChirpSpec(repeats=3).signal(1e-3), loop=WeakPositionLoop())
    fit = fit_free(estimate_responses(log, BAND, period=8.0), start=start)
    assert fit.delay == 2
    _check(fit.params, true, {k: 0.005 for k in ("Jc", "bc", "Jl", "K")} | {"bl": 0.05})


def test_clamped_fit_given_and_fitted_ke(off_free_log, off_fixed_log):
    free = estimate_responses(off_free_log, BAND)
    fixed = estimate_responses(off_fixed_log, BAND)
    base = fit_free(free).params
    given = fit_fixed(fixed, base, ke=OFF_JOINT.Ke)
    _check(given.params, OFF_JOINT, {"Jl_fixed": 0.05})
    assert not given.estimates["Ke"].fitted and given.params.Ke == OFF_JOINT.Ke
    fitted = fit_fixed(fixed, base)
    _check(fitted.params, OFF_JOINT, {"Jl_fixed": 0.05, "Ke": 0.05})
    both = fit_joint(free, fixed, ke=OFF_JOINT.Ke)
    _check(both.params, OFF_JOINT, ISSUE_TOLERANCES | {"Jl_fixed": 0.05})
    assert {r.environment for r in both.residuals} == {"free", "fixed"}


def test_ripple_and_friction_within_ten_percent():
    true = OFF_JOINT
    log = simulate(true, nonideal="paper", seed=1)
    fit = fit_free(estimate_responses(log, BAND, min_coherence=0.5))
    _check(fit.params, true, {"Jc": 0.10, "Jl": 0.10, "K": 0.10})


def test_environment_mismatch_is_refused(off_fixed_log):
    from lbrtrack.errors import LogError

    fixed = estimate_responses(off_fixed_log, BAND)
    with pytest.raises(LogError, match=r"fixed-sensors\.csv: recorded in environment 'fixed'"):
        fit_free(fixed)


def test_zero_delay_candidate_set_still_fits_with_a_lagged_log():
    """Forcing the wrong delay shows up as a worse cost (the delay search matters)."""
    true = PAPER_A1
    joint = LinearJoint(true, encoder_resolution=0.0, torque_noise=0.0, delay=1)
    log, _ = record(joint, ChirpSpec(repeats=3).signal(1e-3), loop=WeakPositionLoop())
    rs = estimate_responses(log, BAND, period=8.0)
    right = fit_free(rs, delays=(1,))
    wrong = fit_free(rs, delays=(0,))
    assert right.cost < 1e-3 * wrong.cost
    assert np.isclose(right.params.K, true.K, rtol=1e-3)
