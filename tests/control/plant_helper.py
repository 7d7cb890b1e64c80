"""Test helper: the identified joint (Table I) discretised with a zero-order hold at 1 kHz."""

from __future__ import annotations

import numpy as np
from scipy.signal import cont2discrete

from lbrtrack.model import JointParams, plant_state_space


class ZOHPlant:
    """``x[k+1] = Ad x[k] + Bd tau_d[k]``; sensed ``theta_m = x0``, ``tau_J = K (x0 - x2)``."""

    def __init__(self, params: JointParams, dt: float = 1e-3) -> None:
        ss = plant_state_space(params)
        Ad, Bd, *_ = cont2discrete((ss.A, ss.B, ss.C, ss.D), dt, method="zoh")
        self.Ad = Ad
        self.Bd = Bd[:, 0]
        self.K = params.K
        self.x = np.zeros(4)

    def reset(self, theta: float = 0.0) -> None:
        self.x = np.array([theta, 0.0, theta, 0.0])

    @property
    def theta_m(self) -> float:
        return float(self.x[0])

    @property
    def theta_l(self) -> float:
        return float(self.x[2])

    @property
    def tau_J(self) -> float:
        return float(self.K * (self.x[0] - self.x[2]))

    def step(self, tau_d: float) -> None:
        self.x = self.Ad @ self.x + self.Bd * tau_d


def run_closed_loop(controller, trajectory, duration: float, dt: float = 1e-3):
    """Run ``controller`` on the ZOH plant; return arrays t, theta_l_des, theta_l, tau_d."""
    from lbrtrack.core.reference import Reference

    plant = ZOHPlant(controller.params, dt)
    ref = Reference()
    trajectory.sample(0.0, ref)
    plant.reset(ref.pos)
    state = controller.new_state()
    n = round(duration / dt)
    out = np.zeros((4, n))
    for k in range(n):
        t = k * dt
        trajectory.sample(t, ref)
        tau = controller.step(state, t, plant.theta_m, plant.tau_J, ref)
        out[:, k] = (t, ref.pos, plant.theta_l, tau)
        plant.step(tau)
    return out, state


def closed_loop_matrix(controller, dt: float = 1e-3) -> np.ndarray:
    """The linear closed-loop map of [plant x (4), theta_m_prev, tau_J_prev, omega_m, tau_J_dot].

    Identified column by column from the controller's own step (reference at rest at 0).
    """
    from lbrtrack.core.reference import Reference

    plant = ZOHPlant(controller.params, dt)
    ref = Reference()
    eps = 1e-7
    phi = np.zeros((8, 8))
    for j in range(8):
        v = np.zeros(8)
        v[j] = eps
        plant.x = v[:4].copy()
        state = controller.new_state()
        state.primed = True
        state.theta_m_prev, state.tau_J_prev, state.omega_m, state.tau_J_dot = v[4:]
        theta_m, tau_J = plant.theta_m, plant.tau_J
        state.tau_d = 0.0
        tau = controller.step(state, 0.0, theta_m, tau_J, ref)
        plant.step(tau)
        phi[:, j] = (
            np.concatenate(
                [plant.x, [state.theta_m_prev, state.tau_J_prev, state.omega_m, state.tau_J_dot]]
            )
            / eps
        )
    return phi
