"""Friction from torque steps (Fig. 4) and the added-inertia validation (Sec. IV)."""

import math

import numpy as np
import pytest

from lbrtrack.errors import LogError, ParameterError
from lbrtrack.identification.excitation import SafetyBounds, TorqueSteps
from lbrtrack.identification.fit import fit_free
from lbrtrack.identification.friction import (
    SteadyPoint,
    fit_friction,
    load_friction,
    steady_state_points,
)
from lbrtrack.identification.spectra import estimate_responses
from lbrtrack.identification.validate import validate_added_inertia
from lbrtrack.model import PAPER_A1, load_params, save_params
from lbrtrack.model.friction import LinkFriction

from .conftest import OFF_JOINT, simulate
from .linear_sim import LinearJoint, record


def _steps_log(params, **sensor):
    steps = TorqueSteps(levels=(2.0, 4.0, 6.0, 8.0), hold=2.0)
    joint = LinearJoint(params, **sensor)
    log, _ = record(joint, steps.signal(1e-3), bounds=SafetyBounds(max_position=3.0))
    return log


def test_linear_joint_steps_give_bl_and_the_sensor_offset():
    log = _steps_log(PAPER_A1, torque_offset=0.2)
    points = steady_state_points(log, link_inertia=PAPER_A1.Jl)
    assert len(points) == 8 and not any(p.stuck for p in points)
    for p in points:  # eq. 2 with the residual inertial torque removed: tau_J = bl omega
        assert p.tau_J - 0.2 == pytest.approx(PAPER_A1.bl * p.omega, rel=0.01, abs=0.02)
        assert p.omega == pytest.approx(p.tau_d / PAPER_A1.bl, rel=0.03)  # nearly settled
    fit = fit_friction(points)
    assert fit.curve.viscous == pytest.approx(PAPER_A1.bl, rel=0.01)
    assert fit.curve.coulomb < 0.05
    assert fit.torque_offset == pytest.approx(0.2, abs=0.02)


def test_without_inertia_correction_the_settling_tail_biases_bl():
    log = _steps_log(PAPER_A1)
    raw = fit_friction(steady_state_points(log, link_inertia=0.0)).curve.viscous
    corrected = fit_friction(steady_state_points(log, link_inertia=PAPER_A1.Jl)).curve.viscous
    assert abs(corrected / PAPER_A1.bl - 1) < 0.01 < abs(raw / PAPER_A1.bl - 1)


def test_coulomb_points_and_static_bracket():
    true = LinkFriction(
        coulomb=3.0, viscous=10.0, static=5.0, stribeck_velocity=0.02, smoothing=0.005
    )
    points = [SteadyPoint(4.0, 0.0, 4.0, True, 0, 1), SteadyPoint(-4.0, 0.0, -4.0, True, 0, 1)]
    for w in (0.2, 0.4, 0.8, -0.2, -0.4, -0.8):
        points.append(SteadyPoint(0.0, w, true.evaluate(w) + 0.1, False, 0, 1))
    fit = fit_friction(points)
    assert fit.curve.coulomb == pytest.approx(3.0, abs=1e-6)
    assert fit.curve.viscous == pytest.approx(10.0, abs=1e-6)
    assert fit.torque_offset == pytest.approx(0.1, abs=1e-6)
    assert 4.0 <= fit.curve.static <= 5.0  # between stuck (4 N m) and the smallest moving point


def test_friction_curve_evaluate_is_odd_smooth_and_scalar():
    c = LinkFriction(coulomb=2.0, viscous=12.0, static=3.0, stribeck_velocity=0.05, smoothing=0.005)
    assert c.evaluate(0.0) == 0.0
    assert c.evaluate(0.5) == pytest.approx(2.0 + 6.0, rel=1e-6)
    assert c.evaluate(-0.5) == -c.evaluate(0.5)
    assert c.evaluate(0.01) == pytest.approx(math.tanh(2.0) * (2.0 + math.exp(-0.04)) + 0.12)
    assert isinstance(c.evaluate(0.3), float)
    with pytest.raises(ParameterError, match="static"):
        LinkFriction(coulomb=3.0, viscous=1.0, static=2.0)
    with pytest.raises(ParameterError, match="viscous"):
        LinkFriction(coulomb=1.0, viscous=-1.0, static=2.0)


def test_friction_table_round_trip(tmp_path):
    c = LinkFriction(coulomb=2.0, viscous=12.0, static=3.0)
    path = tmp_path / "p.toml"
    save_params(PAPER_A1, path, extra={"friction": c.as_dict()})
    assert load_friction(path) == c
    assert load_params(path) == PAPER_A1
    save_params(PAPER_A1, path)
    assert load_friction(path) is None
    path.write_text("[joint]\nJc=1\nbc=1\nJl=1\nbl=1\nK=1\n[friction]\ncoulomb = 1.0\n")
    with pytest.raises(ParameterError, match=r"p\.toml \[friction\]: missing.*viscous"):
        load_friction(path)


def test_too_few_moving_points_and_no_steps():
    stuck = [SteadyPoint(1.0, 0.0, 1.0, True, 0, 1)] * 4
    with pytest.raises(LogError, match="moving steady states"):
        fit_friction(stuck)
    chirp_log = _steps_log(PAPER_A1)
    cols = dict(chirp_log.columns)
    cols["tau_d"] = np.sin(np.arange(len(chirp_log)) * 1e-2)
    from lbrtrack.recording import make_log

    with pytest.raises(LogError, match=r"chirp\.csv: no constant nonzero 'tau_d' run"):
        steady_state_points(make_log(cols, source="chirp.csv"))


def test_added_inertia_prediction(off_free_log):
    fit = fit_free(estimate_responses(off_free_log, (0.5, 50.0)))
    added_log = simulate(OFF_JOINT, added=3.09, seed=5)
    measured = estimate_responses(added_log, (0.5, 50.0))
    good = validate_added_inertia(fit.params, measured, added=3.09, delay=fit.delay)
    assert good.predicted.Jl == pytest.approx(OFF_JOINT.Jl + 3.09, rel=0.02)
    assert good.relative_error_median["tau_J"] < 0.01
    assert good.relative_error_median["theta_m"] < 0.02
    # the paper's own parameters (not this joint's) predict it much worse
    bad = validate_added_inertia(PAPER_A1, measured, added=3.09, delay=fit.delay)
    for out in ("theta_m", "tau_J"):
        assert bad.relative_error_median[out] > 5 * good.relative_error_median[out]


def test_simulator_link_friction_recovered_from_steps():
    """With every paper non-ideality on, the steps recover the simulator's link friction curve."""
    from lbrtrack.identification.excitation import SimulatorConnection, run_experiment
    from lbrtrack.recording import make_log
    from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities

    ni = NonIdealities.paper()
    sim = JointSimulator(JointSimConfig(params=PAPER_A1, nonideal=ni), seed=0)
    sim.reset()
    steps = TorqueSteps()
    result = run_experiment(
        SimulatorConnection(sim), steps.signal(1e-3), bounds=SafetyBounds(max_position=2.5)
    )
    assert result.completed, result.reason
    points = steady_state_points(make_log(result.columns), link_inertia=PAPER_A1.Jl)
    fit = fit_friction(points)
    true = ni.link_friction
    assert fit.curve.coulomb == pytest.approx(true.coulomb, rel=0.10)
    assert fit.curve.viscous == pytest.approx(true.viscous, rel=0.05)
    assert true.coulomb <= fit.curve.static <= 1.5 * true.static
    assert fit.torque_offset == pytest.approx(ni.sensors.torque_offset, abs=0.05)
