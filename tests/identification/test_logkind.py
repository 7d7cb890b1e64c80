"""A log's kind from its signals: the project's own chirp and step experiments on the simulator,
ramps, tracking logs and single sinusoids, each recognised (or left unknown) for the reason the
module doc gives, and a command that needs another kind refused with what to run instead."""

from __future__ import annotations

import numpy as np
import pytest

from lbrtrack.identification.excitation import (
    ChirpSpec,
    SafetyBounds,
    SimulatorConnection,
    TorqueSteps,
    WeakPositionLoop,
    run_experiment,
)
from lbrtrack.identification.logkind import (
    MIN_SWEEP,
    LogKind,
    LogKindError,
    classify_log,
    require_kind,
)
from lbrtrack.recording import make_log

from .conftest import OFF_JOINT, simulate

DT = 1e-3


def _columns(tau_d: np.ndarray, theta_m: np.ndarray | None = None) -> dict[str, np.ndarray]:
    n = tau_d.size
    zero = np.zeros(n)
    return {
        "t": np.arange(n) * DT,
        "tau_d": tau_d,
        "theta_m": zero if theta_m is None else theta_m,
        "tau_J": zero,
    }


@pytest.fixture(scope="module")
def chirp_log():
    return simulate(OFF_JOINT, nonideal="paper")


@pytest.fixture(scope="module")
def step_log():
    from lbrtrack.simulation import JointSimConfig, JointSimulator

    sim = JointSimulator(JointSimConfig(), seed=1)
    sim.reset()
    bounds = SafetyBounds(max_position=2.5, max_velocity=5.0)  # as excite steps
    result = run_experiment(SimulatorConnection(sim), TorqueSteps().signal(DT), bounds=bounds)
    assert result.completed, result.reason
    return make_log(result.columns, source="steps.csv")


def test_the_simulated_chirp_is_a_chirp_sweeping_its_band(chirp_log):
    c = classify_log(chirp_log)
    assert c.kind is LogKind.CHIRP and c.signal == "tau_exc"
    # the default chirp sweeps 0.5-50 Hz; the 5th-95th percentiles of the half-period
    # frequency lie inside it and span more than the threshold
    lo, hi = c.f_range_hz
    assert 0.5 <= lo < 5.0 and 30.0 < hi <= 50.0
    assert c.sweep >= MIN_SWEEP and c.smooth_share > 0.95
    # five 8 s periods of 0.5 -> 50 Hz: about 5 x 2 x 8 x 49.5 / ln(100) = 860 half-periods,
    # less those inside the fades and under the hysteresis at the slow start
    assert 600 < c.half_periods < 900


def test_a_chirp_without_its_excitation_column_is_still_a_chirp(chirp_log):
    """Through the weak position loop (tau_d = tau_exc + loop torque) the zero crossings move
    at the slow start, not the sweep."""
    cols = {k: chirp_log.columns[k] for k in ("t", "tau_d", "theta_m", "tau_J")}
    c = classify_log(make_log(cols))
    assert c.kind is LogKind.CHIRP and c.signal == "tau_d"


def test_a_chirp_over_a_bias_velocity_carrier_is_a_chirp():
    from lbrtrack.simulation import JointSimConfig, JointSimulator

    sim = JointSimulator(JointSimConfig(), seed=2)
    sim.reset()
    spec = ChirpSpec(amplitude=15.0, repeats=3)
    loop = WeakPositionLoop(bias_velocity=0.3)
    res = run_experiment(SimulatorConnection(sim), spec.signal(DT), loop=loop)
    cols = {k: res.columns[k] for k in ("t", "tau_d", "theta_m", "tau_J")}  # carrier in tau_d
    assert classify_log(make_log(cols)).kind is LogKind.CHIRP


def test_torque_steps_are_steps_with_their_levels(step_log):
    c = classify_log(step_log)
    assert c.kind is LogKind.STEP
    # seven levels, each +level then -level: 14 held non-zero levels, 2 jumps per level and
    # the two returns to rest between pairs (7 x 3 = 21 changes of the command)
    assert c.levels == 14 and c.jumps == 21
    assert c.flat_share > 0.999


def test_a_torque_ramp_and_a_constant_velocity_run_are_ramps():
    n = 20000
    t = np.arange(n) * DT
    assert classify_log(make_log(_columns(0.5 * t))).kind is LogKind.RAMP
    triangle = np.interp(t, [0.0, 5.0, 10.0, 15.0, 20.0], [0.0, 10.0, 0.0, -10.0, 0.0])
    assert classify_log(make_log(_columns(triangle))).kind is LogKind.RAMP
    noise = 1e-5 * np.random.default_rng(0).normal(size=n)  # the encoder's
    steady = _columns(np.full(n, 5.0), 0.3 * t + noise)
    assert classify_log(make_log(steady)).kind is LogKind.RAMP
    # the same command with the motor stuck is no ramp
    stuck = _columns(np.full(n, 5.0), noise)
    assert classify_log(make_log(stuck)).kind is LogKind.UNKNOWN


@pytest.mark.parametrize("f_hz", [1.0, 20.0])
def test_one_sinusoid_is_not_a_chirp(f_hz):
    t = np.arange(20000) * DT
    c = classify_log(make_log(_columns(10.0 * np.sin(2 * np.pi * f_hz * t))))
    assert c.kind is LogKind.UNKNOWN
    assert c.sweep == pytest.approx(1.0, abs=0.02)
    assert c.f_range_hz[0] == pytest.approx(f_hz, rel=0.01)


def test_a_multisine_and_noise_are_unknown():
    t = np.arange(20000) * DT
    multisine = sum(np.sin(2 * np.pi * f * t + f) for f in (0.5, 1.3, 3.7, 9.1, 22.0, 41.0))
    c = classify_log(make_log(_columns(multisine)))
    assert c.kind is LogKind.UNKNOWN and c.smooth_share < 0.5
    noise = np.random.default_rng(1).normal(0.0, 5.0, t.size)
    assert classify_log(make_log(_columns(noise))).kind is LogKind.UNKNOWN


def test_a_tracking_log_is_unknown():
    from lbrtrack.experiments.runner import run_tracking
    from lbrtrack.simulation import JointSimConfig
    from lbrtrack.trajectories import AccelSquareWave

    run = run_tracking(["pd"], AccelSquareWave(1.2, 0.5, cycles=2, start=0.2), JointSimConfig())
    cols = run.runs[0].log_columns()
    log = make_log({k: cols[k] for k in ("t", "tau_d", "theta_m", "tau_J")})
    assert classify_log(log).kind is LogKind.UNKNOWN


def test_a_constant_or_tiny_log_is_unknown():
    assert classify_log(make_log(_columns(np.zeros(100)))).kind is LogKind.UNKNOWN
    assert classify_log(make_log(_columns(np.array([1.0, 2.0])))).kind is LogKind.UNKNOWN


def test_require_kind_refuses_another_kind_naming_file_kinds_and_command(step_log, chirp_log):
    with pytest.raises(LogKindError) as caught:
        require_kind(
            step_log,
            (LogKind.CHIRP,),
            role="FREE.csv",
            instead={LogKind.STEP: "lbrtrack identify CHIRP.csv --steps steps.csv"},
        )
    err = caught.value
    text = str(err)
    assert "\n" not in text
    assert text.startswith("steps.csv (FREE.csv): a step log")
    assert "not a chirp log" in text and "lbrtrack excite chirp" in text
    assert text.endswith("run instead: lbrtrack identify CHIRP.csv --steps steps.csv")
    assert err.details() == {
        "file": "steps.csv",
        "kind_found": "step",
        "kind_needed": ["chirp"],
        "instead": "lbrtrack identify CHIRP.csv --steps steps.csv",
    }
    # the kind needed passes; an unknown one only when the caller accepts it
    assert require_kind(chirp_log, (LogKind.CHIRP,), role="FREE.csv").kind is LogKind.CHIRP
    t = np.arange(5000) * DT
    sine = make_log(_columns(np.sin(2 * np.pi * t)), source="sine.csv")
    with pytest.raises(LogKindError, match=r"^sine\.csv \(--steps\): of no recognised kind"):
        require_kind(sine, (LogKind.STEP,), role="--steps")
    passed = require_kind(sine, (LogKind.STEP,), role="--steps", accept_unknown=True)
    assert passed.kind is LogKind.UNKNOWN


def test_the_classification_is_json_ready(chirp_log):
    import json

    out = classify_log(chirp_log).as_dict()
    assert out["kind"] == "chirp"
    assert json.loads(json.dumps(out)) == out
