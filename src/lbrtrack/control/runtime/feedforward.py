"""The reference feedforward of every tracking law (two degrees of freedom).

A law (:mod:`.laws`) fixes the feedback gains; the feedforward fixes what the feedback compares
the measurements with (the desired motor position and velocity, joint torque and torque rate)
and the torque ``tau_ff`` added to the command. Every law accepts every choice
(:class:`Feedforward`):

``none``
    the law's desired states (eq. 11, 12-13 or 14), ``tau_ff = 0``.
``inertial``
    the same desired states and ``tau_ff = Jl q''`` (eq. 11-12; the paper's controllers).
``model``
    the full series-elastic inverse of the identified joint (Table I, eq. 1-8, with the link
    friction ``f`` of Fig. 4): ``tau_J,des = Jl q'' + f(q')``, ``theta_m,des = q + tau_J,des/K``
    and its two derivatives (from the reference's jerk and snap), and the command that
    produces them through eq. 6 with eq. 3 substituted,
    ``tau_ff = tau_J,des + Jc K/(bc s + K) theta_m,des''`` (a first-order lag state, evaluated
    half a sample ahead for the zero-order hold). The desired rates pass through the same lag as
    the measured ones (50 Hz low-pass and the backward difference's half sample), and the
    feedback compares the measurements with the desired states of ``measurement_delay``
    samples ago (a ring buffer). Exact for a reference smooth up to snap; a step in the
    reference's acceleration (a square wave's corner) is an impulse of jerk that no sample
    carries, so the joint falls behind by about ``Jl |delta q''| / K`` (0.7 mrad on A1 for
    2.4 rad/s^2) and only the feedback brings it back.
``model-following``
    the inverse above drives an internal copy of the identified joint (the exact zero-order-hold
    discretisation of the state space of :mod:`lbrtrack.model.statespace`, with the link
    friction beyond ``bl`` as a second input held over the sample), closed by a discrete state
    feedback ``u = u_inv + Kx (x_ref - x)`` whose four poles are ``following_poles_hz``
    (critically damped, ``z = exp(-2 pi f dt)``). ``u`` is clamped to the torque limit and
    slew-limited to the torque-rate limit (each cycle that needed it counts in
    ``state.ff_limited``), so the internal joint only does what the real one can. The desired
    states are the internal joint's (delayed by ``measurement_delay`` samples and
    differentiated through the same filters as the measurements), ``tau_ff = u``. On a smooth
    reference ``x`` stays on ``x_ref`` (the inverse is exact); after a corner the internal loop,
    free of sensor delay, noise and ripple, brings the joint back at its own poles instead of
    the feedback's. Its result does not depend on the law's gains: with the identified model
    exact, the feedback sees zero error.

The internal joint is the description's ``params`` (a live gain schedule moves the inverse's
``Jl``, not the internal joint's). The internal matrices are computed once per description
(``following_matrices``); the 1 kHz
step is plain arithmetic in a fixed order, the same in the native core
(``native/include/lbrtrack/feedforward.hpp``).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Any

from lbrtrack.core.reference import Reference
from lbrtrack.core.vocabulary import FeedforwardCode
from lbrtrack.errors import ParameterError
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.params import JointParams

__all__ = [
    "DEFAULT_FOLLOWING_POLES_HZ",
    "FEEDFORWARD_CODES",
    "Feedforward",
    "check_following_poles",
    "following_desired",
    "following_matrices",
    "model_desired",
    "setup_feedforward",
]

#: A tracking controller's description and its run state
#: (:class:`~lbrtrack.control.runtime.controller.TrackingController`, ``ControllerState``): that
#: module builds on this one, so the functions below take them by their attributes.
TrackingController = Any
ControllerState = Any

_exp = math.exp
_tanh = math.tanh


class Feedforward(StrEnum):
    """The reference feedforward of a tracking law (module doc); the value is the CLI name."""

    NONE = "none"
    INERTIAL = "inertial"
    MODEL = "model"
    MODEL_FOLLOWING = "model-following"

    @property
    def code(self) -> int:
        """The native core's ``ff_mode`` (``FeedforwardCode`` of the shared vocabulary)."""
        return FEEDFORWARD_CODES[self]

    @classmethod
    def parse(cls, value: object, where: str = "feedforward") -> Feedforward:
        """``value`` (a :class:`Feedforward` or its name) as a member, else a clear error."""
        try:
            return cls(value)
        except ValueError:
            raise ParameterError(
                f"{where}: 'feedforward' must be one of {[m.value for m in cls]}, got {value!r}"
            ) from None


#: The native core's codes of the choices (the shared vocabulary's ``FeedforwardCode``).
FEEDFORWARD_CODES = {m: int(FeedforwardCode[m.name]) for m in Feedforward}

#: The internal loop's four (critically damped) poles of ``model-following``, Hz: chosen on
#: ``lbrtrack experiment tracking`` (docs/controllers.md) between the corner error (faster poles
#: recover faster) and the 15-32 Hz band velocity (faster poles put more of the recovery there).
DEFAULT_FOLLOWING_POLES_HZ = (7.5, 7.5, 7.5, 7.5)


def check_following_poles(poles_hz: object, dt: float, where: str) -> tuple[float, ...]:
    """Four finite pole frequencies in (0, 0.2/dt) Hz, else a clear error naming ``where``.

    ``poles_hz``: the candidate poles (Hz), ``dt`` the sample period (s).
    """
    try:
        poles = tuple(float(p) for p in poles_hz)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ParameterError(
            f"{where}: 'following_poles_hz' must be four frequencies in Hz, got {poles_hz!r}"
        ) from None
    top = 0.2 / dt
    if len(poles) != 4 or not all(math.isfinite(p) and 0.0 < p < top for p in poles):
        raise ParameterError(
            f"{where}: 'following_poles_hz' must be four frequencies in (0, {top:g}) Hz,"
            f" got {poles_hz!r}"
        )
    return poles


def following_matrices(
    params: JointParams, dt: float, poles_hz: tuple[float, ...]
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """The internal joint of ``model-following``: ``(Ad, Bu, Bw, Kx)``, row-major floats.

    ``x_{k+1} = Ad x_k + Bu u_k + Bw w_k`` is the exact zero-order hold over ``dt`` (s) of the
    state space ``x = [theta_m, p, theta_l, omega_l]`` of :mod:`lbrtrack.model.statespace`
    (free link), ``u`` the command (N m) and ``w`` a link torque (N m, the friction beyond
    ``bl``). ``Kx`` places the eigenvalues of ``Ad - Bu Kx`` at ``exp(-2 pi f dt)`` for each
    ``f`` of ``poles_hz`` (Ackermann's formula; repeated poles allowed). Off-line only (numpy,
    scipy).

    ``params``: the internal joint (Table I parameters).
    """
    import numpy as np
    from scipy.linalg import expm

    from lbrtrack.model.statespace import plant_state_space

    ss = plant_state_space(params)
    m = np.zeros((6, 6))
    m[:4, :4] = ss.A * dt
    m[:4, 4] = ss.B[:, 0] * dt
    m[3, 5] = dt / params.Jl
    e = expm(m)
    ad = e[:4, :4]
    bu = e[:4, 4]
    bw = e[:4, 5]
    ctrb = np.column_stack([bu, ad @ bu, ad @ ad @ bu, ad @ ad @ ad @ bu])
    coef = np.poly(np.exp(-2.0 * math.pi * np.asarray(poles_hz, dtype=float) * dt))
    phi = sum(c * np.linalg.matrix_power(ad, 4 - i) for i, c in enumerate(coef))
    kx = np.linalg.solve(ctrb.T, np.array([0.0, 0.0, 0.0, 1.0])) @ phi
    got = np.sort(np.abs(np.linalg.eigvals(ad - np.outer(bu, kx))))
    want = np.sort(np.exp(-2.0 * math.pi * np.asarray(poles_hz, dtype=float) * dt))
    if not np.all(np.isfinite(kx)) or np.max(np.abs(got - want)) > 1e-3:
        raise ParameterError(
            f"following_poles_hz {tuple(poles_hz)}: the internal loop cannot be placed there"
            f" (eigenvalue moduli {got.tolist()})"
        )
    return (
        tuple(float(v) for v in ad.ravel()),
        tuple(float(v) for v in bu),
        tuple(float(v) for v in bw),
        tuple(float(v) for v in kx),
    )


def setup_feedforward(ctrl: TrackingController) -> None:
    """Check the feedforward fields of ``ctrl`` and precompute its constants (in place)."""
    name = ctrl.name
    ff = Feedforward.parse(ctrl.feedforward, name)
    object.__setattr__(ctrl, "feedforward", ff)
    object.__setattr__(ctrl, "_ff_code", ff.code)
    d = ctrl.measurement_delay
    if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= 100:
        raise ParameterError(
            f"{name}: 'measurement_delay' must be an integer in [0, 100], got {d!r}"
        )
    fr = ctrl.friction
    if fr is None:
        fr = LinkFriction.viscous_only(ctrl.params.bl)
        object.__setattr__(ctrl, "friction", fr)
    if not isinstance(fr, LinkFriction):
        raise ParameterError(f"{name}: 'friction' must be LinkFriction, got {fr!r}")
    object.__setattr__(ctrl, "_fc", fr.coulomb)
    object.__setattr__(ctrl, "_fd", fr.static - fr.coulomb)
    object.__setattr__(ctrl, "_inv_vs2", 1.0 / fr.stribeck_velocity**2)
    object.__setattr__(ctrl, "_inv_eps", 1.0 / fr.smoothing)
    object.__setattr__(ctrl, "_bv", fr.viscous)
    p = ctrl.params
    object.__setattr__(ctrl, "_beta", 1.0 - math.exp(-p.K / p.bc * ctrl.dt))
    object.__setattr__(ctrl, "_lead", 0.5 * ctrl.dt)
    object.__setattr__(ctrl, "_k_bc", p.K / p.bc)
    poles = check_following_poles(ctrl.following_poles_hz, ctrl.dt, name)
    object.__setattr__(ctrl, "following_poles_hz", poles)
    if ff is Feedforward.MODEL_FOLLOWING:
        object.__setattr__(ctrl, "_mf", following_matrices(p, ctrl.dt, poles))


def _inverse(
    ctrl: TrackingController, state: ControllerState, ref: Reference
) -> tuple[float, float, float, float, float]:
    """The series-elastic inverse at ``ref``: ``(tau_J, tau_J', theta_m, omega_m, tau_ff)``.

    ``tau_J`` (N m) and ``theta_m`` (rad) exact, ``omega_m`` / ``tau_J'`` passed through the
    measurement lag (their filter memories in ``state.des_*``), ``tau_ff`` (N m) the command
    through eq. 6 (its lag state ``state.ff_state``), half a sample ahead.
    """
    v = ref.vel
    a = ref.acc
    j = ref.jerk
    # friction f(v) = g(v) h(v) + bv v and its first two derivatives (lbrtrack.model.friction)
    ivs2 = ctrl._inv_vs2
    ie = ctrl._inv_eps
    de = ctrl._fd * _exp(-v * v * ivs2)
    g = ctrl._fc + de
    g1 = -2.0 * v * ivs2 * de
    g2 = de * (4.0 * v * v * ivs2 * ivs2 - 2.0 * ivs2)
    h = _tanh(v * ie)
    h1 = (1.0 - h * h) * ie
    h2 = -2.0 * h * h1 * ie
    f1 = g1 * h + g * h1 + ctrl._bv
    f2 = g2 * h + 2.0 * g1 * h1 + g * h2
    tau = state.jl * a + g * h + ctrl._bv * v
    tau_dot = state.jl * j + f1 * a
    tau_ddot = state.jl * ref.snap + f2 * a * a + f1 * j
    ik = ctrl._inv_K
    theta_des = ref.pos + tau * ik
    # desired rates through the same lag as the measured ones (low-pass, and the backward
    # difference's half sample), so that exact tracking gives zero feedback
    h = ctrl._lead
    omega_raw = v + tau_dot * ik - h * (a + tau_ddot * ik)
    tau_dot_raw = tau_dot - h * tau_ddot
    if state.des_primed:
        state.des_omega_f += ctrl._alpha_v * (omega_raw - state.des_omega_f)
        state.des_tau_dot_f += ctrl._alpha_t * (tau_dot_raw - state.des_tau_dot_f)
    else:
        state.des_primed = True
        state.des_omega_f = omega_raw
        state.des_tau_dot_f = tau_dot_raw
    target = ctrl.params.Jc * (a + tau_ddot * ik)
    if state.ff_primed:
        state.ff_state += ctrl._beta * (target - state.ff_state)
    else:
        state.ff_state = target
        state.ff_primed = True
    tau_ff = tau + h * tau_dot + state.ff_state + h * ctrl._k_bc * (target - state.ff_state)
    return tau, tau_dot, theta_des, v + tau_dot * ik, tau_ff


def _delayed(
    ctrl: TrackingController,
    state: ControllerState,
    theta: float,
    omega: float,
    tau: float,
    tau_dot: float,
) -> None:
    """Set the feedback's desired states to those of ``measurement_delay`` cycles ago."""
    hist = state.history
    if hist is None or ctrl.measurement_delay == 0:
        state.tau_J_des = tau
        state.tau_J_dot_des = tau_dot
        state.theta_m_des = theta
        state.omega_m_des = omega
        return
    h_theta, h_omega, h_tau, h_tau_dot = hist
    i = state.history_index
    n = len(h_theta)
    if state.steps <= 1:  # first cycle: fill the buffer with the present desired states
        for k in range(n):
            h_theta[k] = theta
            h_omega[k] = omega
            h_tau[k] = tau
            h_tau_dot[k] = tau_dot
    h_theta[i] = theta
    h_omega[i] = omega
    h_tau[i] = tau
    h_tau_dot[i] = tau_dot
    i += 1
    if i == n:
        i = 0
    state.history_index = i
    state.theta_m_des = h_theta[i]
    state.omega_m_des = h_omega[i]
    state.tau_J_des = h_tau[i]
    state.tau_J_dot_des = h_tau_dot[i]


def model_desired(ctrl: TrackingController, state: ControllerState, ref: Reference) -> None:
    """``model``: desired states and ``tau_ff`` from the series-elastic inverse (module doc).

    ``ctrl``: the controller description (its feedforward constants), ``state`` its run state
    (written: the desired states, ``tau_ff``), ``ref`` the desired link motion (rad and
    derivatives).
    """
    tau, _tau_dot, theta, _omega, tau_ff = _inverse(ctrl, state, ref)
    _delayed(ctrl, state, theta, state.des_omega_f, tau, state.des_tau_dot_f)
    state.tau_ff = tau_ff


def following_desired(ctrl: TrackingController, state: ControllerState, ref: Reference) -> None:
    """``model-following``: the internal joint driven by the inverse (module doc).

    ``ctrl``: the controller description (its feedforward constants), ``state`` its run state
    (written: the desired states, ``tau_ff``), ``ref`` the desired link motion (rad and
    derivatives).
    """
    tau, tau_dot, theta_r, omega_r, u_inv = _inverse(ctrl, state, ref)
    p = ctrl.params
    ad, bu, bw, kx = ctrl._mf  # type: ignore[attr-defined]
    x = state.ff_x
    p_r = p.Jc * omega_r - p.bc * ctrl._inv_K * (u_inv - tau)
    if not state.mf_primed:
        state.mf_primed = True
        x[0] = theta_r
        x[1] = p_r
        x[2] = ref.pos
        x[3] = ref.vel
        state.ff_u = u_inv
    x0 = x[0]
    x1 = x[1]
    x2 = x[2]
    x3 = x[3]
    u = u_inv + (
        kx[0] * (theta_r - x0)
        + kx[1] * (p_r - x1)
        + kx[2] * (ref.pos - x2)
        + kx[3] * (ref.vel - x3)
    )
    limited = False
    tmax = ctrl.limits.torque
    if u > tmax:
        u = tmax
        limited = True
    elif u < -tmax:
        u = -tmax
        limited = True
    prev = state.ff_u
    ds = ctrl._slew
    if u > prev + ds:
        u = prev + ds
        limited = True
    elif u < prev - ds:
        u = prev - ds
        limited = True
    if limited:
        state.ff_limited += 1
    state.ff_u = u
    # the internal joint's measurable states now, through the measurement filters
    tj = p.K * (x0 - x2)
    if state.mf_steps:
        state.mf_omega += ctrl._alpha_v * (
            (x0 - state.mf_theta_prev) * ctrl._inv_dt - state.mf_omega
        )
        state.mf_tau_dot += ctrl._alpha_t * (
            (tj - state.mf_tau_prev) * ctrl._inv_dt - state.mf_tau_dot
        )
    else:
        state.mf_omega = omega_r
        state.mf_tau_dot = tau_dot
    state.mf_steps += 1
    state.mf_theta_prev = x0
    state.mf_tau_prev = tj
    _delayed(ctrl, state, x0, state.mf_omega, tj, state.mf_tau_dot)
    state.tau_ff = u
    # advance the internal joint over the sample: link friction beyond bl held at its start
    de = ctrl._fd * _exp(-x3 * x3 * ctrl._inv_vs2)
    w = -((ctrl._fc + de) * _tanh(x3 * ctrl._inv_eps) + (ctrl._bv - p.bl) * x3)
    x[0] = ad[0] * x0 + ad[1] * x1 + ad[2] * x2 + ad[3] * x3 + bu[0] * u + bw[0] * w
    x[1] = ad[4] * x0 + ad[5] * x1 + ad[6] * x2 + ad[7] * x3 + bu[1] * u + bw[1] * w
    x[2] = ad[8] * x0 + ad[9] * x1 + ad[10] * x2 + ad[11] * x3 + bu[2] * u + bw[2] * w
    x[3] = ad[12] * x0 + ad[13] * x1 + ad[14] * x2 + ad[15] * x3 + bu[3] * u + bw[3] * w
