"""The position-mode interpolator's feasibility stage (Sec. II; Fig. 2's > 5 cm, Fig. 3, Sec. V)."""

from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.experiments.runner import run_tracking
from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities, PositionModeConfig
from lbrtrack.simulation import experiments as ex
from lbrtrack.simulation.position_mode import Interpolator
from lbrtrack.targets.conditioning import ConditioningConfig, TargetConditioner
from lbrtrack.targets.lockstep import condition_lockstep
from lbrtrack.targets.mapping import A1PointingMapping
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

R = 0.8  # tip radius, m
LINEAR = PositionModeConfig(feasibility=False)


def _with(pm: PositionModeConfig, nonideal: NonIdealities | None = None) -> JointSimConfig:
    cfg = JointSimConfig() if nonideal is None else JointSimConfig(nonideal=nonideal)
    return replace(cfg, position_mode=pm)


def _follow(cfg: JointSimConfig, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(link, interpolator output) after each 1 kHz command sample."""
    sim = JointSimulator(cfg)
    sim.reset(float(command[0]))
    link = np.empty(command.size)
    interp = np.empty(command.size)
    for k, c in enumerate(command.tolist()):
        sim.step_position(c)
        link[k] = sim.true_theta_l
        interp[k] = sim.interpolated_position
    return link, interp


def _streamed_hand(duration: float, seed: int = 0) -> tuple[np.ndarray, SyntheticHand]:
    """The synthetic hand as a client streams raw tracker frames: latest 120 Hz frame, 1 kHz."""
    hand = SyntheticHand(SyntheticHandConfig(seed=seed, duration=duration))
    src = PathSource(hand, latency=0.012, processing=0.008, noise=1e-4, seed=1).start(0.0)
    mapping = A1PointingMapping(tip_radius=R)
    theta = float(hand.cylindrical(np.array([0.0]))[0, 0])
    command = np.empty(round(duration / 0.001))
    for k in range(command.size):
        for s in src.pending(k * 0.001):
            theta = mapping.angle(s.position, theta)
        command[k] = theta
    return command, hand


def test_streamed_hand_is_followed_centimetres_late():
    """Fig. 2: position mode following a motion-captured hand: tip errors above 5 cm."""
    command, _ = _streamed_hand(8.0)
    keep = slice(1000, None)
    link, _ = _follow(JointSimConfig(), command)
    err = R * np.abs(command - link)[keep]
    assert 0.05 < err.max() < 0.2  # several cm, not a runaway (measured 13.9 cm)
    assert 0.01 < np.sqrt(np.mean(err**2)) < 0.06  # measured 4.2 cm
    # the limits cause it: the linear filter alone stays near 1 cm on the same stream
    link_lin, _ = _follow(_with(LINEAR), command)
    assert R * np.abs(command - link_lin)[keep].max() < 0.015


def test_conditioned_hand_through_position_mode_is_centimetres_off():
    """Issue 7: the built-in position mode on the conditioned hand, tip error of several cm."""
    duration = 12.0
    hand = SyntheticHand(SyntheticHandConfig(seed=0, duration=duration))
    src = PathSource(hand, latency=0.012, processing=0.008, noise=1e-4, seed=1).start(0.0)
    theta0 = float(hand.cylindrical(np.array([0.0]))[0, 0])
    cond = TargetConditioner(A1PointingMapping(tip_radius=R), ConditioningConfig(), theta0=theta0)
    run = condition_lockstep(src.pending, cond, duration + 0.6)
    pm = run_tracking(["position-mode"], run.as_trajectory(), JointSimConfig()).run("position-mode")
    keep = pm.t > 1.0
    err = R * np.abs(pm.theta_l_des - pm.theta_l_true)[keep]
    assert 0.04 < err.max() < 0.2  # measured 10.2 cm (linear filter alone: 0.7 cm)


def test_limits_are_never_exceeded():
    """|a| <= A and |a'| <= J for any command (a 120 Hz tremor-laden stream and a 0.5 rad step)."""
    pm = PositionModeConfig()
    dt, n_sub = 0.001, 2
    h = dt / n_sub
    command, _ = _streamed_hand(4.0, seed=2)
    command = np.concatenate([command, np.full(2500, command[-1] + 0.5)])
    it = Interpolator(pm, dt, n_sub)
    it.reset(float(command[0]))
    acc = np.empty(command.size)
    vel = np.empty(command.size)
    outs = np.empty(command.size * n_sub)
    for k, c in enumerate(command.tolist()):
        it.update(c)
        acc[k], vel[k] = it.acceleration, it.velocity
        outs[k * n_sub : (k + 1) * n_sub] = it.outputs
    tol = 1e-9
    assert np.max(np.abs(acc)) <= pm.max_acceleration + tol
    assert np.max(np.abs(acc)) > 0.99 * pm.max_acceleration  # the limit is reached
    # per sample (n_sub sub-steps) the acceleration changes by at most J dt
    assert np.max(np.abs(np.diff(acc))) <= pm.max_jerk * dt + tol
    assert np.max(np.abs(vel)) <= pm.max_velocity * 1.001
    # the output's acceleration: at most A plus the reversal zero's r J
    out_acc = np.diff(outs, 2) / h**2
    assert np.max(np.abs(out_acc)) <= pm.max_acceleration + pm.reversal * pm.max_jerk + 1e-6
    assert it.output == pytest.approx(command[-1], abs=1e-6)  # settles at rest


def test_lag_grows_with_command_acceleration():
    """Within the limits the feasibility stage adds a (1/g_a + T_f)/g_v; beyond them it runs away.

    Without the reversal zero the output is the feasibility stage's position itself and the
    linear filter's the double pole's, so their difference is the stage's own lag.
    """
    pm = PositionModeConfig(reversal=0.0)
    cfg = _with(pm, NonIdealities.off())
    t = np.arange(1, 601) * cfg.dt
    extra = []
    accelerations = (0.2, 0.4, 0.8, 1.6, 1.9)
    for a in accelerations:
        command = 0.5 * a * t**2
        _, out = _follow(cfg, command)
        _, out_lin = _follow(_with(replace(LINEAR, reversal=0.0), NonIdealities.off()), command)
        extra.append(out_lin[-1] - out[-1])
    lag = np.array(extra)
    predicted = np.array([Interpolator.lag(0.0, pm, a) for a in accelerations])
    # the correction's linear range (measured 0.92 of the formula: the sub-step delays)
    np.testing.assert_allclose(lag[:3], predicted[:3], rtol=0.1)
    # ... and faster than proportional once the braking law's square root takes over
    per_unit = lag / np.array(accelerations)
    assert np.all(np.diff(per_unit) > -1e-12)
    assert per_unit[-1] > 1.3 * per_unit[0]
    a = 4.0  # beyond max_acceleration: the lag grows while the command accelerates
    command = 0.5 * a * t**2
    _, out = _follow(cfg, command)
    lag = command - out
    assert lag[-1] > 1.5 * lag[299] > 0.01
    assert lag[-1] == pytest.approx(0.5 * (a - pm.max_acceleration) * t[-1] ** 2, rel=0.15)


def test_fig3_signature_with_the_limits():
    """Velocity step: smoothed start, small initial reversal, constant lag while it moves."""
    cfg = JointSimConfig(nonideal=NonIdealities.off())
    pm = cfg.position_mode
    v, n = 0.5, 2000
    cmd = np.concatenate([np.zeros(10), v * np.arange(1, n + 1) * cfg.dt])
    _, out = _follow(cfg, cmd)
    assert out[10:20].min() < 0.0  # initial direction reversal
    assert out.min() > -0.1 * v * pm.reversal  # ... and a small one
    vel = np.diff(out) / cfg.dt
    assert np.max(np.abs(np.diff(vel))) / cfg.dt < pm.max_acceleration + pm.reversal * pm.max_jerk
    lag = cmd - out
    settled = lag[-1]
    # v (2T + r - dt/2) vs. the held samples, less r times the velocity ripple of the held
    # staircase that reaches the linear filter's zero (x2' at a sample's end) but not the
    # feasibility stage's smooth velocity: within 15 %
    assert settled == pytest.approx(Interpolator.lag(v, pm) - v * cfg.dt / 2, rel=0.15)
    np.testing.assert_allclose(lag[1200:], settled, rtol=1e-3)  # constant while it moves ...
    assert lag[20:].min() > 0.999 * settled  # ... never re-converging to the command
    assert lag[10:400].max() > 10 * settled  # the feasibility stage's start-up lag


def test_linear_filter_alone_keeps_the_old_signature():
    """``feasibility=False``: the linear filter's Fig. 3 signature, exactly as before."""
    cfg = _with(LINEAR, NonIdealities.off())
    v = 0.5
    cmd = np.concatenate([np.zeros(10), v * np.arange(1, 1501) * cfg.dt])
    _, out = _follow(cfg, cmd)
    assert out[10:20].min() < 0.0
    assert out.min() > -0.1 * v * LINEAR.reversal
    expected = v * (2 * LINEAR.smoothing + LINEAR.reversal - cfg.dt / 2)
    np.testing.assert_allclose((cmd - out)[60:], expected, rtol=0.02)
    wave = ex.square_wave(cfg.dt, acceleration=1.2, half_period=0.5, cycles=1)
    assert 0.002 < ex.position_mode_tracking_error(_with(LINEAR), wave) < 0.004


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("max_acceleration", 0.0),
        ("max_jerk", -1.0),
        ("max_velocity", float("nan")),
        ("braking_share", 1.5),
        ("feedforward_smoothing", 0.0),
        ("feasibility", 1),
    ],
)
def test_bad_feasibility_parameters_are_refused(key, value):
    with pytest.raises(ParameterError, match=key):
        PositionModeConfig(**{key: value})
