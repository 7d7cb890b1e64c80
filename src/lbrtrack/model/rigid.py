"""Rigid-body dynamics of the arm's links (pinocchio), for the simulator, design and analysis.

The link side of the seven series-elastic joints obeys

    M(q) q'' + C(q, q') q' + g(q) = tau                                     (link dynamics)

with ``q`` the link positions (rad), ``tau`` the joint torques acting on the links (N m; on the
robot ``tau_J`` minus link friction), ``M`` the joint-space mass matrix (kg m^2), ``C q'`` the
Coriolis and centrifugal torques and ``g`` the gravity torques (N m, gravity ``-9.81 m/s^2``
along the base ``z``). :class:`ArmDynamics` wraps a pinocchio ``Model`` (frozen, built once from
a :class:`~lbrtrack.model.robot.RobotModel`) and its ``Data`` (the work space); a payload
(:class:`Payload`: a tool's mass and centre of mass at the flange) is added to link 7.

pinocchio is imported when an :class:`ArmDynamics` is made (the optional ``arm`` extra), never
at module import. Each call costs a few microseconds (CRBA, RNEA, ABA on seven joints).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.model.robot import RobotModel

__all__ = [
    "GRAVITY",
    "ArmDynamics",
    "Payload",
]


#: Standard gravity, m/s^2.
GRAVITY = 9.81


@dataclass(frozen=True, slots=True)
class Payload:
    """A tool at the flange: ``mass`` kg, centre of mass ``com`` in the flange frame (m) and
    its rotational inertia about the centre of mass ``inertia`` (``ixx, iyy, izz``, kg m^2;
    default a point mass)."""

    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass >= 0.0):
            raise ParameterError(f"payload: mass must be >= 0 kg, got {self.mass!r}")
        for key in ("com", "inertia"):
            v = tuple(float(x) for x in getattr(self, key))
            if len(v) != 3 or not all(np.isfinite(v)):
                raise ParameterError(f"payload: '{key}' must be three finite numbers, got {v}")
            object.__setattr__(self, key, v)
        if min(self.inertia) < 0.0:
            raise ParameterError(f"payload: inertia must be >= 0 kg m^2, got {self.inertia}")

    def scaled(self, relative_error: float) -> Payload:
        """The same tool with mass and centre of mass off by ``relative_error`` (0.2: +20 %),
        the load data a controller would hold when the configured tool is wrong."""
        f = 1.0 + float(relative_error)
        return Payload(
            mass=self.mass * f,
            com=(self.com[0] * f, self.com[1] * f, self.com[2] * f),
            inertia=self.inertia,
        )


def require_pinocchio(what: str = "the arm's rigid-body dynamics") -> Any:
    """The ``pinocchio`` module; without it (the ``arm`` extra) a
    :class:`~lbrtrack.errors.ParameterError` naming ``what`` and the install line."""
    from lbrtrack.core.extras import Extra, require_extra

    return require_extra("pinocchio", Extra.ARM, what)


class ArmDynamics:
    """Mass matrix, bias torques, forward dynamics and flange kinematics of one arm.

    Args:
        robot: the arm (:func:`~lbrtrack.model.robot.load_robot_model`).
        payload: a tool at the flange (default none).
        gravity: m/s^2 along ``-z`` of the base.

    All arguments and results are numpy arrays in SI units: ``q`` rad, ``qd`` rad/s, torques
    N m, ``M`` kg m^2, positions m. Results are fresh arrays (copies of pinocchio's work space).
    """

    def __init__(
        self, robot: RobotModel, payload: Payload | None = None, gravity: float = GRAVITY
    ) -> None:
        pin = require_pinocchio()
        self._pin = pin
        self.robot = robot
        self.payload = payload or Payload()
        model = pin.buildModelFromXML(robot.urdf_text())
        model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        self._flange_id = model.getFrameId("flange")
        joint7 = model.getJointId(robot.joint_names[-1])
        pl = self.payload
        if pl.mass > 0.0:
            lever = np.asarray(robot.flange_offset) + np.asarray(pl.com)
            tool = pin.Inertia(pl.mass, lever, np.diag(pl.inertia))
            model.inertias[joint7] = model.inertias[joint7] + tool
        self.model: Any = model
        self.data: Any = model.createData()
        self.nq = model.nq

    def link_rows(self) -> np.ndarray:
        """The links' inertial data as the native core reads it, (7, 28): per joint its origin
        in the parent frame (m), rotation at ``q = 0`` (row-major), axis, mass (kg), centre of
        mass (m, joint frame) and inertia about it (kg m^2, joint frame), the payload included."""
        n = self.nq
        out = np.zeros((n, 28))
        for i in range(n):
            place = self.model.jointPlacements[i + 1]
            inertia = self.model.inertias[i + 1]
            out[i, 0:3] = place.translation
            out[i, 3:12] = place.rotation.ravel()
            out[i, 12:15] = self.robot.joint_axes[i]
            out[i, 15] = inertia.mass
            out[i, 16:19] = inertia.lever
            out[i, 19:28] = inertia.inertia.ravel()
        return out

    @property
    def gravity_constant(self) -> float:
        """The model's gravity along ``-z`` of the base, m/s^2."""
        return -float(self.model.gravity.linear[2])

    def _q(self, q: Any) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ParameterError(f"ArmDynamics: expected {self.nq} joint values, got {q.shape}")
        return q

    def mass_matrix(self, q: Any) -> np.ndarray:
        """``M(q)``, symmetric positive definite 7x7, kg m^2 (CRBA)."""
        M = self._pin.crba(self.model, self.data, self._q(q))
        return np.triu(M) + np.triu(M, 1).T

    def nonlinear_effects(self, q: Any, qd: Any) -> np.ndarray:
        """``C(q, qd) qd + g(q)``, N m (RNEA with zero acceleration)."""
        return self._pin.nonLinearEffects(self.model, self.data, self._q(q), self._q(qd)).copy()

    def coriolis(self, q: Any, qd: Any) -> np.ndarray:
        """``C(q, qd) qd`` (Coriolis and centrifugal torques), N m."""
        return self.nonlinear_effects(q, qd) - self.gravity(q)

    def gravity(self, q: Any) -> np.ndarray:
        """``g(q)``: the joint torques that hold the arm still against gravity, N m."""
        return self._pin.computeGeneralizedGravity(self.model, self.data, self._q(q)).copy()

    def forward_dynamics(self, q: Any, qd: Any, tau: Any) -> np.ndarray:
        """``q'' = M^-1 (tau - C qd - g)``, rad/s^2 (ABA)."""
        return self._pin.aba(self.model, self.data, self._q(q), self._q(qd), self._q(tau)).copy()

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """``tau = M qdd + C qd + g``, N m (RNEA)."""
        return self._pin.rnea(self.model, self.data, self._q(q), self._q(qd), self._q(qdd)).copy()

    def kinetic_energy(self, q: Any, qd: Any) -> float:
        """``qd^T M qd / 2``, J."""
        return float(self._pin.computeKineticEnergy(self.model, self.data, self._q(q), self._q(qd)))

    def potential_energy(self, q: Any) -> float:
        """Gravitational potential energy of links and payload (zero at base height), J."""
        return float(self._pin.computePotentialEnergy(self.model, self.data, self._q(q)))

    def flange_pose(self, q: Any) -> np.ndarray:
        """The flange frame in the base frame, a 4x4 homogeneous transform (m)."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return self.data.oMf[self._flange_id].homogeneous.copy()

    def jacobian(self, q: Any) -> np.ndarray:
        """6x7 flange Jacobian, rows ``(v_x, v_y, v_z, w_x, w_y, w_z)``: the flange origin's
        linear velocity (m/s) and the angular velocity (rad/s) per joint velocity, both in base
        axes (pinocchio's ``LOCAL_WORLD_ALIGNED``)."""
        pin = self._pin
        return pin.computeFrameJacobian(
            self.model, self.data, self._q(q), self._flange_id, pin.LOCAL_WORLD_ALIGNED
        ).copy()
