"""The tracking error a design predicts: its controller on the linear sampled joint (Sec. V).

:func:`predicted_tracking` runs the run-time controller (the same object and arithmetic as on
the robot: filters, reference terms, torque and slew limits) against the identified joint of
Table I, linear, discretised exactly (zero-order hold) at the controller's sample time, with the
measurement ``delay_samples`` old: the loop :mod:`lbrtrack.control.zdesign` designs on. With
``friction`` (the identified link friction of Fig. 4, :class:`~lbrtrack.model.friction.
LinkFriction`) the link also feels ``f(omega_l) - bl omega_l`` beyond the linear ``bl``, held
over each sample; with ``slew_rate`` the FRI guard's torque-rate limit and its report of the
torque sent; no other non-ideality (no ripple, no noise, no quantisation). Its max link
error over the motion is the design's **predicted max error**, to be compared with what the
simulator (every non-ideality) or the emulator measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete

from lbrtrack.control.runtime.controller import TrackingController
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.statespace import plant_state_space
from lbrtrack.trajectories import AccelSquareWave
from lbrtrack.trajectories.base import Trajectory

__all__ = ["Prediction", "predicted_tracking", "sec5_reference"]


def sec5_reference() -> AccelSquareWave:
    """The Sec. V reference of ``lbrtrack experiment tracking``'s defaults (Fig. 8): a square
    wave of acceleration, 1.2 rad/s^2, 0.5 s half-period, one cycle, starting at 0.2 s."""
    return AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)


@dataclass(frozen=True)
class Prediction:
    """The linear loop's tracking: ``max_error``, ``rms_error`` (rad, true link against the
    reference over the motion), ``peak_torque`` (N m) and the sample count."""

    max_error: float
    rms_error: float
    peak_torque: float
    samples: int

    def as_dict(self) -> dict[str, float | int]:
        """JSON-ready (SI)."""
        return {
            "max_error": self.max_error,
            "rms_error": self.rms_error,
            "peak_torque": self.peak_torque,
            "samples": self.samples,
        }


def predicted_tracking(
    controller: TrackingController,
    trajectory: Trajectory | None = None,
    *,
    delay_samples: int = 1,
    settle: float = 0.5,
    friction: LinkFriction | None = None,
    slew_rate: float | None = None,
) -> Prediction:
    """Run ``controller`` on the linear sampled joint of its own ``params`` (module doc).

    Parameters
    ----------
    controller : TrackingController
        The law as built for the loop (``make_controller``).
    trajectory : Trajectory, optional
        Desired link motion (default :func:`sec5_reference`).
    delay_samples : int
        Age of the measurement the controller sees, samples (1 on the simulator and FRI).
    settle : float
        Time after the trajectory's end included in the run, s.
    friction : LinkFriction, optional
        The identified link friction (default: only the linear ``bl`` of the model).
    slew_rate : float, optional
        The torque-rate limit between the law and the joint, N m/s, as the loop that runs
        through FRI has it: the guard (:mod:`lbrtrack.fri.guard`, 2000 N m/s, the drive's own
        feasibility filter too) slews the command and the session tells the law the torque
        that went out (:meth:`TrackingController.sent`, the governed offset absorbs the
        difference). None: the command acts as the controller computed it.
    """
    if isinstance(delay_samples, bool) or not isinstance(delay_samples, int) or delay_samples < 0:
        raise ParameterError(f"delay_samples must be an integer >= 0, got {delay_samples!r}")
    if slew_rate is not None and not (isinstance(slew_rate, int | float) and slew_rate > 0.0):
        raise ParameterError(f"slew_rate must be a number > 0 N m/s or None, got {slew_rate!r}")
    traj = trajectory if trajectory is not None else sec5_reference()
    dt = controller.dt
    ss = plant_state_space(controller.params)
    n = ss.A.shape[0]
    p = controller.params
    inputs = np.column_stack([ss.B[:, 0], np.eye(n)[:, 3] / p.Jl])  # tau_d, link torque
    Ad, Bd, *_ = cont2discrete((ss.A, inputs, np.zeros((1, n)), np.zeros((1, 2))), dt, "zoh")
    bd = Bd[:, 0]
    bl_link = Bd[:, 1]
    c_theta = ss.C[ss.output_index("theta_m")]
    c_tau = ss.C[ss.output_index("tau_J")]
    ref = Reference()
    traj.sample(0.0, ref)
    x = np.zeros(n)
    x[0] = ref.pos  # theta_m
    x[2] = ref.pos  # theta_l (the spring unloaded, at rest)
    history = [x.copy() for _ in range(delay_samples + 1)]
    steps = round((traj.duration + settle) / dt) + 1
    state = controller.new_state()
    start = getattr(traj, "start", 0.0)
    errors = []
    peak = 0.0
    acting = 0.0  # the torque that acts (after the guard's slew limit)
    step_max = None if slew_rate is None else slew_rate * dt
    for k in range(steps):
        t = k * dt
        traj.sample(t, ref)
        if t >= start:
            errors.append(ref.pos - x[2])
        seen = history[0]
        tau = controller.step(state, t, float(c_theta @ seen), float(c_tau @ seen), ref)
        peak = max(peak, abs(tau))
        if step_max is None:
            acting = tau
        else:
            acting += min(max(tau - acting, -step_max), step_max)
            controller.sent(state, acting)  # as the session tells it the guarded torque
        x = Ad @ x + bd * acting
        if friction is not None:
            w = float(history[-1][3])
            x += bl_link * (p.bl * w - friction.torque(w))
        history.append(x.copy())
        history.pop(0)
    e = np.abs(np.asarray(errors))
    return Prediction(
        max_error=float(np.max(e)),
        rms_error=float(np.sqrt(np.mean(e**2))),
        peak_torque=peak,
        samples=steps,
    )
