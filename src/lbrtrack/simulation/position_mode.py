"""The built-in position mode's motion interpolator (Sec. II, Fig. 3).

KUKA passes position-mode commands through an interpolator that "smooths the initial velocity
discontinuity", "injects an initial direction reversal" and "never re-converges to the intended
movement" while it moves. The model is the filter

    y(s) = (1 - r s) / (1 + T s)^2 * theta_cmd(s)

run once per sample (exact discretisation of each first-order stage for a held input): the double
pole smooths a velocity step, the non-minimum-phase zero ``r`` makes the output first move
backwards, and a constant-velocity command ``v`` is followed with the constant lag
``v (2 T + r)`` as long as the motion lasts (unit DC gain: it settles only once the command
stops). The joint physics under the stiff motor loop is
:class:`lbrtrack.simulation.discrete.PositionLoopJoint`.
"""

from __future__ import annotations

import math

from lbrtrack.simulation.config import PositionModeConfig


class Interpolator:
    """Mutable interpolator state for one joint (see the module docstring)."""

    def __init__(self, config: PositionModeConfig, dt: float) -> None:
        self.alpha = 1.0 - math.exp(-dt / config.smoothing)
        self.reversal_ratio = config.reversal / config.smoothing
        self.reset(0.0)

    def reset(self, theta: float) -> None:
        """At rest at ``theta`` (rad)."""
        self._x1 = theta
        self._x2 = theta
        self.output = theta

    def lag(self, velocity: float, config: PositionModeConfig) -> float:
        """Steady lag (rad) behind a command moving at ``velocity`` rad/s: ``v (2 T + r)``."""
        return velocity * (2.0 * config.smoothing + config.reversal)

    def update(self, theta_cmd: float) -> float:
        """Filter one command sample (rad) and return the new output (rad)."""
        a = self.alpha
        x1 = self._x1 + a * (theta_cmd - self._x1)
        x2 = self._x2 + a * (x1 - self._x2)
        self._x1 = x1
        self._x2 = x2
        # (1 - r s) x2 with x2' = (x1 - x2)/T
        y = x2 - self.reversal_ratio * (x1 - x2)
        self.output = y
        return y
