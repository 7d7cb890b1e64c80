"""Test helper: the exact ZOH-discretised linear joint with FRI-like sensors.

Independent of :mod:`lbrtrack.simulation` (the reference for the identification code is the
plant of :func:`lbrtrack.model.plant_state_space` itself): quantised motor encoder, Gaussian
torque noise with an offset, and a whole-sample delay on both measurements.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.linalg import expm

from lbrtrack.model import JointParams, plant_state_space


class LinearJoint:
    """Implements :class:`lbrtrack.identification.excitation.RobotConnection`."""

    def __init__(
        self,
        params: JointParams,
        env: str = "free",
        dt: float = 1e-3,
        encoder_resolution: float = 2 * math.pi / (4096 * 160),
        torque_noise: float = 0.05,
        torque_offset: float = 0.2,
        delay: int = 1,
        seed: int = 0,
    ) -> None:
        ss = plant_state_space(params, env)
        n = ss.A.shape[0]
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = ss.A * dt
        aug[:n, n] = ss.B[:, 0] * dt
        phi = expm(aug)
        self.Ad, self.Bd = phi[:n, :n], phi[:n, n]
        self.c_theta = ss.C[ss.output_index("theta_m")]
        self.c_tau = ss.C[ss.output_index("tau_J")]
        self.dt = dt
        self.x = np.zeros(n)
        self.q = encoder_resolution
        self.noise = torque_noise
        self.offset = torque_offset
        self.rng = np.random.default_rng(seed)
        self.pipe = deque([self._sense()] * (delay + 1), maxlen=delay + 1)

    def _sense(self) -> tuple[float, float]:
        theta = float(self.c_theta @ self.x)
        if self.q > 0:
            theta = self.q * round(theta / self.q)
        tau = float(self.c_tau @ self.x) + self.offset + self.noise * self.rng.standard_normal()
        return theta, tau

    def measure(self) -> tuple[float, float]:
        return self.pipe[0]

    def command(self, tau_d: float) -> None:
        self.x = self.Ad @ self.x + self.Bd * tau_d
        self.pipe.append(self._sense())


def record(connection, excitation, loop=None, bounds=None):
    """Run an experiment and return its validated :class:`lbrtrack.recording.Log`."""
    from lbrtrack.identification.excitation import run_experiment
    from lbrtrack.recording import make_log

    result = run_experiment(connection, excitation, bounds=bounds, loop=loop)
    assert result.completed, result.reason
    return make_log(result.columns, source="sim.csv"), result
