"""A trajectory tabulated on a uniform grid and read at the nearest grid point.

This is the form in which a trajectory reaches the native 1 kHz core (a preloaded table, no
Python per cycle). :class:`SampledTrajectory` reads the same table the same way on the Python
path, so both paths give the same reference, bit for bit, at every cycle. On the 1 kHz grid
of a live session the robot time since the anchor is a whole number of periods (to rounding),
so nearest-point reading returns the trajectory's own samples.
"""

from __future__ import annotations

import math

import numpy as np

from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.trajectories.base import Trajectory

__all__ = ["SampledTrajectory"]


class SampledTrajectory(Trajectory):
    """Rows ``(pos, vel, acc, jerk, snap)`` (SI) at ``t = k dt``, ``k = 0 .. N-1``.

    Parameters
    ----------
    table : array (N, 5)
        The samples; before 0 the first row holds, after ``(N-1) dt`` the last. A
        non-finite sample is kept: the controllers reject it (fault and hold), as they would
        the trajectory's own value.
    dt : float
        Grid spacing, s.
    duration : float
        The tabulated trajectory's own duration, s (after it the motion holds).
    """

    def __init__(self, table: np.ndarray, dt: float, duration: float) -> None:
        arr = np.ascontiguousarray(table, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 5 or arr.shape[0] < 1:
            raise ParameterError(f"trajectory table must have shape (N, 5), got {arr.shape}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ParameterError(f"trajectory table spacing must be > 0 s, got {dt!r}")
        self.table = arr
        self.dt = float(dt)
        self.duration = float(duration)
        self._inv_dt = 1.0 / self.dt
        self._last = arr.shape[0] - 1
        self._rows = arr.tolist()

    @classmethod
    def from_trajectory(cls, trajectory: Trajectory, dt: float, span: float) -> SampledTrajectory:
        """Sample ``trajectory`` every ``dt`` s over ``[0, span]`` s."""
        n = max(1, math.ceil(span / dt) + 1)
        values = trajectory.evaluate(np.arange(n) * dt)
        return cls(values.T, dt, float(getattr(trajectory, "duration", 0.0)))

    def sample(self, t: float, ref: Reference) -> Reference:
        k = math.floor(t * self._inv_dt + 0.5)
        i = 0 if k <= 0 else (self._last if k >= self._last else k)
        ref.pos, ref.vel, ref.acc, ref.jerk, ref.snap = self._rows[i]
        return ref

    def describe(self) -> dict[str, object]:
        return {"kind": "sampled", "dt": self.dt, "rows": self._last + 1, "duration": self.duration}
