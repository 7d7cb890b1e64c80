"""Seven joint controllers behind one per-cycle call: the shape FRI's session expects.

:class:`ArmTracking` adapts per-joint :class:`~.controller.TrackingController` descriptions and
desired trajectories to the ``TorqueController`` protocol of :mod:`lbrtrack.fri.client`
(``reset(t, theta_m, tau_J)``, ``step(t, theta_m, tau_J, tau_d)`` writing seven torques in
place). Trajectory time starts at the ``reset``. Run states and references are preallocated at
construction; ``step`` allocates nothing and never raises: a bad sample is handled by the
joint's controller (hold and fault flag, :mod:`.controller`).
"""

from __future__ import annotations

from collections.abc import Sequence

from lbrtrack.control.runtime.controller import ControllerState, TrackingController
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError


class ArmTracking:
    """Per-joint controllers and trajectories run together (one joint per index).

    Args:
        controllers: one description per joint.
        trajectories: one desired link trajectory per joint (objects with ``sample(t, ref)``).
    """

    def __init__(self, controllers: Sequence[TrackingController], trajectories: Sequence) -> None:
        if len(controllers) != len(trajectories) or not controllers:
            raise ParameterError(
                f"ArmTracking: {len(controllers)} controllers for {len(trajectories)} trajectories"
            )
        for i, c in enumerate(controllers):
            if not isinstance(c, TrackingController):
                raise ParameterError(f"ArmTracking: controller {i} is not a TrackingController")
        self.controllers = tuple(controllers)
        self.trajectories = tuple(trajectories)
        self.states: tuple[ControllerState, ...] = tuple(c.new_state() for c in controllers)
        self.references = tuple(Reference() for _ in controllers)
        self.t0 = 0.0
        self._jobs = tuple(
            zip(self.controllers, self.states, self.trajectories, self.references, strict=True)
        )

    @property
    def faults(self) -> list[int]:
        """Each joint's latched fault code (0 = none)."""
        return [s.fault for s in self.states]

    def reset(self, t: float, theta_m: Sequence[float], tau_J: Sequence[float]) -> None:
        """Start a run at robot time ``t`` (s): fresh run states, trajectory time zero."""
        self.t0 = t
        for state in self.states:
            state.reset()

    def step(
        self, t: float, theta_m: Sequence[float], tau_J: Sequence[float], tau_d: list[float]
    ) -> None:
        """One cycle: seven measurements in, seven commanded torques written into ``tau_d``."""
        u = t - self.t0
        for i, (ctrl, state, traj, ref) in enumerate(self._jobs):
            traj.sample(u, ref)
            tau_d[i] = ctrl.step(state, u, theta_m[i], tau_J[i], ref)
