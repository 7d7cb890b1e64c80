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

Saturation (``docs/controllers.md``, "Saturation and recovery"): every law keeps one
command-dependent memory besides the slew limiter's (``state.tau_d``), the *governed offset*
``state.gov_pos`` (rad of motor position, with its rate ``state.gov_vel``) added to the desired
motor state. Whenever the command that goes out differs from the law's output ``u`` (the
controller's own clamp and slew, or the FRI guard after it: :meth:`TrackingController.sent`),
the offset absorbs the difference, ``gov_pos += (tau_sent - u) / Cp``, so the law's output
with the new offset *is* the torque that was sent (back-calculation, anti-windup): the loop
never demands a torque the slew-limited drive cannot follow, so the slew limiter's lag never
enters the loop (the sustained +-320 N m bang-bang cycle through the slew limit it otherwise
starts is that lag). Once
the command is no longer limited, the offset returns to zero as a critically damped
second-order motion of bandwidth ``recovery_bandwidth_hz`` (default half the loop's rigid-body
bandwidth ``wc = sqrt(Cp / (Jc + (1 + Ct) Jl))``), which a loop of twice that bandwidth
follows; an offset small enough that returning at ``wc`` itself keeps the feedback's torque
rate ``Cp |gov_vel| <= Cp wc |gov_pos| / e`` within half the slew limit returns at ``wc``. A
return the drive cannot follow is limited again and absorbed again. Without saturation the
offset stays exactly zero and the law is unchanged (``recovery=False``: the literal law).
``state.saturated`` tells whether this cycle's command was limited. The offset absorbs only
from the :data:`RECOVERY_ONSET_CYCLES` + 1-th limited cycle in a row on (a one-sample clip at
an acceleration corner stays the literal law's).

Ripple compensation (``ripple_compensation``, with an identified
:class:`~lbrtrack.model.ripple.RippleModel` referred to ``tau_d``; ``docs/controllers.md``):

- ``"feedforward"``: subtract the ripple the joint will feel over the coming sample. The sensed
  position is ``ripple_delay`` samples old and the command is held over the next sample, so the
  ripple is evaluated at ``theta_m + omega_m (ripple_delay + 1/2) dt``; the command reaches the
  apparent motor through ``(1 + (bc/K) s)`` (eq. 6), so each harmonic (spatial wavenumber
  ``k_h = 2 pi h / period``, time frequency ``k_h omega_m``) is divided by that factor:
  ``a_h (sin psi - x cos psi) / (1 + x^2)`` with ``psi = k_h theta + phi_h``,
  ``x = k_h omega_m bc/K``;
- ``"spatial"``: a position-domain notch on the torque measurement. For each identified
  harmonic an adaptive (LMS) notch with references ``sin/cos(k_h theta_m)`` removes the
  component of ``tau_J`` periodic in motor position, whatever the speed (a fixed spatial
  frequency is a moving time frequency). Its input is ``tau_J`` minus a 2 Hz low-pass (so a
  static torque is not learnt), it adapts only while the fundamental passes faster than 3 Hz,
  and its bandwidth is ``notch_bandwidth_hz``. The filtered ``tau_J`` is what the torque
  feedback (``Ct``, ``Cu``) and the link estimate see; only the amplitudes' phases are learnt,
  the model supplies period and harmonics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from lbrtrack.control.filters import lowpass_alpha
from lbrtrack.control.runtime.feedforward import (
    DEFAULT_FOLLOWING_POLES_HZ,
    Feedforward,
    setup_feedforward,
)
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
from lbrtrack.core.vocabulary import Law
from lbrtrack.errors import ParameterError
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.params import JointParams
from lbrtrack.model.ripple import RippleModel

__all__ = [
    "MAX_RIPPLE_HARMONICS",
    "NOTCH_HIGHPASS_HZ",
    "NOTCH_MIN_RIPPLE_HZ",
    "RIPPLE_COMPENSATIONS",
    "ControllerState",
    "TrackingController",
]


_isfinite = math.isfinite
_sin = math.sin
_cos = math.cos

#: ``ripple_compensation`` values and their codes (the native core's ``ripple_mode``).
RIPPLE_COMPENSATIONS = {"none": 0, "feedforward": 1, "spatial": 2}
#: Most harmonics a compensated controller evaluates (the native core's fixed arrays).
MAX_RIPPLE_HARMONICS = 8
#: The spatial notch: high-pass corner of its input (Hz) and the fundamental's frequency below
#: which it does not adapt (Hz).
NOTCH_HIGHPASS_HZ = 2.0
NOTCH_MIN_RIPPLE_HZ = 3.0
#: Cycles a command may be limited in a row before the governed offset absorbs the excess: a
#: clip of a few samples (an acceleration corner's jerk through Cd) is shorter than the 50 Hz
#: derivative filters' time constant (3.2 ms) and builds no slew lag in the loop.
RECOVERY_ONSET_CYCLES = 4


class ControllerState:
    """Mutable run state of a :class:`TrackingController` (one per joint and run).

    Attributes (SI): ``t`` time of the last step; ``omega_m`` filtered motor velocity;
    ``tau_J_dot`` filtered joint-torque rate; ``theta_l_est`` the eq. 3 link estimate;
    ``theta_m_des``, ``omega_m_des``, ``tau_J_des``, ``tau_J_dot_des``, ``tau_ff`` the desired
    states and feedforward of the last step; ``tau_d`` the last (limited) command; ``fault`` the
    latched fault bits (0 = none); ``bad_samples`` how many inputs were rejected; ``hold`` the
    reference held after a fault; ``ff_state`` the model-based feedforward filter memory;
    ``history`` / ``history_index`` its ring buffer of desired states (delay compensation);
    ``des_*`` its filtered desired motor velocity and joint-torque rate; ``notch`` the spatial
    notch's coefficients (sine, cosine per harmonic), ``notch_lp`` its input low-pass,
    ``ripple_ff`` the last ripple feedforward (N m); ``gov_pos`` (rad), ``gov_vel`` (rad/s)
    the governed offset of the desired motor state (module doc); ``saturated`` whether the
    last command was limited (clamp, slew or guard); ``u`` the law's output before the limits
    (N m).
    ``ripple_ff`` the last ripple feedforward (N m); ``ff_x`` the internal joint of the
    ``model-following`` feedforward (theta_m rad, p N m s, theta_l rad, omega_l rad/s), ``ff_u``
    its last (limited) command, ``ff_limited`` how many cycles the torque or torque-rate limit
    cut it, ``mf_*`` its measurement-filter memories (:mod:`.feedforward`).

    The gains in force (the run's, as pinocchio's ``Data`` holds what a ``Model`` computes):
    ``Cp`` (N m/rad), ``Cd`` (N m s/rad), ``Ct``, ``Cu`` (s) of the law, ``jl`` the link
    inertia its feedforward uses (kg m^2), ``ff_gain`` FSF's inertial feedforward gain
    (kg m^2), ``gov_inv_cp`` the governed offset's back-calculation ``1/Cp`` (rad/(N m); 0:
    no recovery). :meth:`TrackingController.new_state` sets them to the description's design
    gains; a live gain schedule (:mod:`.schedule`) sets them every cycle. :meth:`reset`
    keeps them (they are the run's gains, not a filter memory); the description itself is
    never changed.
    """

    __slots__ = (
        "Cd",
        "Cp",
        "Ct",
        "Cu",
        "bad_samples",
        "des_omega_f",
        "des_primed",
        "des_tau_dot_f",
        "fault",
        "ff_gain",
        "ff_limited",
        "ff_primed",
        "ff_state",
        "ff_u",
        "ff_x",
        "gov_inv_cp",
        "gov_pos",
        "gov_vel",
        "history",
        "history_index",
        "hold",
        "jl",
        "mf_omega",
        "mf_primed",
        "mf_steps",
        "mf_tau_dot",
        "mf_tau_prev",
        "mf_theta_prev",
        "notch",
        "notch_lp",
        "notch_primed",
        "omega_m",
        "omega_m_des",
        "primed",
        "ripple_ff",
        "sat_run",
        "saturated",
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
        "u",
    )

    def __init__(self) -> None:
        self.hold = Reference()
        self.history: list[list[float]] | None = None
        self.notch = [0.0] * (2 * MAX_RIPPLE_HARMONICS)
        self.ff_x = [0.0] * 4
        self.Cp = 0.0
        self.Cd = 0.0
        self.Ct = 0.0
        self.Cu = 0.0
        self.jl = 0.0
        self.ff_gain = 0.0
        self.gov_inv_cp = 0.0
        self.reset()

    def reset(self) -> None:
        """Forget the run: filters unprimed, no fault, zero command (the gains in force
        stay)."""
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
        self.notch_lp = 0.0
        self.notch_primed = False
        self.ripple_ff = 0.0
        self.gov_pos = 0.0
        self.gov_vel = 0.0
        self.saturated = False
        self.sat_run = 0
        self.u = 0.0
        for i in range(len(self.notch)):
            self.notch[i] = 0.0
        self.mf_primed = False
        self.mf_steps = 0
        self.mf_omega = 0.0
        self.mf_tau_dot = 0.0
        self.mf_theta_prev = 0.0
        self.mf_tau_prev = 0.0
        self.ff_u = 0.0
        self.ff_limited = 0
        for i in range(4):
            self.ff_x[i] = 0.0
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
        ripple: the identified ripple referred to ``tau_d`` (needed unless compensation is
            ``"none"``).
        ripple_compensation: ``"none"``, ``"feedforward"`` or ``"spatial"`` (module doc).
        ripple_delay: sensor delay the feedforward predicts over, samples.
        notch_bandwidth_hz: adaptation bandwidth of the spatial notch, Hz.
        recovery: the rate-saturation-aware governed offset (module doc); False: the literal law.
        recovery_bandwidth_hz: bandwidth of the offset's return, Hz (None: half the loop's
            rigid-body bandwidth, :meth:`loop_bandwidth`).
        feedforward: the reference feedforward (:class:`.feedforward.Feedforward`: none,
            inertial, model, model-following; a law's own default otherwise).
        friction: the link friction the ``model`` feedforwards invert (default: linear ``bl``).
        measurement_delay: whole samples of sensor delay the ``model`` feedforwards compensate.
        following_poles_hz: the ``model-following`` internal loop's four poles, Hz.
    """

    params: JointParams
    dt: float = 1e-3
    velocity_cutoff_hz: float = 50.0
    torque_rate_cutoff_hz: float = 50.0
    limits: JointLimits = A1_LIMITS
    ripple: RippleModel | None = None
    ripple_compensation: str = "none"
    ripple_delay: int = 1
    notch_bandwidth_hz: float = 2.0
    recovery: bool = True
    recovery_bandwidth_hz: float | None = None
    feedforward: Feedforward = Feedforward.INERTIAL
    friction: LinkFriction | None = None
    measurement_delay: int = 0
    following_poles_hz: tuple[float, ...] = DEFAULT_FOLLOWING_POLES_HZ
    Cp: float = field(init=False, default=0.0)
    Cd: float = field(init=False, default=0.0)
    Ct: float = field(init=False, default=0.0)
    Cu: float = field(init=False, default=0.0)
    _alpha_v: float = field(init=False, repr=False, default=0.0)
    _alpha_t: float = field(init=False, repr=False, default=0.0)
    _inv_dt: float = field(init=False, repr=False, default=0.0)
    _inv_K: float = field(init=False, repr=False, default=0.0)
    _slew: float = field(init=False, repr=False, default=0.0)
    _r_mode: int = field(init=False, repr=False, default=0)
    _r_terms: tuple[tuple[float, float, float], ...] = field(init=False, repr=False, default=())
    _r_horizon: float = field(init=False, repr=False, default=0.0)
    _r_lag: float = field(init=False, repr=False, default=0.0)
    _r_mu: float = field(init=False, repr=False, default=0.0)
    _r_alpha: float = field(init=False, repr=False, default=0.0)
    _r_min_rate: float = field(init=False, repr=False, default=0.0)
    _g_inv_cp: float = field(init=False, repr=False, default=0.0)
    _g_w2dt: float = field(init=False, repr=False, default=0.0)
    _g_2wdt: float = field(init=False, repr=False, default=0.0)
    _g_dt: float = field(init=False, repr=False, default=0.0)
    _g_lin: float = field(init=False, repr=False, default=0.0)
    _g_w2dt_hi: float = field(init=False, repr=False, default=0.0)
    _g_2wdt_hi: float = field(init=False, repr=False, default=0.0)
    # the feedforward's constants (lbrtrack.control.runtime.feedforward.setup_feedforward)
    _ff_code: int = field(init=False, repr=False, default=1)
    _fc: float = field(init=False, repr=False, default=0.0)
    _fd: float = field(init=False, repr=False, default=0.0)
    _inv_vs2: float = field(init=False, repr=False, default=0.0)
    _inv_eps: float = field(init=False, repr=False, default=0.0)
    _bv: float = field(init=False, repr=False, default=0.0)
    _beta: float = field(init=False, repr=False, default=0.0)
    _lead: float = field(init=False, repr=False, default=0.0)
    _k_bc: float = field(init=False, repr=False, default=0.0)
    _mf: tuple = field(init=False, repr=False, default=())

    name = "controller"
    #: The law's native number (:class:`~lbrtrack.core.vocabulary.Law`); None: no native form.
    law: ClassVar[Law | None] = None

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
        self._setup_ripple()
        setup_feedforward(self)

    def _setup_ripple(self) -> None:
        """Check the ripple options and precompute the per-harmonic constants."""
        mode = RIPPLE_COMPENSATIONS.get(self.ripple_compensation)
        if mode is None:
            raise ParameterError(
                f"{self.name}: 'ripple_compensation' must be one of "
                f"{list(RIPPLE_COMPENSATIONS)}, got {self.ripple_compensation!r}"
            )
        r = self.ripple
        if r is not None and not isinstance(r, RippleModel):
            raise ParameterError(f"{self.name}: 'ripple' must be a RippleModel, got {r!r}")
        d = self.ripple_delay
        if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= 100:
            raise ParameterError(
                f"{self.name}: 'ripple_delay' must be an integer in [0, 100], got {d!r}"
            )
        bw = self.notch_bandwidth_hz
        if not (isinstance(bw, int | float) and math.isfinite(bw) and 0.0 < bw < 0.1 / self.dt):
            raise ParameterError(
                f"{self.name}: 'notch_bandwidth_hz' must be in (0, {0.1 / self.dt:g}) Hz,"
                f" got {bw!r}"
            )
        if mode == 0:
            return
        if r is None:
            raise ParameterError(
                f"{self.name}: ripple_compensation {self.ripple_compensation!r} needs a 'ripple'"
                " model (an identified [ripple] table)"
            )
        if len(r.harmonics) > MAX_RIPPLE_HARMONICS:
            raise ParameterError(
                f"{self.name}: at most {MAX_RIPPLE_HARMONICS} ripple harmonics, got"
                f" {len(r.harmonics)}"
            )
        k0 = 2.0 * math.pi / r.period
        terms = tuple(
            (h * k0, a, p) for h, a, p in zip(r.harmonics, r.amplitude, r.phase, strict=True)
        )
        object.__setattr__(self, "_r_mode", mode)
        object.__setattr__(self, "_r_terms", terms)
        object.__setattr__(self, "_r_horizon", (d + 0.5) * self.dt)
        object.__setattr__(self, "_r_lag", self.params.bc / self.params.K)
        object.__setattr__(self, "_r_mu", 2.0 * math.pi * bw * self.dt)
        object.__setattr__(self, "_r_alpha", lowpass_alpha(NOTCH_HIGHPASS_HZ, self.dt))
        object.__setattr__(self, "_r_min_rate", 2.0 * math.pi * NOTCH_MIN_RIPPLE_HZ)

    def _notch(self, state: ControllerState, theta_m: float, tau_J: float) -> float:
        """The spatial notch (module doc): ``tau_J`` without its position-periodic part."""
        if state.notch_primed:
            state.notch_lp += self._r_alpha * (tau_J - state.notch_lp)
        else:
            state.notch_lp = tau_J
            state.notch_primed = True
        c = state.notch
        est = 0.0
        i = 0
        for k, _a, _p in self._r_terms:
            x = k * theta_m
            est += c[i] * _sin(x) + c[i + 1] * _cos(x)
            i += 2
        w = state.omega_m
        if w < 0.0:
            w = -w
        if w * self._r_terms[0][0] > self._r_min_rate:
            g = self._r_mu * (tau_J - state.notch_lp - est)
            i = 0
            for k, _a, _p in self._r_terms:
                x = k * theta_m
                c[i] += g * _sin(x)
                c[i + 1] += g * _cos(x)
                i += 2
        return tau_J - est

    def _ripple_feedforward(self, state: ControllerState, theta_m: float) -> float:
        """The ripple the joint feels over the coming sample, as a ``tau_d`` (N m; module doc)."""
        w = state.omega_m
        th = theta_m + w * self._r_horizon
        wl = w * self._r_lag
        ff = 0.0
        for k, a, p in self._r_terms:
            psi = k * th + p
            x = k * wl
            ff += a * (_sin(psi) - x * _cos(psi)) / (1.0 + x * x)
        return ff

    def _take_gains(self, kind: type) -> None:
        """Check that ``self.gains`` is a ``kind`` (PDGains / FSFGains) and copy its gains into
        the flat float fields the step reads (``Ct``, ``Cu`` are 0 for PD)."""
        g = self.gains  # type: ignore[attr-defined]
        if not isinstance(g, kind):
            raise ParameterError(f"{self.name}: 'gains' must be {kind.__name__}, got {g!r}")
        for key in ("Cp", "Cd", "Ct", "Cu"):
            object.__setattr__(self, key, float(getattr(g, key, 0.0)))
        self._setup_recovery()

    def loop_bandwidth(self) -> float:
        """The loop's rigid-body bandwidth, rad/s: ``sqrt(Cp / (Jc + (1 + Ct) Jl))``.

        With the spring stiff against the loop (``theta_m ~ theta_l``, ``tau_J ~ Jl theta''``)
        eq. 6 and the law give ``(Jc + (1 + Ct) Jl) theta'' + ... = Cp e + ...``; the torque
        feedback ``Ct`` (negative for the FSF designs) lightens the inertia the position gain
        moves. (Falls back to ``Jc + Jl`` when ``1 + Ct <= 0``.)
        """
        p = self.params
        inertia = p.Jc + (1.0 + self.Ct) * p.Jl
        if inertia <= 0.0:
            inertia = p.Jc + p.Jl
        return math.sqrt(self.Cp / inertia) if self.Cp > 0.0 else 0.0

    def _setup_recovery(self) -> None:
        """Check the recovery options; constants of the governed offset (module doc)."""
        if not isinstance(self.recovery, bool):
            raise ParameterError(f"{self.name}: 'recovery' must be a bool, got {self.recovery!r}")
        bw = self.recovery_bandwidth_hz
        if bw is not None and not (
            isinstance(bw, int | float) and math.isfinite(bw) and 0.0 < bw < 0.05 / self.dt
        ):
            raise ParameterError(
                f"{self.name}: 'recovery_bandwidth_hz' must be in (0, {0.05 / self.dt:g}) Hz"
                f" or None, got {bw!r}"
            )
        if not self.recovery or self.Cp <= 0.0:
            return
        wc = self.loop_bandwidth()
        w = 0.5 * wc if bw is None else 2.0 * math.pi * bw
        w_hi = max(w, wc)
        object.__setattr__(self, "_g_inv_cp", 1.0 / self.Cp)
        object.__setattr__(self, "_g_w2dt", w * w * self.dt)
        object.__setattr__(self, "_g_2wdt", 2.0 * w * self.dt)
        object.__setattr__(self, "_g_w2dt_hi", w_hi * w_hi * self.dt)
        object.__setattr__(self, "_g_2wdt_hi", 2.0 * w_hi * self.dt)
        object.__setattr__(self, "_g_dt", self.dt)
        # an offset this small returns at the loop's own bandwidth wc: the feedback's torque
        # rate Cp |g'| <= Cp wc |g| / e stays within half the slew limit
        object.__setattr__(
            self, "_g_lin", math.e * self.limits.torque_rate / (2.0 * self.Cp * w_hi)
        )

    def recovery_bandwidth(self) -> float:
        """The governed offset's return bandwidth in use, rad/s (0: no recovery)."""
        return math.sqrt(self._g_w2dt / self.dt) if self._g_inv_cp else 0.0

    def sent(self, state: ControllerState, tau_sent: float) -> None:
        """Tell the law the torque that was actually sent this cycle (N m, after the FRI
        guard's clamp and slew): a difference from its own command is absorbed into the
        governed offset (anti-windup, module doc) and the slew limiter continues from it."""
        d = tau_sent - state.tau_d
        if d != 0.0 and _isfinite(tau_sent):
            state.gov_pos += d * state.gov_inv_cp
            state.tau_d = tau_sent
            state.saturated = True

    def new_state(self) -> ControllerState:
        """A fresh run state (filters prime on the first step, command starts at 0), with the
        desired-state ring buffer of ``measurement_delay`` cycles for the model feedforwards."""
        state = ControllerState()
        if self._ff_code >= 2 and self.measurement_delay:
            state.history = [[0.0] * (self.measurement_delay + 1) for _ in range(4)]
        self.design_gains(state)
        return state

    def design_gains(self, state: ControllerState) -> None:
        """Put this description's design gains in force in ``state`` (``Cp``, ``Cd``, ``Ct``,
        ``Cu``, the feedforward's ``jl`` = ``params.Jl`` kg m^2, ``ff_gain``, ``gov_inv_cp``):
        what :meth:`new_state` starts from and a gain schedule moves away from."""
        state.Cp = self.Cp
        state.Cd = self.Cd
        state.Ct = self.Ct
        state.Cu = self.Cu
        state.jl = self.params.Jl
        state.ff_gain = self._design_ff_gain()
        state.gov_inv_cp = self._g_inv_cp

    def _design_ff_gain(self) -> float:
        """The inertial feedforward gain of the design (kg m^2; FSF's, 0 for the others)."""
        return 0.0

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
                if self._r_mode == 2:
                    tau_J = self._notch(state, theta_m, tau_J)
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
            state.Cp * (state.theta_m_des + state.gov_pos - theta_m)
            + state.Cd * (state.omega_m_des + state.gov_vel - state.omega_m)
            + state.Ct * (state.tau_J_des - tau_J)
            - state.Cu * (state.tau_J_dot_des - state.tau_J_dot)
            + state.tau_ff
        )
        if self._r_mode == 1:
            ff = self._ripple_feedforward(state, theta_m)
            state.ripple_ff = ff
            tau -= ff
        u = tau
        state.u = u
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
        if tau != u:
            state.saturated = True
            state.sat_run += 1
            if state.sat_run > RECOVERY_ONSET_CYCLES:
                state.gov_pos += (tau - u) * state.gov_inv_cp
        else:
            state.saturated = False
            state.sat_run = 0
            g = state.gov_pos
            v = state.gov_vel
            if g != 0.0 or v != 0.0:
                if -self._g_lin <= g <= self._g_lin:
                    v -= self._g_w2dt_hi * g + self._g_2wdt_hi * v
                else:
                    v -= self._g_w2dt * g + self._g_2wdt * v
                state.gov_vel = v
                state.gov_pos = g + v * self._g_dt
        return tau

    def _latch(self, state: ControllerState, code: int, theta_m: float, tau_J: float) -> None:
        """Enter the hold: desired = the estimated link position now (clamped to range), at rest."""
        state.fault = code
        hold = theta_m - tau_J * self._inv_K
        pmax = self.limits.position
        hold = pmax if hold > pmax else (-pmax if hold < -pmax else hold)
        state.hold.set(hold)

    def native_fields(self) -> dict[str, object]:
        """This description as the native core's ``ControllerConfig`` fields (field name ->
        value; ``"law"`` a :class:`~lbrtrack.core.vocabulary.Law`, ``"ripple"`` the harmonics'
        (wavenumbers rad/rad, amplitudes N m, phases rad) or None, ``"following"`` the
        model-following filter's rows or None): the numbers the Python step uses, so both
        paths run the same arithmetic (the governed offset's ``gov_*`` constants and the
        feedforward's included). Laws add their own fields."""
        p, lim = self.params, self.limits
        terms = self._r_terms
        return {
            "law": self.law,
            **{"Jc": p.Jc, "bc": p.bc, "Jl": p.Jl, "bl": p.bl, "K": p.K},
            **{"Cp": self.Cp, "Cd": self.Cd, "Ct": self.Ct, "Cu": self.Cu},
            **{"alpha_v": self._alpha_v, "alpha_t": self._alpha_t, "inv_dt": self._inv_dt},
            **{"inv_K": self._inv_K, "slew": self._slew},
            **{"lim_position": lim.position, "lim_velocity": lim.velocity},
            **{"lim_acceleration": lim.acceleration, "lim_jerk": lim.jerk},
            **{"lim_snap": lim.snap, "lim_torque": lim.torque},
            "ripple_mode": self._r_mode,
            "ripple": (
                ([k for k, _, _ in terms], [a for _, a, _ in terms], [q for _, _, q in terms])
                if self._r_mode
                else None
            ),
            **{"ripple_horizon": self._r_horizon, "ripple_lag": self._r_lag},
            **{"notch_mu": self._r_mu, "notch_alpha": self._r_alpha},
            "notch_min_rate": self._r_min_rate,
            **{"gov_inv_cp": self._g_inv_cp, "gov_w2dt": self._g_w2dt, "gov_2wdt": self._g_2wdt},
            **{"gov_dt": self._g_dt, "gov_lin": self._g_lin, "gov_w2dt_hi": self._g_w2dt_hi},
            **{"gov_2wdt_hi": self._g_2wdt_hi, "lim_torque_rate": lim.torque_rate},
            **self._feedforward_fields(),
        }

    def _feedforward_fields(self) -> dict[str, object]:
        """The reference feedforward's native fields (:mod:`.feedforward`): its mode and, for
        the model feedforwards, their constants, the delay (samples) and ``"following"`` (the
        model-following filter's rows, or None)."""
        out: dict[str, object] = {"ff_mode": self._ff_code, "following": None}
        if self._ff_code < 2:
            return out
        out |= {"fc": self._fc, "fd": self._fd, "inv_vs2": self._inv_vs2}
        out |= {"inv_eps": self._inv_eps, "bv": self._bv, "beta": self._beta}
        out |= {"lead": self._lead, "k_bc": self._k_bc, "delay": self.measurement_delay}
        if self._mf:
            out["following"] = tuple(list(m) for m in self._mf)
        return out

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
            "ripple_compensation": self.ripple_compensation,
            "ripple": None if self.ripple is None else self.ripple.as_dict(),
            "recovery_bandwidth_rad_s": self.recovery_bandwidth(),
            "feedforward": str(self.feedforward),
            **(
                {"following_poles_hz": list(self.following_poles_hz)}
                if self.feedforward is Feedforward.MODEL_FOLLOWING
                else {}
            ),
        }
