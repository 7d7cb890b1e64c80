"""The per-cycle step shared by every tracking controller: filters, safety, limits.

Every controller of Sec. V has the form (sign convention of :mod:`lbrtrack.control.gains`)

    tau_d = Cp (theta_m,des - theta_m) + Cd (omega_m,des - omega_m)
          + Ct (tau_J,des - tau_J) - Cu (tau_J_dot,des - tau_J_dot) + tau_ff

and differs only in how the desired motor/torque states and the feedforward ``tau_ff`` follow from
the desired link trajectory (the subclasses' ``_desired``). ``omega_m`` and ``tau_J_dot`` are
backward differences low-pass filtered at 50 Hz (configurable, :mod:`lbrtrack.control.filters`).

A controller is an immutable description (frozen dataclass: parameters, gains, cut-offs,
limits); :class:`ControllerState` holds everything that changes during a run. One call per cycle:

    state = controller.new_state()
    tau_d = controller.step(state, t, theta_m, tau_J, ref)     # ref: a Reference

Safety (never an exception on the 1 kHz path):

- a desired position/derivative that is NaN, infinite or beyond :class:`JointLimits` never
  reaches ``tau_d``: the controller latches a fault (``state.fault``, bit flags of
  :mod:`.limits`) and from then on holds the link where it was (desired = estimated link
  position at the fault, at rest) until :meth:`TrackingController.clear_fault`;
- a NaN/inf measurement is replaced by the last valid one and latches ``FAULT_MEASUREMENT``;
- ``tau_d`` is clamped to ``+-limits.torque`` and slew-limited to ``limits.torque_rate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lbrtrack.control.filters import lowpass_alpha
from lbrtrack.control.runtime.limits import (
    A1_LIMITS,
    FAULT_MEASUREMENT,
    FAULT_REF_ACCELERATION,
    FAULT_REF_NONFINITE,
    FAULT_REF_POSITION,
    FAULT_REF_VELOCITY,
    JointLimits,
)
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import JointParams

_isfinite = math.isfinite


class ControllerState:
    """Mutable run state of a :class:`TrackingController` (one per joint and run).

    Attributes (SI): ``t`` time of the last step; ``omega_m`` filtered motor velocity;
    ``tau_J_dot`` filtered joint-torque rate; ``theta_l_est`` the eq. 3 link estimate;
    ``theta_m_des``, ``omega_m_des``, ``tau_J_des``, ``tau_J_dot_des``, ``tau_ff`` the desired
    states and feedforward of the last step; ``tau_d`` the last (limited) command; ``fault`` the
    latched fault bits (0 = none); ``bad_samples`` how many inputs were rejected; ``hold`` the
    reference held after a fault; ``ff_state`` the model-based feedforward filter memory;
    ``history`` / ``history_index`` its ring buffer of desired states (delay compensation);
    ``des_*`` its filtered desired motor velocity and joint-torque rate.
    """

    __slots__ = (
        "bad_samples",
        "des_omega_f",
        "des_primed",
        "des_tau_dot_f",
        "fault",
        "ff_primed",
        "ff_state",
        "history",
        "history_index",
        "hold",
        "omega_m",
        "omega_m_des",
        "primed",
        "steps",
        "t",
        "tau_J_des",
        "tau_J_dot",
        "tau_J_dot_des",
        "tau_J_prev",
        "tau_d",
        "tau_ff",
        "theta_l_est",
        "theta_m_des",
        "theta_m_prev",
    )

    def __init__(self) -> None:
        self.hold = Reference()
        self.history: list[list[float]] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the run: filters unprimed, no fault, zero command."""
        self.t = 0.0
        self.primed = False
        self.theta_m_prev = 0.0
        self.tau_J_prev = 0.0
        self.omega_m = 0.0
        self.tau_J_dot = 0.0
        self.theta_l_est = 0.0
        self.theta_m_des = 0.0
        self.omega_m_des = 0.0
        self.tau_J_des = 0.0
        self.tau_J_dot_des = 0.0
        self.tau_ff = 0.0
        self.tau_d = 0.0
        self.fault = 0
        self.bad_samples = 0
        self.steps = 0
        self.ff_state = 0.0
        self.ff_primed = False
        self.history_index = 0
        self.des_primed = False
        self.des_omega_f = 0.0
        self.des_tau_dot_f = 0.0
        self.hold.set(0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackingController:
    """Common description of the Sec. V controllers (subclasses set gains and ``_desired``).

    Attributes:
        params: the identified joint (eq. 6, 2, 3).
        dt: sample period, s (1 kHz on FRI).
        velocity_cutoff_hz: cut-off of the motor-velocity backward difference, Hz.
        torque_rate_cutoff_hz: cut-off of the joint-torque-rate backward difference, Hz.
        limits: joint limits (reference plausibility, torque and slew limits).
    """

    params: JointParams
    dt: float = 1e-3
    velocity_cutoff_hz: float = 50.0
    torque_rate_cutoff_hz: float = 50.0
    limits: JointLimits = A1_LIMITS
    Cp: float = field(init=False, default=0.0)
    Cd: float = field(init=False, default=0.0)
    Ct: float = field(init=False, default=0.0)
    Cu: float = field(init=False, default=0.0)
    _alpha_v: float = field(init=False, repr=False, default=0.0)
    _alpha_t: float = field(init=False, repr=False, default=0.0)
    _inv_dt: float = field(init=False, repr=False, default=0.0)
    _inv_K: float = field(init=False, repr=False, default=0.0)
    _slew: float = field(init=False, repr=False, default=0.0)

    name = "controller"

    def __post_init__(self) -> None:
        if not isinstance(self.params, JointParams):
            raise ParameterError(f"{self.name}: 'params' must be JointParams, got {self.params!r}")
        if not isinstance(self.limits, JointLimits):
            raise ParameterError(f"{self.name}: 'limits' must be JointLimits, got {self.limits!r}")
        object.__setattr__(self, "_alpha_v", lowpass_alpha(self.velocity_cutoff_hz, self.dt))
        object.__setattr__(self, "_alpha_t", lowpass_alpha(self.torque_rate_cutoff_hz, self.dt))
        object.__setattr__(self, "_inv_dt", 1.0 / self.dt)
        object.__setattr__(self, "_inv_K", 1.0 / self.params.K)
        object.__setattr__(self, "_slew", self.limits.torque_rate * self.dt)

    def _take_gains(self, kind: type) -> None:
        """Check that ``self.gains`` is a ``kind`` (PDGains / FSFGains) and copy its gains into
        the flat float fields the step reads (``Ct``, ``Cu`` are 0 for PD)."""
        g = self.gains  # type: ignore[attr-defined]
        if not isinstance(g, kind):
            raise ParameterError(f"{self.name}: 'gains' must be {kind.__name__}, got {g!r}")
        for key in ("Cp", "Cd", "Ct", "Cu"):
            object.__setattr__(self, key, float(getattr(g, key, 0.0)))

    def new_state(self) -> ControllerState:
        """A fresh run state (filters prime on the first step, command starts at 0)."""
        return ControllerState()

    def clear_fault(self, state: ControllerState) -> None:
        """Acknowledge a latched fault; the next step follows the reference again."""
        state.fault = 0

    def _desired(self, state: ControllerState, ref: Reference) -> None:
        """Set ``state.theta_m_des, omega_m_des, tau_J_des, tau_J_dot_des, tau_ff``."""
        raise NotImplementedError

    def step(
        self, state: ControllerState, t: float, theta_m: float, tau_J: float, ref: Reference
    ) -> float:
        """One control cycle: measurements (rad, N m) and the desired link motion -> tau_d (N m).

        ``t`` (s) is recorded in the state; filters and limits use the nominal ``dt``.
        """
        state.t = t
        state.steps += 1
        if _isfinite(theta_m) and _isfinite(tau_J):
            if state.primed:
                a = self._alpha_v
                state.omega_m += a * ((theta_m - state.theta_m_prev) * self._inv_dt - state.omega_m)
                a = self._alpha_t
                state.tau_J_dot += a * ((tau_J - state.tau_J_prev) * self._inv_dt - state.tau_J_dot)
            else:
                state.primed = True
            state.theta_m_prev = theta_m
            state.tau_J_prev = tau_J
        else:
            theta_m = state.theta_m_prev
            tau_J = state.tau_J_prev
            state.bad_samples += 1
            if not state.fault:
                self._latch(state, FAULT_MEASUREMENT, theta_m, tau_J)
            else:
                state.fault |= FAULT_MEASUREMENT
        state.theta_l_est = theta_m - tau_J * self._inv_K

        lim = self.limits
        pos = ref.pos
        vel = ref.vel
        acc = ref.acc
        code = 0
        if not _isfinite(pos + vel + acc + ref.jerk + ref.snap):
            code = FAULT_REF_NONFINITE
        else:
            if pos > lim.position or pos < -lim.position:
                code = FAULT_REF_POSITION
            if vel > lim.velocity or vel < -lim.velocity:
                code |= FAULT_REF_VELOCITY
            if abs(acc) > lim.acceleration or abs(ref.jerk) > lim.jerk or abs(ref.snap) > lim.snap:
                code |= FAULT_REF_ACCELERATION
        if code:
            state.bad_samples += 1
            if not state.fault:
                self._latch(state, code, theta_m, tau_J)
            else:
                state.fault |= code
        self._desired(state, state.hold if state.fault else ref)

        tau = (
            self.Cp * (state.theta_m_des - theta_m)
            + self.Cd * (state.omega_m_des - state.omega_m)
            + self.Ct * (state.tau_J_des - tau_J)
            - self.Cu * (state.tau_J_dot_des - state.tau_J_dot)
            + state.tau_ff
        )
        tmax = lim.torque
        if tau > tmax:
            tau = tmax
        elif tau < -tmax:
            tau = -tmax
        prev = state.tau_d
        ds = self._slew
        if tau > prev + ds:
            tau = prev + ds
        elif tau < prev - ds:
            tau = prev - ds
        state.tau_d = tau
        return tau

    def _latch(self, state: ControllerState, code: int, theta_m: float, tau_J: float) -> None:
        """Enter the hold: desired = the estimated link position now (clamped to range), at rest."""
        state.fault = code
        hold = theta_m - tau_J * self._inv_K
        pmax = self.limits.position
        hold = pmax if hold > pmax else (-pmax if hold < -pmax else hold)
        state.hold.set(hold)

    def describe(self) -> dict[str, object]:
        """JSON-friendly description: name, gains, cut-offs, limits."""
        return {
            "name": self.name,
            "gains": {"Cp": self.Cp, "Cd": self.Cd, "Ct": self.Ct, "Cu": self.Cu},
            "dt": self.dt,
            "velocity_cutoff_hz": self.velocity_cutoff_hz,
            "torque_rate_cutoff_hz": self.torque_rate_cutoff_hz,
            "torque_limit": self.limits.torque,
            "torque_rate_limit": self.limits.torque_rate,
        }
