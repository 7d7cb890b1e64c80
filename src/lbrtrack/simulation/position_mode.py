"""The built-in position mode's motion interpolator (Sec. II, Fig. 3).

KUKA passes position-mode commands through an interpolator that "smooths the initial velocity
discontinuity", "injects an initial direction reversal" and "never re-converges to the intended
movement" while it moves. The model is the filter

    y(s) = (1 - r s) / (1 + T s)^2 * theta_cmd(s)

run at the sub-step rate on the held command sample (exact discretisation): the double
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
    """Mutable interpolator state for one joint (see the module docstring).

    The filter runs at the sub-step rate ``h`` with the sample's command held (exact
    discretisation of the double pole), so the initial reversal and the smoothing are resolved
    finer than the 1 kHz command.
    """

    def __init__(self, config: PositionModeConfig, dt: float, substeps: int) -> None:
        h = dt / substeps
        T = config.smoothing
        e = math.exp(-h / T)
        self._e = e
        self._c21 = (h / T) * e  # x1 -> x2
        self._cu2 = 1.0 - e - self._c21  # u -> x2
        self._r = config.reversal / T
        self.substeps = substeps
        self.outputs = [0.0] * substeps  # output at the end of each sub-step, rad
        self.reset(0.0)

    def reset(self, theta: float) -> None:
        """At rest at ``theta`` (rad)."""
        self._x1 = theta
        self._x2 = theta
        self.output = theta
        for i in range(self.substeps):
            self.outputs[i] = theta

    @staticmethod
    def lag(velocity: float, config: PositionModeConfig) -> float:
        """Steady lag (rad) behind a command moving at ``velocity`` rad/s: ``v (2 T + r)``.

        Measured against the 1 kHz command samples at the end of each sample it reads
        ``v (2 T + r - dt/2)``: the held staircase leads the continuous ramp by half a sample.
        """
        return velocity * (2.0 * config.smoothing + config.reversal)

    def update(self, theta_cmd: float) -> float:
        """Filter one held command sample (rad); fills :attr:`outputs`, returns the last (rad)."""
        e, c21, cu2, r = self._e, self._c21, self._cu2, self._r
        x1, x2 = self._x1, self._x2
        out = self.outputs
        y = x2
        for i in range(self.substeps):
            x1, x2 = e * x1 + (1.0 - e) * theta_cmd, e * x2 + c21 * x1 + cu2 * theta_cmd
            y = x2 - r * (x1 - x2)
            out[i] = y
        self._x1, self._x2 = x1, x2
        self.output = y
        return y
