"""The arm's joint targets carry their acceleration: consistent with the published positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.targets.arm import (
    ArmConditioningConfig,
    ArmTargetConditioner,
    central_acceleration,
    smoothing_transition,
)
from lbrtrack.targets.ik import IKConfig, flange, solve_position
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic3d import SyntheticHand3D, SyntheticHand3DConfig

pytest.importorskip("pinocchio")

from lbrtrack.model.rigid import ArmDynamics
from lbrtrack.model.robot import load_robot_model

Q0 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, math.pi - 1.7, 0.0])


def _published(cfg: ArmConditioningConfig, ticks: int) -> np.ndarray:
    """Lockstep: the seven published segments ``(t, q, v, a, jerk)`` of every tick."""
    arm = ArmDynamics(load_robot_model("iiwa14"))
    ik = IKConfig.for_robot(load_robot_model("iiwa14"), q_rest=tuple(Q0))
    hand = SyntheticHand3D(SyntheticHand3DConfig(seed=1, duration=10.0))
    _, R0 = flange(arm, Q0)
    goal = hand.base_positions(np.array([0.0]))[0] + np.array(cfg.offset)
    cond = ArmTargetConditioner(arm, solve_position(arm, Q0, goal, R0, ik)[0], cfg, ik=ik)
    src = PathSource(hand, rate_hz=120.0, latency=0.012, noise=2e-4, seed=1)
    rows = []
    for k in range(ticks):
        t = k * cfg.tick_period
        for s in src.pending(t):
            cond.add_sample(s)
        cond.tick(t)
        rows.append([o.segment[:5] for o in cond.outputs])
    return np.array(rows)


def test_published_acceleration_is_the_second_difference_of_the_positions() -> None:
    cfg = ArmConditioningConfig(acceleration_feedforward=True, smoothing_hz=5.0)
    seg = _published(cfg, 1000)  # 4 s: reaches up to 1 m/s
    dt = cfg.tick_period
    q, v, a, jerk = seg[:, :, 1], seg[:, :, 2], seg[:, :, 3], seg[:, :, 4]
    # each segment ends exactly at the next tick's position
    end = q[:-1] + dt * (v[:-1] + 0.5 * dt * a[:-1])
    assert np.max(np.abs(end - q[1:])) < 1e-12
    assert np.all(jerk == 0.0)
    assert np.max(np.abs(a)) <= cfg.max_feedforward_acceleration
    # the acceleration over tick k against the mean of the positions' second differences at
    # its two ends (the look-ahead's prediction error: the samples that arrive meanwhile)
    sd = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / dt**2
    mean_sd = 0.5 * (sd[:-1] + sd[1:])
    err = a[1:-2] - mean_sd
    unclipped = np.abs(mean_sd) < cfg.max_feedforward_acceleration
    assert unclipped.mean() > 0.95
    assert np.max(np.abs(err[unclipped])) < 2.0  # rad/s^2 (measured 1.35)
    assert np.sqrt(np.mean(err[unclipped] ** 2)) < 0.3  # rad/s^2 (measured 0.15)
    assert np.sqrt(np.mean(a**2)) > 2.0  # the arm does accelerate (RMS 3.6 rad/s^2)
    # without the smoothing the hand prediction jumps at every sample and the look-ahead
    # misses the next tick by up to 20 rad/s^2
    raw = _published(ArmConditioningConfig(acceleration_feedforward=True), 1000)
    q, a = raw[:, :, 1], raw[:, :, 3]
    sd = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / dt**2
    assert np.max(np.abs(a[1:-2] - 0.5 * (sd[:-1] + sd[1:]))) > 10.0


def test_off_publishes_the_rate_only() -> None:
    seg = _published(ArmConditioningConfig(), 200)
    assert np.all(seg[:, :, 3] == 0.0) and np.all(seg[:, :, 4] == 0.0)
    dt = 0.004
    rate = np.diff(seg[:, :, 1], axis=0) / dt
    assert np.max(np.abs(rate - seg[:-1, :, 2])) < 1e-9


def test_central_acceleration_clips_and_keeps_the_end_position() -> None:
    dt = 0.004
    qd_prev, qd, qd_next = np.zeros(7), np.full(7, 0.04), np.full(7, 0.2)
    v0, a, _, clipped = central_acceleration(qd_prev, qd, qd_next, dt, 12.0)
    assert clipped and np.all(a == 12.0)  # (0.2 - 0) / 0.008 = 25 rad/s^2, clipped
    assert np.allclose(v0 * dt + 0.5 * a * dt**2, qd * dt, rtol=0, atol=1e-15)
    v0, a, _, clipped = central_acceleration(qd_prev, qd, np.full(7, 0.08), dt, 12.0)
    assert not clipped and a == pytest.approx(np.full(7, 10.0))


def test_smoothing_transition_is_the_triple_pole() -> None:
    w, dt = 2.0 * math.pi * 5.0, 0.004
    phi = smoothing_transition(w, dt)
    eig = np.linalg.eigvals(phi)
    assert np.allclose(eig, math.exp(-w * dt), atol=1e-4)  # a triple root: 1e-4 spread
    # a unit position correction after 0.2 s: (1 + w t + (w t)^2 / 2) e^(-w t)
    x = np.linalg.matrix_power(phi, 50) @ np.array([1.0, 0.0, 0.0])
    wt = w * 0.2
    assert x[0] == pytest.approx((1.0 + wt + 0.5 * wt * wt) * math.exp(-wt), rel=1e-9)
    with pytest.raises(ParameterError, match="smoothing_hz"):
        ArmConditioningConfig(smoothing_hz=-1.0)
    with pytest.raises(ParameterError, match="acceleration_feedforward"):
        ArmConditioningConfig(acceleration_feedforward=1)  # type: ignore[arg-type]


def test_linear_profile_starts_at_the_second_difference_and_is_continuous() -> None:
    cfg = ArmConditioningConfig(
        acceleration_feedforward=True, acceleration_profile="linear", smoothing_hz=5.0
    )
    seg = _published(cfg, 500)
    dt = cfg.tick_period
    q, v, a, jerk = seg[:, :, 1], seg[:, :, 2], seg[:, :, 3], seg[:, :, 4]
    end = q[:-1] + dt * (v[:-1] + dt * (0.5 * a[:-1] + dt * jerk[:-1] / 6.0))
    assert np.max(np.abs(end - q[1:])) < 1e-12
    sd = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / dt**2  # at ticks 1 .. n-2
    unclipped = np.abs(sd) < cfg.max_feedforward_acceleration
    assert unclipped.mean() > 0.95
    # the acceleration at a tick's start is the positions' second difference there
    assert np.max(np.abs(a[1:-1] - sd)[unclipped]) < 1e-6
    # and the segment's end meets the next start within the look-ahead's miss (rad/s^2)
    gap = a[:-1] + dt * jerk[:-1] - a[1:]
    assert np.sqrt(np.mean(gap**2)) < 0.5
    assert np.max(np.abs(jerk)) < 1.0e4  # below the controllers' jerk plausibility bound
    with pytest.raises(ParameterError, match="acceleration_profile"):
        ArmConditioningConfig(acceleration_profile="cubic")
