"""Whether a desired link motion is one the joint can do, checked before anything runs.

A reference is sampled at the loop's period over its whole duration and each of its peaks is
held against the joint's limits (:class:`~lbrtrack.control.runtime.limits.JointLimits`, the
data-sheet table ``IIWA14_LIMITS`` for the simulated arm's joints): the position range, the
velocity limit, the acceleration, jerk and snap bounds the run-time controllers latch a fault
beyond (:mod:`lbrtrack.control.runtime.limits`), and the torque the motion needs against the
joint's torque limit, with room left for the feedback (:data:`TRACKING_MARGIN`).

The torque is that of the observable model (eq. 2, 3, 6) at the desired motion: the link side

    tau_J = Jl theta_l'' + f(theta_l')                      (eq. 2; f the link friction, viscous
                                                             bl or the identified curve)

plus the motor's share through the spring: the motor runs at theta_m = theta_l + tau_J / K
(eq. 3), so the command carries ``Jc theta_m''`` with ``theta_m'' = theta_l'' + tau_J'' / K``
and ``tau_J'' = Jl theta_l'''' + bl theta_l'''``:

    tau_d ~ tau_J + Jc (theta_l'' + (Jl snap + bl jerk) / K)     (eq. 6 at low frequency)

A motion whose need passes ``TRACKING_MARGIN`` x the limit leaves the laws no torque to correct
an error with: it is refused as infeasible, as is a motion beyond a kinematic limit (which the
controllers would answer with a latched fault and a hold, not with tracking).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lbrtrack.control.runtime.limits import JointLimits
from lbrtrack.errors import ParameterError
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.params import JointParams
from lbrtrack.trajectories.base import Trajectory

__all__ = [
    "TRACKING_MARGIN",
    "VELOCITY_SLACK",
    "Demand",
    "Infeasible",
    "InfeasibleReferenceError",
    "beyond_limits",
    "check_feasible",
    "reference_demand",
]

#: Share of the joint's torque limit a reference may need; the rest is the feedback's room to
#: correct errors (and the friction and ripple the model leaves out).
TRACKING_MARGIN = 0.8


#: How far the true link's speed may pass the velocity limit before a run counts as beyond
#: it: the elastic joint swings past a reference at the limit (Fig. 6's default wave, 1.44 rad/s
#: in position mode: the link peaks at 1.517 against A1's 1.484 rad/s, +2 %).
VELOCITY_SLACK = 1.1


def beyond_limits(
    t: np.ndarray, theta_l: np.ndarray, torque: np.ndarray, limits: JointLimits
) -> list[str]:
    """What a run put beyond the joint's physical ``limits``: ``torque-limit`` (``torque``, the
    command or joint torque per sample, N m, past ``limits.torque``), ``position-limit`` (the
    true link ``theta_l``, rad, past the range), else ``velocity-limit`` (its speed, central
    differences over ``t`` s, past :data:`VELOCITY_SLACK` x ``limits.velocity``); a non-finite
    sample counts as beyond."""
    out = []
    if not np.all(np.isfinite(torque)) or np.max(np.abs(torque)) > limits.torque * (1 + 1e-9):
        out.append("torque-limit")
    if not np.all(np.isfinite(theta_l)) or np.max(np.abs(theta_l)) > limits.position:
        out.append("position-limit")
    elif theta_l.size > 2:
        speed = np.max(np.abs(np.gradient(theta_l, t)))
        if speed > VELOCITY_SLACK * limits.velocity:
            out.append("velocity-limit")
    return out


@dataclass(frozen=True)
class Demand:
    """The peaks a reference asks of a joint (SI) and when each occurs (s).

    Attributes:
        position: max |theta_l,des|, rad. velocity: rad/s. acceleration: rad/s^2.
        jerk: rad/s^3. snap: rad/s^4. torque: the command the motion needs, N m (module doc).
        at: quantity name -> time of its peak, s.
    """

    position: float
    velocity: float
    acceleration: float
    jerk: float
    snap: float
    torque: float
    at: dict[str, float]

    def as_dict(self) -> dict[str, object]:
        """JSON-ready peaks and their times."""
        return {
            "position": self.position,
            "velocity": self.velocity,
            "acceleration": self.acceleration,
            "jerk": self.jerk,
            "snap": self.snap,
            "torque": self.torque,
            "at": dict(self.at),
        }


@dataclass(frozen=True)
class Infeasible:
    """The first limit a reference passes: ``quantity`` (``velocity``, ...), its peak ``value``
    and the ``limit`` (both in ``unit``), the time ``t`` of the peak (s)."""

    quantity: str
    value: float
    limit: float
    unit: str
    t: float

    def text(self, joint: str) -> str:
        """``peak velocity 3.77 rad/s at t = 0.70 s beyond A1's limit 1.48 rad/s``."""
        what = "torque needed" if self.quantity == "torque" else f"peak {self.quantity}"
        margin = (
            f" ({TRACKING_MARGIN:.0%} of its torque limit, the rest is the feedback's)"
            if self.quantity == "torque"
            else ""
        )
        return (
            f"{what} {self.value:.4g} {self.unit} at t = {self.t:.3f} s beyond {joint}'s"
            f" limit {self.limit:.4g} {self.unit}{margin}"
        )

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: quantity, value, limit, unit and time of the peak."""
        return {
            "quantity": self.quantity,
            "value": self.value,
            "limit": self.limit,
            "unit": self.unit,
            "t": self.t,
        }


def reference_demand(
    trajectory: Trajectory,
    params: JointParams,
    friction: LinkFriction | None = None,
    dt: float = 1e-3,
) -> Demand:
    """The peaks of ``trajectory`` over ``[0, duration]`` sampled every ``dt`` s, and the torque
    it needs on the joint ``params`` with link friction ``friction`` (default viscous ``bl``)."""
    n = math.floor(max(trajectory.duration, 0.0) / dt) + 2
    t = np.arange(n) * dt
    pos, vel, acc, jerk, snap = trajectory.evaluate(t)
    fr = friction if friction is not None else LinkFriction.viscous_only(params.bl)
    link_friction = np.fromiter((fr.torque(v) for v in vel.tolist()), float, count=n)
    tau_J = params.Jl * acc + link_friction
    motor_acc = acc + (params.Jl * snap + params.bl * jerk) / params.K
    torque = np.abs(tau_J + params.Jc * motor_acc)
    peaks: dict[str, float] = {}
    at: dict[str, float] = {}
    for name, values in (
        ("position", np.abs(pos)),
        ("velocity", np.abs(vel)),
        ("acceleration", np.abs(acc)),
        ("jerk", np.abs(jerk)),
        ("snap", np.abs(snap)),
        ("torque", torque),
    ):
        i = int(np.argmax(values))
        peaks[name] = float(values[i])
        at[name] = float(t[i])
    return Demand(**peaks, at=at)


_UNITS = {
    "position": "rad",
    "velocity": "rad/s",
    "acceleration": "rad/s^2",
    "jerk": "rad/s^3",
    "snap": "rad/s^4",
    "torque": "N m",
}


def check_feasible(demand: Demand, limits: JointLimits) -> Infeasible | None:
    """The first limit ``demand`` passes (position, velocity, acceleration, jerk, snap, then the
    torque against :data:`TRACKING_MARGIN` x ``limits.torque``), or None when it fits."""
    for name, unit in _UNITS.items():
        value = getattr(demand, name)
        limit = getattr(limits, name) * (TRACKING_MARGIN if name == "torque" else 1.0)
        if not value <= limit:
            return Infeasible(name, value, limit, unit, demand.at[name])
    return None


class InfeasibleReferenceError(ParameterError):
    """A reference refused before it runs (exit 2): the message names the option and the
    limit; :meth:`details` gives the ``--json`` error object the limit and the demand."""

    def __init__(self, message: str, infeasible: Infeasible, demand: Demand, joint: str) -> None:
        super().__init__(message)
        self.infeasible = infeasible
        self.demand = demand
        self.joint = joint

    def details(self) -> dict[str, object]:
        """``infeasible`` (the limit passed), ``demand`` (every peak) and ``joint``."""
        return {
            "infeasible": self.infeasible.as_dict(),
            "demand": self.demand.as_dict(),
            "joint": self.joint,
        }
