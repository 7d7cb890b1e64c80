"""Seven series-elastic joints coupled through the arm's rigid-body link dynamics.

Each joint keeps the motor side of :class:`~lbrtrack.simulation.joint.JointSimulator` (hidden
torque loop eq. 4, ripple, friction compensation with deadzone, motor stiction, slew limit,
sensors); the links are one rigid-body system (:class:`lbrtrack.model.rigid.ArmDynamics`):

    M(q) q'' + C(q, q') q' + g(q) + bl q' + f_l(q') = tau_J + tau_ext,   tau_J = K (theta_m - q)

with ``q = theta_l`` (rad), ``bl`` and ``f_l`` each joint's viscous and Coulomb/Stribeck link
friction (N m). In torque mode the robot adds its own gravity compensation to the command, as
KUKA's controller does in FRI torque mode: the torque loop's set point is
``tau_d + g_hat(theta_m)``, ``g_hat`` computed with the configured load data (the tool's mass and
centre of mass times ``1 + load_error``) at the robot's link-position estimate (eq. 3, from its
own undelayed sensors), so a wrong load leaves ``g - g_hat`` acting on the arm.
In position mode the same ``g_hat`` is fed forward to the stiff motor loop.

Numerics, per ``dt`` sample (1 ms): ``M(q)`` (CRBA) and ``C q' + g`` (RNEA) are evaluated once at
the sample start and held, as is ``g_hat``. Each of the ``substeps`` sub-steps (2 kHz) advances
every joint by the exact zero-order-hold step of its own linear joint (:mod:`.discrete`) with
the link inertia ``Jl_i = M_ii(q)`` (coefficients interpolated in ``log Jl`` from a table built
once, relative error below 1e-4), and couples the joints through the held link torque

    e = -(M - diag M) a - (C q' + g),    a = (omega_l,end - omega_l,start) / h

solved implicitly for the sub-step's mean link accelerations ``a`` (one 7x7 linear map per
sample), so the stiff coupling of coaxial joints stays stable. Then motor and link friction act
by the discrete Karnopp rule of :mod:`.joint` with each joint's own sensitivity. With one joint
free (the others ``locked``) the scheme is exactly that joint's :class:`JointSimulator` with
``Jl = M_ii``.

Not modelled here: the harmonic-drive stiffness variation (off by default) and an environment
spring (free space only).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from lbrtrack.core.vocabulary import ARM_CONSTANTS, ArmFlag
from lbrtrack.model.params import InternalTorqueGains
from lbrtrack.model.rigid import ArmDynamics, Payload
from lbrtrack.model.robot import DEFAULT_ROBOT_MODEL, load_robot_model
from lbrtrack.simulation.config import JointSimConfig, NonIdealities
from lbrtrack.simulation.discrete import LinearJoint, PositionLoopJoint
from lbrtrack.simulation.errors import SimulationInputError
from lbrtrack.simulation.fast_step import STICK_VELOCITY
from lbrtrack.simulation.position_mode import Interpolator

__all__ = [
    "CoupledArmConfig",
    "CoupledArmSimulator",
    "N",
]


N = 7
#: Torque-noise samples drawn per block (seeded numpy draws, one row per sample).
_NOISE_BLOCK = 4096
#: Points of the per-joint ``log Jl`` coefficient table.
_GRID = 160
#: Random poses sampled for each joint's range of ``M_ii`` (the table spans it x1/2 .. x2).
_POSES = 400


@dataclass(frozen=True)
class CoupledArmConfig:
    """The coupled arm (immutable; SI units).

    Attributes:
        joints: seven :class:`JointSimConfig` (motor side, link friction, sensors; their ``Jl``
            is replaced by ``M_ii(q)``). Default:
            :func:`~lbrtrack.simulation.arm.default_arm_configs`.
        robot: the robot model name (``iiwa14``, ``iiwa7``, ``med14``, ``med7``).
        payload: the tool actually mounted at the flange.
        load_error: relative error of the load data the robot's gravity compensation uses
            (0.2: tool mass and centre of mass 20 % too large).
        gravity_compensation: the robot adds ``g_hat`` to the torque command (torque mode).
        locked: joints whose link and motor are held fixed (the others see them as rigid).
    """

    joints: tuple[JointSimConfig, ...] = field(default_factory=lambda: _default_joints())
    robot: str = DEFAULT_ROBOT_MODEL
    payload: Payload = field(default_factory=Payload)
    load_error: float = 0.0
    gravity_compensation: bool = True
    locked: tuple[bool, ...] = (False,) * N

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        if len(joints) != N or not all(isinstance(j, JointSimConfig) for j in joints):
            raise SimulationInputError(f"CoupledArmConfig: 'joints' needs {N} JointSimConfig")
        if len({(j.dt, j.substeps) for j in joints}) != 1:
            raise SimulationInputError("CoupledArmConfig: every joint needs the same dt, substeps")
        for i, j in enumerate(joints):
            if j.environment_stiffness != 0.0:
                raise SimulationInputError(f"CoupledArmConfig: joint A{i + 1}: free space only")
            if j.nonideal.stiffness.enabled:
                raise SimulationInputError(
                    f"CoupledArmConfig: joint A{i + 1}: the stiffness variation is not modelled"
                )
        delays = {
            j.nonideal.sensors.delay_samples if j.nonideal.sensors.enabled else 0 for j in joints
        }
        if len(delays) != 1:
            raise SimulationInputError("CoupledArmConfig: every joint needs the same sensor delay")
        object.__setattr__(self, "joints", joints)
        load_robot_model(self.robot)  # a clear error for an unknown name
        if not isinstance(self.payload, Payload):
            raise SimulationInputError("CoupledArmConfig: 'payload' must be a Payload")
        if not (math.isfinite(self.load_error) and self.load_error > -1.0):
            raise SimulationInputError(
                f"CoupledArmConfig: 'load_error' must be a fraction > -1, got {self.load_error!r}"
            )
        locked = tuple(bool(x) for x in self.locked)
        if len(locked) != N or all(locked):
            raise SimulationInputError(f"CoupledArmConfig: 'locked' needs {N} flags, one free")
        object.__setattr__(self, "locked", locked)

    @property
    def dt(self) -> float:
        """Sample period, s."""
        return self.joints[0].dt


def _default_joints() -> tuple[JointSimConfig, ...]:
    from lbrtrack.simulation.arm import default_arm_configs

    return tuple(default_arm_configs())


def _use_native(native: bool | None) -> bool:
    """The native core runs torque-mode samples when built (``LBRTRACK_PYTHON_PATH=1``: never;
    ``native=True`` insists)."""
    import os

    try:
        from lbrtrack import _core
    except ImportError:
        _core = None  # type: ignore[assignment]
    available = _core is not None and hasattr(_core, "CoupledArmCore")
    if native is True and not available:
        raise SimulationInputError("CoupledArmSimulator: the native core is not built")
    if native is None:
        return available and os.environ.get("LBRTRACK_PYTHON_PATH", "") != "1"
    return bool(native) and available


def _karnopp(
    w0: np.ndarray, wp: np.ndarray, g: np.ndarray, fs: np.ndarray, fc: np.ndarray, iv: np.ndarray
) -> np.ndarray:
    """Per-joint friction torque of one sub-step (:func:`lbrtrack.simulation.joint._karnopp`)."""
    f_stick = np.clip(-wp / g, -fs, fs)
    x = w0 * iv
    fk = fc + (fs - fc) * np.exp(-x * x)
    f_slip = np.where(w0 > 0.0, -fk, fk)
    f_slip = np.where((wp + g * f_slip) * w0 < 0.0, -wp / g, f_slip)
    stick = (np.abs(w0) < STICK_VELOCITY) | (w0 * wp <= 0.0)
    return np.where(stick, f_stick, f_slip)


def _expm_stack(a: np.ndarray) -> np.ndarray:
    """``exp`` of each (balanced, so well-scaled) matrix of the stack ``a`` (G, n, n): scaling
    and squaring with an order-16 Taylor series (error below 1e-15 for norms <= 1/2). numpy's
    ``matmul`` on the whole stack: no per-matrix LAPACK call."""
    norm = float(np.abs(a).sum(axis=1).max())
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    x = a / (2.0**s)
    n = a.shape[-1]
    eye = np.broadcast_to(np.eye(n), a.shape)
    out = eye + x
    term = x
    for k in range(2, 17):
        term = term @ x / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


class _Table:
    """ZOH coefficients ``[Phi | Gamma]`` of each joint's linear block on a ``log Jl`` grid."""

    def __init__(self, blocks: list, lo: np.ndarray, hi: np.ndarray, h: float) -> None:
        from scipy.linalg import matrix_balance

        self.x0 = np.log(lo)
        self.dx = (np.log(hi) - self.x0) / (_GRID - 1)
        tabs = []
        for i, make in enumerate(blocks):
            mats, scales = [], []
            for x in self.x0[i] + self.dx[i] * np.arange(_GRID):
                A, B = make(math.exp(x))
                n, m = B.shape
                aug = np.zeros((n + m, n + m))
                aug[:n, :n] = A * h
                aug[:n, n:] = B * h
                # diagonal balancing: the spring over a light link makes entries of 1e3
                bal, (scale, _) = matrix_balance(aug, permute=False, separate=True)
                mats.append(bal)
                scales.append(scale)
            sc = np.asarray(scales)
            e = _expm_stack(np.asarray(mats)) * sc[:, :, None] / sc[:, None, :]
            tabs.append(e[:, :n, :])
        self.T = np.asarray(tabs)  # (7, G, n, n + m)
        self.slope = np.diff(self.T, axis=1)
        self._j = np.arange(N)

    def at(self, jl: np.ndarray) -> np.ndarray:
        """Interpolated ``[Phi | Gamma]`` (7, n, n + m) for link inertias ``jl`` (kg m^2)."""
        u = (np.log(jl) - self.x0) / self.dx
        np.clip(u, 0.0, _GRID - 1.000001, out=u)
        k = u.astype(np.intp)
        f = (u - k)[:, None, None]
        return self.T[self._j, k] + f * self.slope[self._j, k]


def _torque_block(g: InternalTorqueGains, j: JointSimConfig):  # type: ignore[no-untyped-def]
    def make(jl: float) -> tuple[np.ndarray, np.ndarray]:
        lin = LinearJoint.build(g, j.params.K, jl, j.params.bl, 0.0)
        return lin.A, lin.B

    return make


def _position_block(g: InternalTorqueGains, j: JointSimConfig):  # type: ignore[no-untyped-def]
    pm = j.position_mode

    def make(jl: float) -> tuple[np.ndarray, np.ndarray]:
        pl = PositionLoopJoint.build(
            g.Jm, j.params.K, jl, j.params.bl, 0.0, pm.stiffness, pm.damping, pm.integral_gain
        )
        return pl.A, pl.B

    return make


@lru_cache(maxsize=8)
def _tables(joints: tuple[JointSimConfig, ...], robot: str, payload: Payload) -> tuple:
    """Torque- and position-mode coefficient tables spanning each joint's ``M_ii`` over the
    workspace (400 random poses) times 1/2 .. 2; built once per configuration."""
    dyn = ArmDynamics(load_robot_model(robot), payload)
    r = dyn.robot
    rng = np.random.default_rng(12345)
    qs = rng.uniform(np.asarray(r.position_min), np.asarray(r.position_max), (_POSES, N))
    diag = np.array([np.diag(dyn.mass_matrix(q)) for q in qs])
    lo, hi = 0.5 * diag.min(axis=0), 2.0 * diag.max(axis=0)
    gains = [InternalTorqueGains.from_observable(j.params, j.Kp) for j in joints]
    h = joints[0].dt / joints[0].substeps
    pairs = list(zip(gains, joints, strict=True))
    torque = _Table([_torque_block(g, j) for g, j in pairs], lo, hi, h)
    position = _Table([_position_block(g, j) for g, j in pairs], lo, hi, h)
    return torque, position


class _JointView:
    """One joint of a :class:`CoupledArmSimulator` with :class:`JointSimulator`'s read-outs."""

    def __init__(self, arm: CoupledArmSimulator, i: int) -> None:
        self._arm = arm
        self._i = i
        self.config = arm.config.joints[i]

    @property
    def t(self) -> float:
        return self._arm.t

    @property
    def theta_m(self) -> float:
        return self._arm.theta_m[self._i]

    @property
    def tau_J(self) -> float:
        return self._arm.tau_J[self._i]

    @property
    def true_theta_m(self) -> float:
        return float(self._arm._x[self._i, 0])

    @property
    def true_theta_l(self) -> float:
        return float(self._arm._x[self._i, 2])

    @property
    def true_omega_l(self) -> float:
        return float(self._arm._x[self._i, 3])

    @property
    def true_omega_m(self) -> float:
        return float(self._arm.true_omega_m()[self._i])

    @property
    def true_tau_J(self) -> float:
        a = self._arm
        return float(a._K[self._i] * (a._x[self._i, 0] - a._x[self._i, 2]))

    @property
    def tau_d_applied(self) -> float:
        return float(self._arm.tau_d_applied[self._i])

    @property
    def interpolated_position(self) -> float:
        return self._arm.interpolators[self._i].output


class CoupledArmSimulator:
    """The coupled arm behind the FRI torque (and position) interface (module docstring).

    Sensed outputs after each step (what FRI reports, preallocated lists): ``theta_m`` (rad),
    ``tau_J`` (N m). ``gravity_model`` (N m): the robot's ``g_hat`` of the last step;
    ``external_torque`` (N m): its external-torque estimate ``tau_J - g_hat`` (sensed, static
    model). Ground truth: :meth:`link_positions`, :meth:`link_velocities`, ``joints[i]``
    (``true_theta_l`` ...), ``tau_d_applied`` (the torque loop's set point, N m). ``t`` s.
    """

    def __init__(
        self, config: CoupledArmConfig | None = None, seed: int = 0, native: bool | None = None
    ) -> None:
        config = config or CoupledArmConfig()
        self.config = config
        self.seed = int(seed)
        joints = config.joints
        self.dt = joints[0].dt
        self.substeps = joints[0].substeps
        self.h = self.dt / self.substeps
        self.n = N
        from lbrtrack.core.extras import Extra, require_extra

        pin = require_extra("pinocchio", Extra.DYNAMICS, "the coupled arm (--arm-dynamics coupled)")
        robot = load_robot_model(config.robot)
        self.robot = robot
        self.dynamics = ArmDynamics(robot, config.payload)
        self.load_model = ArmDynamics(robot, config.payload.scaled(config.load_error))

        self._pin = pin
        self._free = ~np.asarray(config.locked)
        gains = [InternalTorqueGains.from_observable(j.params, j.Kp) for j in joints]
        self._Jm = np.array([g.Jm for g in gains])
        self._Kp = np.array([g.Kp for g in gains])
        self._Kd = np.array([g.Kd for g in gains])
        self._K = np.array([j.params.K for j in joints])
        self._bl = np.array([j.params.bl for j in joints])
        self._torque_table, self._position_table = _tables(joints, config.robot, config.payload)
        self._constants()
        pms = [j.position_mode for j in joints]
        keys = ("stiffness", "damping", "integral_gain")
        self._pos_gains = tuple(np.array([getattr(p, k) for p in pms]) for k in keys)
        self.interpolators = [Interpolator(j.position_mode, self.dt, self.substeps) for j in joints]
        self.theta_m = [0.0] * N
        self.tau_J = [0.0] * N
        self.gravity_model = np.zeros(N)
        self.external_torque = [0.0] * N
        self.joints = [_JointView(self, i) for i in range(N)]
        self._core = self._native_core() if _use_native(native) else None
        #: True when torque-mode samples run in the native core (``lbrtrack._core``)
        self.native = self._core is not None
        if self._core is not None:
            self.step = self._step_native  # type: ignore[method-assign]
            self.step_position = self._step_position_native  # type: ignore[method-assign]
        self.reset()

    # ------------------------------------------------------------------ set-up
    def _constants(self) -> None:
        cfgs = self.config.joints
        h = self.h

        def arr(fn) -> np.ndarray:
            return np.array([float(fn(c.nonideal)) for c in cfgs])

        ni0: NonIdealities = cfgs[0].nonideal
        self._ripple_on = ni0.ripple.enabled
        self._r_amp = arr(lambda n: n.ripple.amplitude)
        self._r_k = arr(lambda n: 2.0 * math.pi / n.ripple.period)
        self._r_ph = arr(lambda n: n.ripple.phase)
        self._mf_on = ni0.motor_friction.enabled
        self._mf_s = arr(lambda n: n.motor_friction.static)
        self._mf_c = arr(lambda n: n.motor_friction.coulomb)
        self._mf_iv = arr(lambda n: 1.0 / n.motor_friction.stribeck_velocity)
        self._mf_comp = arr(lambda n: n.motor_friction.compensation)
        self._mf_dz = arr(lambda n: n.motor_friction.deadzone_velocity)
        self._lf_on = ni0.link_friction.enabled
        self._lf_s = arr(lambda n: n.link_friction.static)
        self._lf_c = arr(lambda n: n.link_friction.coulomb)
        self._lf_iv = arr(lambda n: 1.0 / n.link_friction.stribeck_velocity)
        self._lf_visc = (
            self._bl - arr(lambda n: n.link_friction.viscous) if self._lf_on else np.zeros(N)
        )
        self._sl_on = ni0.slew.enabled
        self._sl_step = arr(lambda n: n.slew.rate * h)
        st = ni0.sensors
        self._sensors_on = st.enabled
        self._enc_res = arr(lambda n: n.sensors.encoder_resolution if st.enabled else 0.0)
        self._noise = arr(lambda n: n.sensors.torque_noise if st.enabled else 0.0)
        self._offset = arr(lambda n: n.sensors.torque_offset if st.enabled else 0.0)
        self._delay = st.delay_samples if st.enabled else 0
        for i, c in enumerate(cfgs):
            ni = c.nonideal
            flags = (ni.ripple.enabled, ni.motor_friction.enabled, ni.link_friction.enabled,
                     ni.slew.enabled, ni.sensors.enabled)  # fmt: skip
            if flags != (self._ripple_on, self._mf_on, self._lf_on, self._sl_on, st.enabled):
                raise SimulationInputError(
                    f"CoupledArmSimulator: joint A{i + 1} enables other non-idealities than A1"
                )

    # ------------------------------------------------------------------ native core
    def _native_core(self):
        """The :class:`lbrtrack._core.CoupledArmCore` with this arm's constants."""
        from lbrtrack import _core

        load = self.load_model.link_rows()[N - 1]
        load7 = np.concatenate([[load[15]], load[16:19], load[19:28]])
        by_name = {
            "Jm": self._Jm, "Kd": self._Kd, "K": self._K, "RAmp": self._r_amp, "RK": self._r_k,
            "RPh": self._r_ph, "MfS": self._mf_s, "MfC": self._mf_c, "MfIv": self._mf_iv,
            "MfComp": self._mf_comp, "MfDz": self._mf_dz, "LfS": self._lf_s, "LfC": self._lf_c,
            "LfIv": self._lf_iv, "LfVisc": self._lf_visc, "SlStep": self._sl_step,
            "EncRes": self._enc_res, "Offset": self._offset, "Free": self._free.astype(float),
            "GComp": np.full(N, 1.0 if self.config.gravity_compensation else 0.0),
        }  # fmt: skip
        # the columns and flags in the shared vocabulary's order (one source with arm.cpp)
        consts = np.column_stack([by_name[name] for name in ARM_CONSTANTS])
        flags = ArmFlag.NONE
        for on, flag in (
            (self._ripple_on, ArmFlag.RIPPLE),
            (self._mf_on, ArmFlag.MOTOR_FRICTION),
            (self._lf_on, ArmFlag.LINK_FRICTION),
            (self._sl_on, ArmFlag.SLEW),
            (self._sensors_on, ArmFlag.SENSORS),
        ):
            if on:
                flags |= flag
        flags = int(flags)
        t = self._torque_table
        gravity = -float(self.dynamics.model.gravity.linear[2])
        core = _core.CoupledArmCore(
            np.ascontiguousarray(self.dynamics.link_rows()),
            np.ascontiguousarray(load7),
            np.ascontiguousarray(t.T),
            np.ascontiguousarray(self._position_table.T),
            np.ascontiguousarray(t.x0),
            np.ascontiguousarray(t.dx),
            np.ascontiguousarray(consts),
            self.substeps,
            self.h,
            gravity,
            flags,
            self._delay,
        )
        self._out_theta = np.zeros(N)
        self._out_tau = np.zeros(N)
        self._out_ghat = np.zeros(N)
        self._zero7 = np.zeros(N)
        self._y0 = np.zeros(N)
        self._yd = np.zeros(N)
        self._refs = np.zeros((self.substeps, N))
        return core

    def _step_native(self, tau_d: Sequence[float], tau_ext: Sequence[float] | None = None) -> None:
        """:meth:`step` in the native core (same algorithm; sensing included)."""
        if self._mode != "torque":
            self._enter_torque_mode()
        td = tau_d if type(tau_d) is np.ndarray else np.asarray(tau_d, dtype=float)
        ext = self._zero7 if tau_ext is None else np.asarray(tau_ext, dtype=float)
        if td.shape != (N,) or ext.shape != (N,):
            raise SimulationInputError(f"CoupledArmSimulator.step: expected {N} values")
        j = self._noise_i
        bad = self._core.step(
            self._x, self._te, td, ext, self._noise_buf[j], self._out_theta, self._out_tau,
            self._out_ghat,
        )  # fmt: skip
        if bad >= 0:
            self._check(tau_d, "step")
            self._check(tau_ext, "step")  # type: ignore[arg-type]
        self.tau_d_applied = self._te
        self.gravity_model = self._out_ghat
        self._finish_native(j)

    def _step_position_native(self, theta_cmd: Sequence[float]) -> None:
        """:meth:`step_position` with the sample in the native core (the interpolators stay
        in Python)."""
        cmd = self._check(theta_cmd, "step_position")
        if self._mode != "position":
            self._enter_position_mode()
        y0 = self._y0
        refs = self._refs
        for i, ip in enumerate(self.interpolators):
            y0[i] = ip.output
            ip.update(float(cmd[i]))
            refs[:, i] = ip.outputs
        j = self._noise_i
        x = self._x
        yd = self._yd
        self._core.step_position(
            x, refs, y0, self._noise_buf[j], self._out_theta, self._out_tau, self._out_ghat, yd
        )
        ghat = self._out_ghat
        self.gravity_model = ghat
        kp, kd, ki = self._pos_gains
        self.tau_d_applied = kp * (refs[-1] - x[:, 0]) + kd * (yd - x[:, 1]) + ki * x[:, 4] + ghat
        self._finish_native(j)

    def _finish_native(self, j: int) -> None:
        if self._sensors_on:
            j += 1
            if j == _NOISE_BLOCK:
                self._noise_buf = self._draw_noise()
                j = 0
            self._noise_i = j
        self._k += 1
        self.t = self._k * self.dt
        self.theta_m[:] = self._out_theta.tolist()
        tau = self._out_tau
        self.tau_J[:] = tau.tolist()
        self.external_torque[:] = (tau - self._out_ghat).tolist()

    # ------------------------------------------------------------------ state
    def reset(self, thetas: Sequence[float] | None = None) -> None:
        """At rest at link positions ``thetas`` (rad; default zero), springs holding gravity
        and the torque loop at its set point, ``t = 0``, noise generator reseeded."""
        q0 = np.zeros(N) if thetas is None else np.asarray(thetas, dtype=float)
        if q0.shape != (N,) or not np.all(np.isfinite(q0)):
            raise SimulationInputError(f"reset: expected {N} finite link positions, got {thetas!r}")
        g = self.dynamics.gravity(q0) * self._free
        x = np.zeros((N, 5))  # torque mode uses columns 0..3: theta_m, q, theta_l, omega_l
        x[:, 2] = q0
        x[:, 0] = q0 + g / self._K
        self._x = x
        self._mode = "torque"
        ghat = self._ghat()
        self.gravity_model = ghat
        self._te = ghat.copy() if self.config.gravity_compensation else np.zeros(N)
        # momentum q = Jm omega_m - Kd (te - tau_J): zero motor speed
        self._x[:, 1] = -self._Kd * (self._te - g)
        self.tau_d_applied = self._te.copy()
        self._k = 0
        self.t = 0.0
        self._rng = np.random.default_rng(self.seed)
        self._noise_buf = self._draw_noise()
        self._noise_i = 0
        n = self._delay + 1
        self._buf_theta = np.tile(x[:, 0], (n, 1))
        self._buf_tau = np.tile(g + self._offset, (n, 1))
        self._buf_i = 0
        for ip, q in zip(self.interpolators, x[:, 0], strict=True):
            ip.reset(float(q))
        self._te = np.ascontiguousarray(self._te, dtype=float)
        self._publish()
        if self._core is not None:
            self._core.set_ring(self._buf_theta, self._buf_tau, self._buf_i)

    def _draw_noise(self) -> np.ndarray:
        if not self._sensors_on or not np.any(self._noise > 0.0):
            return np.zeros((_NOISE_BLOCK, N))
        return self._rng.standard_normal((_NOISE_BLOCK, N)) * self._noise

    def _ghat(self) -> np.ndarray:
        """The robot's gravity model, N m (its load data), at its link-position estimate
        ``theta_m - tau_J / K`` (eq. 3; exact: the robot's own sensors, undelayed)."""
        pin = self._pin
        lm = self.load_model
        g = pin.computeGeneralizedGravity(lm.model, lm.data, self._x[:, 2])
        return g * self._free

    def link_positions(self) -> np.ndarray:
        """True link positions ``q``, rad (a copy)."""
        return self._x[:, 2].copy()

    def link_velocities(self) -> np.ndarray:
        """True link velocities, rad/s (a copy)."""
        return self._x[:, 3].copy()

    def true_theta_m(self) -> np.ndarray:
        """Motor positions, rad (a copy)."""
        return self._x[:, 0].copy()

    def true_omega_m(self) -> np.ndarray:
        """Motor velocities, rad/s."""
        x = self._x
        if self._mode == "position":
            return x[:, 1].copy()
        return (x[:, 1] + self._Kd * (self._te - self._K * (x[:, 0] - x[:, 2]))) / self._Jm

    # ------------------------------------------------------------------ rigid body, per sample
    def _rigid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M diagonal, off-diagonal coupling N, bias C q' + g)`` at the sample start, with
        locked joints removed."""
        pin = self._pin
        d = self.dynamics
        q = self._x[:, 2]
        qd = self._x[:, 3] * self._free
        M = pin.crba(d.model, d.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(d.model, d.data, q, qd) * self._free
        diag = M.diagonal().copy()
        off = M - np.diag(diag)
        free = self._free
        off *= free[:, None] & free[None, :]
        return diag, off, b

    def _check(self, values: Sequence[float], where: str) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        if v.shape != (N,):
            raise SimulationInputError(f"CoupledArmSimulator.{where}: expected {N} values")
        if not np.all(np.isfinite(v)):
            i = int(np.flatnonzero(~np.isfinite(v))[0])
            raise SimulationInputError(
                f"CoupledArmSimulator.{where}: value {i} (joint A{i + 1}) must be finite, got "
                f"{v[i]!r}; no joint was stepped"
            )
        return v

    # ------------------------------------------------------------------ torque mode
    def step(self, tau_d: Sequence[float], tau_ext: Sequence[float] | None = None) -> None:
        """Advance one ``dt`` with the commanded torques ``tau_d`` (N m, held; the robot adds its
        gravity compensation) and external link torques ``tau_ext`` (N m)."""
        tau_d = self._check(tau_d, "step")
        ext = np.zeros(N) if tau_ext is None else self._check(tau_ext, "step")
        if self._mode != "torque":
            self._enter_torque_mode()
        free = self._free
        diag, off, b = self._rigid()
        ghat = self._ghat()
        self.gravity_model = ghat
        target = tau_d + ghat if self.config.gravity_compensation else tau_d
        target = target * free
        pg = self._torque_table.at(diag)  # (7, 4, 7): [Phi | Gamma(te, tnm, tnl)]
        pg[~free] = 0.0
        pg[~free, :, :4] = np.eye(4)
        col_m = pg[:, :, 5]
        col_l = pg[:, :, 6]
        gl = col_l[:, 3]
        h = self.h
        S = np.linalg.inv(np.eye(N) + off * (gl / h)[None, :])
        So = S @ off / h
        Sb = S @ b
        g_m = (col_m[:, 1] - self._Kd * self._K * (col_m[:, 0] - col_m[:, 2])) / self._Jm
        g_m = np.where(free, g_m, 1.0)  # locked joints: no friction step (and no 0/0)
        gl_f = np.where(free, gl, 1.0)
        Jm, Kd, K = self._Jm, self._Kd, self._K
        x = self._x[:, :4].copy()
        te = self._te
        xu = np.empty((N, 7))
        slew, sl = self._sl_on, self._sl_step
        for _ in range(self.substeps):
            te = np.minimum(np.maximum(target, te - sl), te + sl) if slew else target
            tm, tl, wl = x[:, 0], x[:, 2], x[:, 3]
            wm = (x[:, 1] + Kd * (te - K * (tm - tl))) / Jm
            tnm = self._r_amp * np.sin(self._r_k * tm + self._r_ph) if self._ripple_on else 0.0
            if self._mf_on:
                comp = self._mf_comp
                tnm = tnm + np.where(
                    wm > self._mf_dz, comp, np.where(wm < -self._mf_dz, -comp, 0.0)
                )
            xu[:, :4] = x
            xu[:, 4] = te
            xu[:, 5] = tnm
            xu[:, 6] = ext + self._lf_visc * wl
            xp = np.einsum("jab,jb->ja", pg, xu)
            e = -(So @ (xp[:, 3] - wl)) - Sb
            xp += col_l * e[:, None]
            if self._mf_on:
                wp = (xp[:, 1] + Kd * (te - K * (xp[:, 0] - xp[:, 2]))) / Jm
                f = _karnopp(wm, wp, g_m, self._mf_s, self._mf_c, self._mf_iv) * free
                xp += col_m * f[:, None]
            if self._lf_on:
                f = _karnopp(wl, xp[:, 3], gl_f, self._lf_s, self._lf_c, self._lf_iv) * free
                xp += col_l * f[:, None]
            x = xp
        self._x[:, :4] = x
        self._te = te
        self.tau_d_applied = te
        self._advance_time()

    def _advance_time(self) -> None:
        self._k += 1
        self.t = self._k * self.dt
        self._publish()

    # ------------------------------------------------------------------ position mode
    def _enter_position_mode(self) -> None:
        """Bumpless: interpolators at the motors, integrals holding the present motor torque
        (minus the gravity feed-forward)."""
        wm = self.true_omega_m()
        x = self._x
        tau_j = self._K * (x[:, 0] - x[:, 2])
        motor = self._te + self._Kp * (self._te - tau_j)
        ghat = self._ghat()
        for i, ip in enumerate(self.interpolators):
            ip.reset(float(x[i, 0]), float(wm[i]))
        ki = np.array([c.position_mode.integral_gain for c in self.config.joints])
        x[:, 4] = (motor - ghat) / ki
        x[:, 1] = wm
        self._mode = "position"

    def _enter_torque_mode(self) -> None:
        x = self._x
        self._te = np.zeros(N)
        x[:, 1] = self._Jm * x[:, 1] + self._Kd * self._K * (x[:, 0] - x[:, 2])
        self._mode = "torque"

    def step_position(self, theta_cmd: Sequence[float]) -> None:
        """Advance one ``dt`` in the built-in position mode following ``theta_cmd`` (rad): the
        interpolator and stiff motor loop of :meth:`JointSimulator.step_position` per joint
        (gravity ``g_hat`` fed forward), coupled as in :meth:`step`. ``tau_d_applied`` holds
        the position loop's motor torque (N m)."""
        cmd = self._check(theta_cmd, "step_position")
        if self._mode != "position":
            self._enter_position_mode()
        free = self._free
        diag, off, b = self._rigid()
        ghat = self._ghat()
        self.gravity_model = ghat
        y0 = np.array([ip.output for ip in self.interpolators])
        refs = np.empty((self.substeps, N))
        for i, ip in enumerate(self.interpolators):
            ip.update(float(cmd[i]))
            refs[:, i] = ip.outputs
        pg = self._position_table.at(diag)  # (7, 5, 9): [Phi | Gamma(y, yd, tnm, tnl)]
        pg[~free] = 0.0
        pg[~free, :, :5] = np.eye(5)
        col_m = pg[:, :, 7]
        col_l = pg[:, :, 8]
        gl = col_l[:, 3]
        g_m = np.where(free, col_m[:, 1], 1.0)
        gl_f = np.where(free, gl, 1.0)
        h = self.h
        S = np.linalg.inv(np.eye(N) + off * (gl / h)[None, :])
        So = S @ off / h
        Sb = S @ b
        x = self._x.copy()
        yk = y0
        yd = np.zeros(N)
        xu = np.empty((N, 9))
        for k in range(self.substeps):
            yd = (refs[k] - yk) / h
            yk = refs[k]
            wm, wl = x[:, 1], x[:, 3]
            tnm = self._r_amp * np.sin(self._r_k * x[:, 0] + self._r_ph) if self._ripple_on else 0.0
            tnm = tnm + ghat
            if self._mf_on:
                comp = self._mf_comp
                tnm = tnm + np.where(
                    wm > self._mf_dz, comp, np.where(wm < -self._mf_dz, -comp, 0.0)
                )
            xu[:, :5] = x
            xu[:, 5] = yk
            xu[:, 6] = yd
            xu[:, 7] = tnm
            xu[:, 8] = self._lf_visc * wl
            xp = np.einsum("jab,jb->ja", pg, xu)
            e = -(So @ (xp[:, 3] - wl)) - Sb
            xp += col_l * e[:, None]
            if self._mf_on:
                f = _karnopp(wm, xp[:, 1], g_m, self._mf_s, self._mf_c, self._mf_iv) * free
                xp += col_m * f[:, None]
            if self._lf_on:
                f = _karnopp(wl, xp[:, 3], gl_f, self._lf_s, self._lf_c, self._lf_iv) * free
                xp += col_l * f[:, None]
            x = xp
        self._x = x
        kp, kd, ki = self._pos_gains
        self.tau_d_applied = kp * (yk - x[:, 0]) + kd * (yd - x[:, 1]) + ki * x[:, 4] + ghat
        self._advance_time()

    # ------------------------------------------------------------------ sensing
    def _publish(self) -> None:
        """Sense: encoder quantisation, torque offset and noise, transport delay."""
        x = self._x
        tm = x[:, 0]
        tau = self._K * (tm - x[:, 2])
        if self._sensors_on:
            res = self._enc_res
            tm = np.where(res > 0.0, np.floor(tm / np.where(res > 0, res, 1.0) + 0.5) * res, tm)
            j = self._noise_i
            tau = tau + self._offset + self._noise_buf[j]
            j += 1
            if j == _NOISE_BLOCK:
                self._noise_buf = self._draw_noise()
                j = 0
            self._noise_i = j
            i = self._buf_i
            self._buf_theta[i] = tm
            self._buf_tau[i] = tau
            i = (i + 1) % (self._delay + 1)
            self._buf_i = i
            tm = self._buf_theta[i]
            tau = self._buf_tau[i]
        self.theta_m[:] = tm.tolist()
        self.tau_J[:] = tau.tolist()
        ext = tau - self.gravity_model
        self.external_torque[:] = ext.tolist()
