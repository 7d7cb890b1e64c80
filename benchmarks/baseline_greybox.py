"""The bench's baseline: the grey-box refinement as it was before model selection.

A frozen copy of ``lbrtrack.identification.greybox`` before friction-model selection, the
spectral ripple search and bounded coordinates (every side Coulomb + Stribeck with fixed
velocities, the ripple period from a regression scan refined over +-4 %), kept so that
``bench_greybox.py`` measures its baseline in the same run. Not part of the package.

Time-domain grey-box refinement of the joint: Table I plus friction, ripple and delay.

The frequency-domain fit (:mod:`.fit`) finds the best *linear* approximation of the joint; with
Coulomb friction on either side of the spring and gearing ripple that is not the joint (the
linear ``bl`` absorbs the link's Coulomb friction, ``Jc``/``bc`` the motor's). This module
simulates the identified structure on the logged command and fits every parameter to the
measured outputs (output error).

Model (eq. 2, 3, 6 with the torque loop closed; ripple and motor friction act on the motor
behind the hidden torque loop and are referred to ``tau_d``, i.e. divided by ``1 + Kp``)::

    Jc w_m' = (tau_d - tau_J) + (bc/K) (tau_d - tau_J)' + tau_r(theta_m) - f_m(w_m)
    Jl w_l' = tau_J - bl w_l - f_l(w_l)
    tau_J   = K (theta_m - theta_l)
    f(w)    = (Fc + Fx exp(-(w/vs)^2)) tanh(w/eps)          (Coulomb Fc, Stribeck excess Fx)
    tau_r   = a sin(2 pi theta_m / P + phi)                  (:class:`~lbrtrack.model.RippleModel`)

measured ``theta_m[k] = theta_m(t_{k-d})`` and ``tau_J[k] = tau_J(t_{k-d}) + offset`` with the
FRF fit's whole-sample delay ``d``. The state ``(theta_m, p, theta_l, w_l)`` with the momentum
``p = Jc w_m - (bc/K)(tau_d - tau_J)`` advances by the exact zero-order-hold step of the linear
part with the nonlinear torques held over the sample (evaluated at its start; stable for the
friction slopes ``Fc/eps`` of a joint, see :data:`DEFAULT_SMOOTHING`).

A log recorded with a bias-velocity carrier (metadata ``bias_velocity``, see
:class:`.excitation.WeakPositionLoop`) keeps only the segments in which the motor's 0.25 s
average velocity keeps one sign above 0.3 of the carrier speed: the carrier's reversals, where
the friction changes sign, are left out. Drift of the free joint (a pole at the origin) is
avoided by fitting on *segments* (``segment`` s long, default 1 s) each started from the
measurement (positions from ``theta_m``, ``tau_J``; velocities from Savitzky-Golay
derivatives); the first ``burn`` s of each segment are not scored, and a straight line is
removed from each segment's ``theta_m`` residual (what a wrong initial velocity leaves in the
rigid-body mode). Logs recorded under the weak
position loop of :mod:`.excitation` need nothing else: the logged ``tau_d`` includes the loop's
torque. All segments and all finite-difference perturbations of the parameters are simulated
in one vectorised sweep (one numpy pass per sample over a ``(parameters+1) x segments`` batch).

Residuals are the two outputs, each divided by its robust scale, with a ``soft_l1`` loss
(``scipy.optimize.least_squares``, trust-region reflective with bounds). Intervals (95 %) come
from a segment-clustered sandwich covariance ``(J'J)^-1 (sum_s J_s' r_s r_s' J_s) (J'J)^-1``,
which holds when samples within a segment are correlated (they are) and segments are not.

The ripple period starts from a scan: the motor-side equation error of the start model (from
smoothed derivatives of the logs) is regressed on ``sin, cos(2 pi theta_m / P)`` over a grid of
spatial frequencies; after a first fit without ripple, a search over +-4 % of it regresses the
output residual on each candidate's simulated sin/cos sensitivities. An interior optimum of the
search seeds the final fit (period bounded to +-1.5 % of it); an optimum at the search's edge
means the linearisation did not resolve the period, and the scan's value seeds it (+-4 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from lbrtrack.errors import LogError
from lbrtrack.identification.fit import Estimate
from lbrtrack.model import JointParams
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.ripple import RippleModel
from lbrtrack.recording import Log

__all__ = [
    "DEFAULT_SMOOTHING",
    "GreyBoxFit",
    "GreyBoxOptions",
    "fit_greybox",
    "simulate_greybox",
]

#: Velocity over which the friction's sign is smoothed in the fitted model, rad/s.
DEFAULT_SMOOTHING = 0.005
_Z95 = 1.959963984540054
_ROBUST = 1.4826
#: Highest temporal ripple frequency the period scan's smoothed derivatives resolve, Hz.
_SCAN_BAND_HZ = 30.0

#: Names of the fit vector, in order.
NAMES: tuple[str, ...] = (
    "Jc",
    "bc",
    "Jl",
    "bl",
    "K",
    "motor_coulomb",
    "motor_stribeck",
    "link_coulomb",
    "link_stribeck",
    "ripple_amplitude",
    "ripple_phase",
    "ripple_period",
    "torque_offset",
)
_LOG = frozenset({"Jc", "bc", "Jl", "K"})


@dataclass(frozen=True)
class GreyBoxOptions:
    """Settings of the refinement (SI units).

    Attributes:
        segment: length of a simulated segment, s.
        burn: unscored start of each segment, s.
        motor_stribeck_velocity: ``vs`` of the motor-side Stribeck excess, rad/s (fixed).
        link_stribeck_velocity: ``vs`` of the link-side Stribeck excess, rad/s (fixed).
        smoothing: ``eps`` of the smoothed sign, rad/s.
        ripple: fit a ripple (else none).
        period_range: spatial periods scanned for the ripple's start, rad of motor position.
        stribeck: fit the Stribeck excesses (else zero).
        max_nfev: iteration limit of the optimiser.
        max_segments: segments used at most, spread evenly over the log (the fit's cost grows
            with them; 20 one-second segments recover the bench joints within their goals).
    """

    segment: float = 1.0
    burn: float = 0.03
    motor_stribeck_velocity: float = 0.01
    link_stribeck_velocity: float = 0.05
    smoothing: float = DEFAULT_SMOOTHING
    ripple: bool = True
    period_range: tuple[float, float] = (2.0 * math.pi / 1000.0, 2.0 * math.pi / 20.0)
    stribeck: bool = True
    max_nfev: int = 25
    max_segments: int = 20


@dataclass(frozen=True)
class GreyBoxFit:
    """The refined joint.

    Attributes:
        params: Table I parameters (``bl`` is the link's viscous slope, without its Coulomb part).
        motor_friction: motor-side friction referred to ``tau_d`` (``viscous`` 0: the linear
            motor side is ``bc``).
        link_friction: link-side friction with ``viscous = bl``.
        ripple: the fitted ripple (referred to ``tau_d``), or None.
        estimates: every fitted number with its 95 % interval.
        torque_offset: the torque sensor's constant offset, N m.
        delay: whole-sample measurement delay (from the FRF fit), samples.
        rms_start: RMS ``(theta_m rad, tau_J N m)`` residual of the start (linear) model.
        rms_final: the same for the refined model.
        nfev: model evaluations.
        segments: segments used.
    """

    params: JointParams
    motor_friction: LinkFriction
    link_friction: LinkFriction
    ripple: RippleModel | None
    estimates: dict[str, Estimate]
    torque_offset: float
    delay: int
    rms_start: tuple[float, float]
    rms_final: tuple[float, float]
    nfev: int
    segments: int
    success: bool = True
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def friction_dict(self) -> dict[str, Any]:
        """JSON ``friction``: motor and link Coulomb, viscous, Stribeck, with intervals."""
        e = self.estimates

        def side(curve: LinkFriction, prefix: str, viscous: str | None) -> dict[str, Any]:
            out = {
                "coulomb": e[f"{prefix}_coulomb"].as_dict(),
                "static": curve.static,
                "stribeck_excess": e[f"{prefix}_stribeck"].as_dict(),
                "stribeck_velocity": curve.stribeck_velocity,
                "smoothing": curve.smoothing,
            }
            out["viscous"] = (
                e[viscous].as_dict()
                if viscous
                else {"value": 0.0, "ci95": [0.0, 0.0], "fitted": False}
            )
            return out

        return {
            "motor": {**side(self.motor_friction, "motor", None), "referred_to": "tau_d"},
            "link": side(self.link_friction, "link", "bl"),
            "torque_offset": self.torque_offset,
        }

    def ripple_dict(self) -> dict[str, Any] | None:
        """JSON ``ripple``: amplitude (N m, referred to tau_d), period (motor rad), phase (rad)."""
        if self.ripple is None:
            return None
        e = self.estimates
        return {
            "amplitude": e["ripple_amplitude"].as_dict(),
            "period": e["ripple_period"].as_dict(),
            "phase": e["ripple_phase"].as_dict(),
        }

    def ripple_table(self) -> dict[str, Any] | None:
        """The ``[ripple]`` table with its 95 % half-widths."""
        if self.ripple is None:
            return None
        e = self.estimates
        half = {k: 0.5 * (e[k].high - e[k].low) for k in NAMES if k.startswith("ripple")}
        return {
            **self.ripple.as_dict(),
            "amplitude_interval": [half["ripple_amplitude"]],
            "phase_interval": [half["ripple_phase"]],
            "period_interval": half["ripple_period"],
        }


# ---------------------------------------------------------------------------- the model
def _discrete(values: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH ``Ad`` (4x4) and ``Bd`` (4x3: tau_d, motor torque, link torque) of one parameter set."""
    jc, bc, jl, bl, k = values[:5]
    c = bc / k
    a = np.array(
        [
            [-c * k / jc, 1.0 / jc, c * k / jc, 0.0],
            [-k, 0.0, k, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [k / jl, 0.0, -k / jl, -bl / jl],
        ]
    )
    b = np.array([[c / jc, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0 / jl]])
    m = np.zeros((7, 7))
    m[:4, :4] = a * dt
    m[:4, 4:] = b * dt
    phi = expm(m)
    return phi[:4, :4], phi[:4, 4:]


@dataclass(frozen=True)
class _Data:
    """Segment views of a log: commands, measurements, derivative estimates."""

    tau_d: np.ndarray  # (L, S) command applied at state sample j
    theta: np.ndarray  # (L, S) measured theta_m aligned to state sample j
    tau: np.ndarray  # (L, S) measured tau_J aligned
    dtheta0: np.ndarray  # (S,) d theta_m/dt at segment start, rad/s
    dtau0: np.ndarray  # (S,) d tau_J/dt at segment start, N m/s
    tau_prev: np.ndarray  # (S,) command before the segment start
    dt: float
    burn: int
    detrend: np.ndarray  # (L', 2) orthonormal line basis removed from the scored theta part

    @property
    def segments(self) -> int:
        return self.tau_d.shape[1]


def _segments(log: Log, delay: int, options: GreyBoxOptions) -> _Data:
    dt = log.dt
    n = len(log)
    length = max(round(options.segment / dt), 50)
    burn = min(round(options.burn / dt), length // 4)
    tau_d = np.asarray(log.tau_d, dtype=float)
    theta = np.asarray(log.theta_m, dtype=float)
    tau = np.asarray(log.tau_J, dtype=float)
    usable = n - delay - 1
    count = usable // length
    if count < 2:
        raise LogError(
            f"{log.source}: {n} samples are too few for the grey-box fit; need at least"
            f" {2 * length + delay + 1} ({2 * options.segment:g} s)"
        )
    dtheta = savgol_filter(theta, 9, 3, deriv=1, delta=dt)
    dtau = savgol_filter(tau, 9, 3, deriv=1, delta=dt)
    starts = 1 + np.arange(count) * length  # state samples j (need tau_d[j-1])
    bias = _metadata_float(log, "bias_velocity")
    if bias > 0.0:
        # a bias-velocity carrier: segments holding one of its reversals are left out
        width = max(1, round(0.25 / dt))
        slow = np.convolve(dtheta, np.ones(width) / width, mode="same")
        one_way = [
            bool(
                np.all(slow[s : s + length] > 0.3 * bias)
                or np.all(slow[s : s + length] < -0.3 * bias)
            )
            for s in starts + delay
        ]
        if sum(one_way) >= 2:
            starts = starts[np.array(one_way)]
    if len(starts) > options.max_segments:
        pick = np.round(np.linspace(0, len(starts) - 1, options.max_segments)).astype(int)
        starts = starts[np.unique(pick)]
    idx = starts[None, :] + np.arange(length)[:, None]
    t = np.arange(length - burn, dtype=float)
    basis = np.column_stack([np.ones_like(t), t / max(len(t), 1)])
    detrend, _ = np.linalg.qr(basis)
    return _Data(
        tau_d=tau_d[idx],
        theta=theta[idx + delay],
        tau=tau[idx + delay],
        dtheta0=dtheta[starts + delay],
        dtau0=dtau[starts + delay],
        tau_prev=tau_d[starts - 1],
        dt=dt,
        burn=burn,
        detrend=detrend,
    )


def _metadata_float(log: Log, key: str) -> float:
    try:
        return float(log.metadata.get(key, "0"))
    except ValueError:
        return 0.0


def _simulate(data: _Data, X: np.ndarray, options: GreyBoxOptions) -> tuple[np.ndarray, ...]:
    """Outputs ``(theta_m, tau_J)`` of shape (B, L, S) for B parameter vectors ``X`` (B, P)."""
    nb = X.shape[0]
    length, ns = data.tau_d.shape
    ad = np.empty((nb, 4, 4))
    bd = np.empty((nb, 4, 3))
    for i in range(nb):
        ad[i], bd[i] = _discrete(X[i], data.dt)

    adt = np.ascontiguousarray(np.transpose(ad, (0, 2, 1)))  # x_row @ Ad^T
    bdt = np.ascontiguousarray(np.transpose(bd, (0, 2, 1)))

    def col(v: np.ndarray) -> np.ndarray:
        return v[:, None]

    jc, bc, _, _, k = (col(X[:, i]) for i in range(5))
    cm = bc / k
    fcm, fxm, fcl, fxl = (col(X[:, i]) for i in range(5, 9))
    amp, phase, period = (col(X[:, i]) for i in range(9, 12))
    offset = col(X[:, 12])
    kr = 2.0 * math.pi / period
    ie = 1.0 / options.smoothing
    ivm = 1.0 / options.motor_stribeck_velocity
    ivl = 1.0 / options.link_stribeck_velocity
    # initial state (theta_m, p, theta_l, w_l) from the measurement, rows (B, S, 4)
    x = np.empty((nb, ns, 4))
    tj = data.tau[0][None, :] - offset
    x[:, :, 0] = data.theta[0][None, :]
    x[:, :, 2] = x[:, :, 0] - tj / k
    wm = np.broadcast_to(data.dtheta0[None, :], (nb, ns))
    x[:, :, 3] = wm - data.dtau0[None, :] / k
    x[:, :, 1] = jc * wm - cm * (data.tau_prev[None, :] - tj)
    out_t = np.empty((nb, length, ns))
    out_j = np.empty((nb, length, ns))
    u = np.empty((nb, ns, 3))
    tanh, exp, sin, matmul = np.tanh, np.exp, np.sin, np.matmul
    for j in range(length):
        tm = x[:, :, 0]
        tj = k * (tm - x[:, :, 2])
        wl = x[:, :, 3]
        out_t[:, j] = tm
        out_j[:, j] = tj
        cmd = data.tau_d[j]
        wm = (x[:, :, 1] + cm * (cmd - tj)) / jc
        u[:, :, 0] = cmd
        u[:, :, 1] = amp * sin(kr * tm + phase) - (fcm + fxm * exp(-((wm * ivm) ** 2))) * tanh(
            wm * ie
        )
        u[:, :, 2] = -(fcl + fxl * exp(-((wl * ivl) ** 2))) * tanh(wl * ie)
        x = matmul(x, adt) + matmul(u, bdt)
    return out_t, out_j + offset[:, :, None]


class _Problem:
    """Normalised, detrended residuals of a batch of parameter vectors; cached Jacobian."""

    def __init__(self, data: _Data, options: GreyBoxOptions, free: np.ndarray, x0: np.ndarray):
        self.data = data
        self.options = options
        self.free = free  # indices of fitted entries of the full vector
        self.full = x0.copy()
        self.scale = np.ones(2)
        self.nfev = 0
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def expand(self, z: np.ndarray) -> np.ndarray:
        x = self.full.copy()
        vals = z.copy()
        for i, idx in enumerate(self.free):
            if NAMES[idx] in _LOG:
                vals[i] = math.exp(z[i])
        x[self.free] = vals
        return x

    def raw_residuals(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, L', S) residuals of theta_m (detrended) and tau_J, unscaled."""
        self.nfev += X.shape[0]
        th, tj = _simulate(self.data, X, self.options)
        b = self.data.burn
        rt = self.data.theta[None, b:] - th[:, b:]
        q = self.data.detrend
        rt = rt - np.einsum("jc,bcs->bjs", q, np.einsum("jc,bjs->bcs", q, rt))
        rj = self.data.tau[None, b:] - tj[:, b:]
        return rt, rj

    def _stack(self, rt: np.ndarray, rj: np.ndarray) -> np.ndarray:
        """(B, m) residual vectors; per segment the theta part then the tau part."""
        r = np.concatenate([rt / self.scale[0], rj / self.scale[1]], axis=1)  # (B, 2L', S)
        r = np.transpose(r, (0, 2, 1)).reshape(r.shape[0], -1)
        return np.where(np.isfinite(r), r, 1e3)

    def _evaluate(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._cache is not None and np.array_equal(self._cache[0], z):
            return self._cache[1], self._cache[2]
        steps = np.maximum(np.abs(z), 1.0) * 1e-6
        for i, idx in enumerate(self.free):
            name = NAMES[idx]
            if name in _LOG:
                steps[i] = 1e-5
            elif name == "ripple_period":
                steps[i] = max(abs(z[i]), 1e-6) * 1e-6
            elif name == "ripple_phase":
                steps[i] = 1e-5
            else:
                steps[i] = 1e-4
        Z = np.repeat(z[None, :], len(z) + 1, axis=0)
        Z[1:] += np.diag(steps)
        X = np.stack([self.expand(zz) for zz in Z])
        rt, rj = self.raw_residuals(X)
        r = self._stack(rt, rj)
        jac = (r[1:] - r[0]) / steps[:, None]
        self._cache = (z.copy(), r[0], jac.T.copy())
        return r[0], self._cache[2]

    def fun(self, z: np.ndarray) -> np.ndarray:
        return self._evaluate(z)[0]

    def jac(self, z: np.ndarray) -> np.ndarray:
        return self._evaluate(z)[1]


# ---------------------------------------------------------------------------- ripple start
def _period_scan(
    log: Log, params: JointParams, delay: int, options: GreyBoxOptions
) -> tuple[float, float, float]:
    """``(period, amplitude, phase)`` of the strongest motor-position-periodic equation error.

    The start model's motor equation ``Jc w_m' + (bc/K)(tau_J - tau_d)' + tau_J - tau_d``
    (smoothed derivatives) is regressed on ``sin, cos(2 pi theta_m / P)`` for spatial
    frequencies ``1/P`` on a grid as fine as the motor's travel resolves.
    """
    dt = log.dt
    n = len(log) - delay
    theta = np.asarray(log.theta_m, dtype=float)[delay:]
    tau = np.asarray(log.tau_J, dtype=float)[delay:]
    cmd = np.asarray(log.tau_d, dtype=float)[:n]
    win = 15
    acc = savgol_filter(theta, win, 3, deriv=2, delta=dt)
    err_d = savgol_filter(tau - cmd, win, 3, deriv=1, delta=dt)
    smooth = savgol_filter(tau - cmd, win, 3)
    c = params.bc / params.K
    # the command is applied over [t_k, t_k+dt): its average effect sits half a sample later
    e = params.Jc * acc + c * err_d + smooth
    e -= np.mean(e)
    travel = float(np.ptp(theta))
    if travel <= 0.0:
        return options.period_range[1], 0.0, 0.0
    speed = np.abs(savgol_filter(theta, win, 3, deriv=1, delta=dt))
    lo, hi = 1.0 / options.period_range[1], 1.0 / options.period_range[0]
    step = 0.25 / travel
    nu = np.arange(lo, hi, step)
    stride = max(1, len(theta) // 20000)
    th = theta[::stride]
    ee = e[::stride]
    sp = speed[::stride]
    best = (0.0, lo, 0.0, 0.0)
    for chunk in np.array_split(nu, max(1, len(nu) // 100)):
        # only samples where the ripple's temporal frequency stays within the derivatives' band
        keep = sp[None, :] * chunk[:, None] < _SCAN_BAND_HZ
        weight = keep / np.maximum(keep.sum(axis=1, keepdims=True), 1)
        ph = 2.0 * math.pi * np.outer(chunk, th)
        s = np.sum(np.sin(ph) * weight * ee, axis=1)
        co = np.sum(np.cos(ph) * weight * ee, axis=1)
        power = (s * s + co * co) * keep.sum(axis=1)
        i = int(np.argmax(power))
        if power[i] > best[0]:
            best = (float(power[i]), float(chunk[i]), float(s[i]), float(co[i]))
    _, nu_best, s, co = best
    amp = 2.0 * math.hypot(s, co)
    return 1.0 / nu_best, amp, math.atan2(co, s)


# ---------------------------------------------------------------------------- the fit
def fit_greybox(
    log: Log,
    start: JointParams,
    delay: int = 0,
    options: GreyBoxOptions | None = None,
) -> GreyBoxFit:
    """Refine ``start`` (the FRF fit) on a free-space ``log`` (module docstring).

    Parameters
    ----------
    log : Log
        A free-space excitation log (chirp, optionally with a bias-velocity carrier).
    start : JointParams
        The frequency-domain fit; its ``bl`` starts the link's viscous slope.
    delay : int
        Whole-sample measurement delay (the FRF fit's).
    options : GreyBoxOptions, optional

    Returns
    -------
    GreyBoxFit
    """
    options = options or GreyBoxOptions()
    data = _segments(log, delay, options)
    x0 = np.zeros(len(NAMES))
    x0[:5] = [start.Jc, start.bc, start.Jl, start.bl, start.K]
    x0[5:9] = 0.0
    x0[11] = options.period_range[1]
    x0[12] = float(np.median(np.asarray(log.tau_J) - _linear_tau(log, start, delay)))
    period = options.period_range[1]
    if options.ripple:
        scan = _period_scan(log, start, delay, options)
        period = scan[0]
        x0[11] = period
    lin = _Problem(data, options, np.array([NAMES.index("torque_offset")]), x0)
    rt, rj = lin.raw_residuals(x0[None, :])
    rms_linear = (float(np.sqrt(np.mean(rt**2))), float(np.sqrt(np.mean(rj**2))))
    base_names = [*NAMES[:5], "motor_coulomb", "link_coulomb"]
    if options.stribeck:
        base_names += ["motor_stribeck", "link_stribeck"]
    base_names.append("torque_offset")
    problem, sol = _solve(data, options, base_names, x0, None, passes=1, max_nfev=10)
    x0 = problem.expand(sol.x)
    free_names = list(base_names)
    bounds: dict[str, tuple[float, float]] = {}
    if options.ripple:
        found = _period_search(problem, x0, period)
        if found is not None:
            period, amp, phase = found
            bounds["ripple_period"] = (0.985 * period, 1.015 * period)
        else:  # no interior optimum: start from the scan, wider bounds
            period, amp, phase = scan
            bounds["ripple_period"] = (0.96 * period, 1.04 * period)
        x0[9:12] = [amp, phase, period]
        free_names += ["ripple_amplitude", "ripple_phase", "ripple_period"]
    problem, sol = _solve(data, options, free_names, x0, bounds, passes=2)
    rt, rj = problem.raw_residuals(problem.expand(sol.x)[None, :])
    rms_start = rms_linear
    assert sol is not None
    x = problem.expand(sol.x)
    rms_final = (float(np.sqrt(np.mean(rt**2))), float(np.sqrt(np.mean(rj**2))))
    sigma = _sandwich_sigma(problem, sol.x)
    estimates = _estimates(problem, sol.x, x, sigma)
    ph = estimates["ripple_phase"]
    turn = 2.0 * math.pi * math.floor((ph.value + math.pi) / (2.0 * math.pi))
    estimates["ripple_phase"] = Estimate(ph.value - turn, ph.low - turn, ph.high - turn, ph.fitted)
    params = replace(start, Jc=x[0], bc=x[1], Jl=x[2], bl=x[3], K=x[4], name="identified")
    motor = LinkFriction(
        coulomb=x[5],
        static=x[5] + x[6],
        stribeck_velocity=options.motor_stribeck_velocity,
        viscous=0.0,
        smoothing=options.smoothing,
    )
    link = LinkFriction(
        coulomb=x[7],
        static=x[7] + x[8],
        stribeck_velocity=options.link_stribeck_velocity,
        viscous=x[3],
        smoothing=options.smoothing,
    )
    ripple = None
    if options.ripple:
        ripple = RippleModel.single(float(x[9]), float(x[11]), estimates["ripple_phase"].value)
    return GreyBoxFit(
        params=params,
        motor_friction=motor,
        link_friction=link,
        ripple=ripple,
        estimates=estimates,
        torque_offset=float(x[12]),
        delay=delay,
        rms_start=rms_start,
        rms_final=rms_final,
        nfev=problem.nfev,
        segments=data.segments,
        success=bool(sol.status > 0),
        message=str(sol.message),
    )


def _solve(
    data: _Data,
    options: GreyBoxOptions,
    names: list[str],
    x0: np.ndarray,
    bounds: dict[str, tuple[float, float]] | None,
    passes: int,
    max_nfev: int | None = None,
):
    """Robust least squares over ``names`` from ``x0``; each pass re-scales the residuals."""
    free = np.array([NAMES.index(nm) for nm in names])
    problem = _Problem(data, options, free, x0)
    z = np.array([math.log(x0[i]) if NAMES[i] in _LOG else x0[i] for i in free])
    lower = np.full(len(free), -np.inf)
    upper = np.full(len(free), np.inf)
    for i, idx in enumerate(free):
        name = NAMES[idx]
        if name == "bl" or name.endswith(("coulomb", "stribeck")) or name == "ripple_amplitude":
            lower[i] = 0.0
        if bounds and name in bounds:
            lower[i], upper[i] = bounds[name]
    z = np.clip(z, lower, upper)
    sol = None
    for _ in range(passes + 1):
        rt, rj = problem.raw_residuals(problem.expand(z)[None, :])
        problem.scale = np.array(
            [max(_ROBUST * float(np.median(np.abs(r))), 1e-12) for r in (rt[0], rj[0])]
        )
        problem._cache = None
        if sol is not None and _ == passes:
            break
        sol = least_squares(
            problem.fun,
            z,
            jac=problem.jac,
            bounds=(lower, upper),
            method="trf",
            loss="soft_l1",
            f_scale=1.0,
            x_scale="jac",
            max_nfev=max_nfev or options.max_nfev,
            ftol=1e-6,
            xtol=1e-6,
        )
        z = sol.x
    problem._cache = None
    return problem, sol


def _period_search(
    problem: _Problem, x: np.ndarray, center: float, span: float = 0.04, count: int = 41
) -> tuple[float, float, float] | None:
    """``(period, amplitude, phase)`` of the ripple that best explains the output residual.

    None when the best candidate lies at the edge of the searched range (no interior
    optimum: the linearised sensitivities do not resolve the period; the scan's start is used).

    For each candidate period around ``center`` the outputs' sensitivities to a unit
    ``sin`` and ``cos`` ripple are simulated (one batch) and the residual of ``x`` (no ripple)
    is regressed on them; the ripple enters nearly linearly, so this is the output-error cost
    minimised over amplitude and phase at that period.
    """
    periods = center * np.linspace(1.0 - span, 1.0 + span, count)
    base = x.copy()
    base[9] = 0.0
    rows = [base]
    for period in periods:
        for phase in (0.0, 0.5 * math.pi):
            row = base.copy()
            row[9:12] = [1.0, phase, period]
            rows.append(row)
    rt, rj = problem.raw_residuals(np.stack(rows))
    r = problem._stack(rt, rj)
    r0 = r[0]
    best = (-math.inf, center, 0.0, 0.0, 0)
    for i, period in enumerate(periods):
        sens = (r0[None, :] - r[1 + 2 * i : 3 + 2 * i]).T  # d sim / d(A, B)
        coef, *_ = np.linalg.lstsq(sens, r0, rcond=None)
        gain = float(r0 @ r0 - np.sum((r0 - sens @ coef) ** 2))
        if gain > best[0]:
            best = (gain, float(period), float(coef[0]), float(coef[1]), i)
    _, period, a, b, i = best
    if i < 2 or i > count - 3:
        return None
    return period, math.hypot(a, b), math.atan2(b, a)


def _linear_tau(log: Log, params: JointParams, delay: int) -> np.ndarray:
    """A rough linear tau_J prediction (for the offset start): the rigid-body share of tau_d."""
    share = params.Jl / (params.Jc + params.Jl)
    return share * np.asarray(log.tau_d, dtype=float)


def _sandwich_sigma(problem: _Problem, z: np.ndarray) -> np.ndarray:
    """Standard deviations of ``z`` from the segment-clustered sandwich covariance."""
    problem._cache = None
    r = problem.fun(z)
    jac = problem.jac(z)
    ns = problem.data.segments
    m_seg = len(r) // ns
    bread = jac.T @ jac
    meat = np.zeros_like(bread)
    for s in range(ns):
        sl = slice(s * m_seg, (s + 1) * m_seg)
        g = jac[sl].T @ r[sl]
        meat += np.outer(g, g)
    try:
        inv = np.linalg.pinv(bread)
    except np.linalg.LinAlgError:
        return np.full(len(z), np.inf)
    cov = inv @ meat @ inv * ns / max(ns - 1, 1)
    return np.sqrt(np.maximum(np.diag(cov), 0.0))


def _estimates(
    problem: _Problem, z: np.ndarray, x: np.ndarray, sigma: np.ndarray
) -> dict[str, Estimate]:
    out: dict[str, Estimate] = {}
    free = list(problem.free)
    for idx, name in enumerate(NAMES):
        value = float(x[idx])
        if idx not in free:
            out[name] = Estimate(value, value, value, fitted=False)
            continue
        sd = float(sigma[free.index(idx)])
        if name in _LOG:
            sd = min(sd, 50.0)
            out[name] = Estimate(value, value * math.exp(-_Z95 * sd), value * math.exp(_Z95 * sd))
        else:
            lo = value - _Z95 * sd
            if name in ("bl", "ripple_amplitude") or name.endswith(("coulomb", "stribeck")):
                lo = max(lo, 0.0)
            out[name] = Estimate(value, lo, value + _Z95 * sd)
    return out


def vector(fit: GreyBoxFit) -> np.ndarray:
    """The full parameter vector (:data:`NAMES` order) of a fit."""
    return np.array([fit.estimates[n].value for n in NAMES])


def linear_vector(params: JointParams, torque_offset: float) -> np.ndarray:
    """The parameter vector of the linear joint ``params`` (no friction, no ripple)."""
    x = np.zeros(len(NAMES))
    x[:5] = [params.Jc, params.bc, params.Jl, params.bl, params.K]
    x[11] = 1.0
    x[12] = torque_offset
    return x


def segment_responses(
    log: Log, models: list[np.ndarray], delay: int, options: GreyBoxOptions | None = None
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Frequency responses ``tau_d -> (theta_m, tau_J)`` of the log and of simulated models.

    Every segment of the fit (measured, and each model's simulation from the same start) is
    Hann-windowed (``theta_m`` detrended first) and ``H = sum Y X* / sum |X|^2`` over the
    segments, so the measured and simulated estimates share every bias. Returns
    ``(f_hz, [H_theta, H_tau] measured with coherence, [per model (2, n) H])``: the first
    array is ``(3, n)``: ``H_theta``, ``H_tau``, and the smaller of the two coherences.
    """
    options = options or GreyBoxOptions()
    data = _segments(log, delay, options)
    th, tj = _simulate(data, np.stack(models), options)
    length = data.tau_d.shape[0]
    window = np.hanning(length)[:, None]
    t = np.arange(length, dtype=float)
    basis = np.column_stack([np.ones_like(t), t / length])
    q, _ = np.linalg.qr(basis)

    def spec(x: np.ndarray, detrend: bool) -> np.ndarray:
        x = x - q @ (q.T @ x) if detrend else x - np.mean(x, axis=0)
        return np.fft.rfft(x * window, axis=0)

    u = spec(data.tau_d, False)
    puu = np.sum(np.abs(u) ** 2, axis=1)
    f = np.fft.rfftfreq(length, data.dt)

    def response(theta: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        yt, yj = spec(theta, True), spec(tau, False)
        ht = np.sum(yt * np.conj(u), axis=1) / puu
        hj = np.sum(yj * np.conj(u), axis=1) / puu
        ct = np.abs(np.sum(yt * np.conj(u), axis=1)) ** 2 / (puu * np.sum(np.abs(yt) ** 2, 1))
        cj = np.abs(np.sum(yj * np.conj(u), axis=1)) ** 2 / (puu * np.sum(np.abs(yj) ** 2, 1))
        return ht, hj, np.minimum(ct, cj)

    ht, hj, coh = response(data.theta, data.tau)
    sims = []
    for i in range(len(models)):
        a, b, _ = response(th[i], tj[i])
        sims.append(np.stack([a, b]))
    return f, np.stack([ht, hj, coh]), sims


def simulate_greybox(fit: GreyBoxFit, log: Log, options: GreyBoxOptions | None = None):
    """The refined model's ``(theta_m, tau_J)`` on ``log``'s segments, shape (L, S) each."""
    options = options or GreyBoxOptions()
    data = _segments(log, fit.delay, options)
    e = fit.estimates
    x = np.array([e[n].value for n in NAMES])
    th, tj = _simulate(data, x[None, :], options)
    return th[0], tj[0], data
