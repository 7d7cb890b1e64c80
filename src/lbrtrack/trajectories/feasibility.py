"""Refuse a desired trajectory the joint cannot follow before any session starts.

The position-mode client sends whatever path it is given, and a torque-mode controller only
faults on a reference limit once the arm is moving; :func:`check_trajectory_limits` samples the
whole path first (every ``dt`` s from 0 to its ``duration``) against a joint's
:class:`~lbrtrack.control.runtime.limits.JointLimits`:

- **position**: a trajectory is played relative to where A1 is when commanding starts, so only
  its *span* (largest minus smallest angle, rad) is known beforehand; it must fit the joint's
  range ``2 * position`` (the live controllers still check the absolute angle);
- **velocity**: ``|vel| <= velocity`` (rad/s) everywhere.

A violation raises :class:`~lbrtrack.errors.ParameterError` naming the limit, the value and the
time (s) where it is first exceeded.
"""

from __future__ import annotations

import math

import numpy as np

from lbrtrack.control.runtime.limits import A1_LIMITS, JointLimits
from lbrtrack.errors import ParameterError
from lbrtrack.trajectories.base import Trajectory

__all__ = ["check_trajectory_limits"]


def _samples(trajectory: Trajectory, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and the ``(5, n)`` evaluation of ``trajectory`` over its duration."""
    duration = float(trajectory.duration)
    if not math.isfinite(duration) or duration < 0.0:
        raise ParameterError(f"trajectory duration must be finite and >= 0 s, got {duration!r}")
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    return t, trajectory.evaluate(t)


def _first_span_violation(t: np.ndarray, pos: np.ndarray, span: float) -> float | None:
    """The first time (s) the running span of ``pos`` exceeds ``span`` (rad), or None."""
    width = np.maximum.accumulate(pos) - np.minimum.accumulate(pos)
    over = np.flatnonzero(width > span)
    return float(t[over[0]]) if over.size else None


def check_trajectory_limits(
    trajectory: Trajectory, limits: JointLimits = A1_LIMITS, dt: float = 1e-3, name: str = "A1"
) -> None:
    """Raise :class:`ParameterError` when ``trajectory`` breaks ``limits`` (see module doc).

    Args:
        trajectory: the desired path (relative angles, rad).
        limits: the joint's limits (default the iiwa 14's A1: 170 deg, 85 deg/s).
        dt: sampling step of the check, s (the 1 kHz loop's period).
        name: the joint's name in the message.
    """
    t, values = _samples(trajectory, dt)
    pos, vel = values[0], values[1]
    bad = np.flatnonzero(~np.isfinite(values[:2]).all(axis=0))
    if bad.size:
        raise ParameterError(f"trajectory is not finite at t = {t[bad[0]]:.3f} s")
    fast = np.flatnonzero(np.abs(vel) > limits.velocity)
    if fast.size:
        i = int(fast[0])
        raise ParameterError(
            f"trajectory exceeds the {name} velocity limit {limits.velocity:.4g} rad/s"
            f" ({math.degrees(limits.velocity):.0f} deg/s) at t = {t[i]:.3f} s"
            f" (|vel| = {abs(vel[i]):.4g} rad/s)"
        )
    t_span = _first_span_violation(t, pos, 2.0 * limits.position)
    if t_span is not None:
        raise ParameterError(
            f"trajectory exceeds the {name} position limit +-{limits.position:.4g} rad"
            f" (+-{math.degrees(limits.position):.0f} deg): its span passes"
            f" {2.0 * limits.position:.4g} rad at t = {t_span:.3f} s"
        )
