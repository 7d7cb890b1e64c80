"""Time-domain grey-box refinement of the joint: Table I plus friction, ripple and delay.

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
    f(w)    = (Fc + Fx exp(-|w/vs|^p)) tanh(w/eps)          (Coulomb Fc, Stribeck excess Fx)
    tau_r   = a sin(2 pi theta_m / P + phi)                  (:class:`~lbrtrack.model.RippleModel`)

with ``p = 2`` (Gaussian) on the link and ``p`` = :data:`MOTOR_STRIBECK_EXPONENT` (8, a plateau
ending at ``vs``: the drive's stuck band below its compensation's deadzone) on the motor;
measured ``theta_m[k] = theta_m(t_{k-d})`` and ``tau_J[k] = tau_J(t_{k-d}) + offset`` with the
FRF fit's whole-sample delay ``d``. The state ``(theta_m, p, theta_l, w_l)`` with the momentum
``p = Jc w_m - (bc/K)(tau_d - tau_J)`` advances by the exact zero-order-hold step of the linear
part with the nonlinear torques held over the sample (evaluated at its start). The sign's
smoothing ``eps`` is as sharp as one sample allows: ``dt (Fc + Fx) / J`` of the side's inertia
(a velocity below it is stopped within a sample, as sticking does), between 2e-4 rad/s and
``options.smoothing``.

**Which friction terms** (:mod:`.selection`): each side is viscous only, + Coulomb, or +
Coulomb + Stribeck with ``vs`` fitted (3e-3..0.5 rad/s). The log's one-second segments are
split: the even ones train, the odd ones are held back. The middle candidate (Coulomb on both
sides) is fitted, then every candidate that changes one side (viscous, Stribeck) and the
middle one itself continue from it with the same budget on up to ``selection_segments`` training
segments; each is scored on the held-back segments by BIC with the residuals' effective sample
count; a candidate whose added term its own fit does not support (95 % interval reaching zero, a
Stribeck velocity on its bound) is ranked after the supported ones. The best model of each side
is combined (and fitted when new), and the winner is refitted on every training segment. The
chosen models, every candidate's score and the runner-up's margin go into the result.

**The ripple** (:func:`.ripple.ripple_period_candidates`): the motor equation's residual of a
first fit without ripple (Coulomb on both sides) is resampled uniformly in ``theta_m`` and its
periodogram taken over the whole plausible range of spatial periods (``period_range``, the
upper end capped at half the motor's travel); the strongest peaks (prewhitened one after the
other, so that aliases do not return) are refined by nonlinear least squares with 95 %
intervals. Peaks at least half as strong as the strongest compete on the output: the one whose
simulated sin/cos sensitivities explain most of the output residual seeds the fit, its period
bounded to +-4 of its spectral standard deviations (1.5-5 %).

**Bounded coordinates**: ``Jc, bc, Jl, bl, K`` and the Stribeck velocities are explored in log
coordinates (``Jc, bc, Jl, K`` within a factor :data:`START_RATIO` of the FRF fit and inside
``PLAUSIBLE_RANGES``), levels in N m between 0 and the log's largest torque. A start outside
physics (a log whose content is not a joint's response, e.g. ``theta_m = tau_d / 1000``), a
diverging fit or one that ends on a bound of ``Jc, bc, Jl, K`` raises :class:`FitError`
(``lbrtrack identify``: exit 1, one line).

A log recorded with a bias-velocity carrier (metadata ``bias_velocity``, see
:class:`.excitation.WeakPositionLoop`) keeps only the segments in which the motor's 0.25 s
average velocity keeps one sign above 0.3 of the carrier speed: the carrier's reversals, where
the friction changes sign, are left out. Drift of the free joint (a pole at the origin) is
avoided by fitting on *segments* (``segment`` s long, default 1 s) each started from the
measurement (positions from ``theta_m``, ``tau_J``; velocities from Savitzky-Golay
derivatives); the first ``burn`` s of each segment are not scored, and a straight line is
removed from each segment's ``theta_m`` residual (what a wrong initial velocity leaves in the
rigid-body mode). Logs recorded under the weak position loop of :mod:`.excitation` need
nothing else: the logged ``tau_d`` includes the loop's torque. All segments and all
finite-difference perturbations of the parameters are simulated in one vectorised sweep (one
numpy pass per sample over a ``(parameters+1) x segments`` batch).

Residuals are the two outputs, each divided by its robust scale, with a ``soft_l1`` loss
(``scipy.optimize.least_squares``, trust-region reflective with bounds). Intervals (95 %) come
from a segment-clustered sandwich covariance ``(J'J)^-1 (sum_s J_s' r_s r_s' J_s) (J'J)^-1``,
which holds when samples within a segment are correlated (they are) and segments are not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from lbrtrack.errors import FitError, LbrtrackError, LogError, ParameterError
from lbrtrack.identification.fit import Estimate
from lbrtrack.identification.ripple import PeriodCandidate, ripple_period_candidates
from lbrtrack.identification.selection import (
    CandidateScore,
    FrictionModel,
    ModelSelection,
    autocorrelation_time,
    information_criterion,
)
from lbrtrack.model import JointParams
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.params import PLAUSIBLE_RANGES
from lbrtrack.model.ripple import RippleModel
from lbrtrack.recording import Log

__all__ = [
    "DEFAULT_SMOOTHING",
    "FitError",
    "FrictionModel",
    "GreyBoxFit",
    "GreyBoxOptions",
    "check_plausible_fit",
    "fit_greybox",
    "simulate_greybox",
]

#: Velocity over which the friction's sign is smoothed in the fitted model, rad/s.
DEFAULT_SMOOTHING = 0.005
_Z95 = 1.959963984540054
_ROBUST = 1.4826
#: Sharpest sign smoothing of the fitted model, rad/s (see :func:`_simulate`).
_MIN_SMOOTHING = 2e-4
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
    "motor_stribeck_velocity",
    "link_coulomb",
    "link_stribeck",
    "link_stribeck_velocity",
    "ripple_amplitude",
    "ripple_phase",
    "ripple_period",
    "torque_offset",
)
_I = {name: i for i, name in enumerate(NAMES)}
#: Entries explored in log coordinates (positive; their bounds are ratios).
_LOG = frozenset({"Jc", "bc", "Jl", "bl", "K", "motor_stribeck_velocity", "link_stribeck_velocity"})
#: How far the refinement may move ``Jc, bc, Jl, K`` from the frequency-domain fit (ratio); a
#: fit that ends on this bound did not succeed (:class:`FitError`).
START_RATIO = 20.0
#: Shape exponent ``p`` of the motor side's excess ``Fx exp(-|w/vs|^p)``: a plateau up to
#: ``vs`` that ends within +-20 % of it (``exp(-0.8^8) = 0.85``, ``exp(-1.2^8) = 0.014``). The
#: drive's friction at rest is the break-away torque *plus* the Coulomb level its internal
#: compensation stops cancelling below its deadzone velocity (:class:`lbrtrack.simulation.
#: MotorFriction`, eq. 4): a band of stuck or nearly stuck motor with a sharp edge, not the
#: Gaussian decay of a lubricated contact. A Gaussian there leaves a residual at every reversal
#: that the link's Stribeck term absorbs (the far-ripple bench joint's link: an excess of 0.55
#: N m that its joint does not have). The link keeps the Gaussian (``p = 2``).
MOTOR_STRIBECK_EXPONENT = 8.0
#: Bounds of a fitted Stribeck velocity, rad/s.
STRIBECK_VELOCITY_RANGE = (3e-3, 0.5)
_BASE = ("Jc", "bc", "Jl", "bl", "K", "torque_offset")
_RIPPLE = ("ripple_amplitude", "ripple_phase", "ripple_period")


@dataclass(frozen=True)
class GreyBoxOptions:
    """Settings of the refinement (SI units).

    Attributes:
        segment: length of a simulated segment, s.
        burn: unscored start of each segment, s.
        motor_stribeck_velocity: start of the motor-side Stribeck velocity ``vs``, rad/s (fitted).
        link_stribeck_velocity: start of the link-side ``vs``, rad/s (fitted).
        motor_stribeck_exponent: ``p`` of the motor side's excess ``Fx exp(-|w/vs|^p)``
            (:data:`MOTOR_STRIBECK_EXPONENT`: the drive's stuck band; 2 is the Gaussian).
        smoothing: ``eps`` of the smoothed sign, rad/s.
        ripple: fit a ripple (else none).
        period_range: spatial periods searched for the ripple, rad of motor position (the
            upper end is capped at half the log's motor travel).
        stribeck: let the Stribeck model compete (else the candidates stop at Coulomb).
        select: choose each side's friction model on held-back segments (else ``motor_model``
            and ``link_model`` are fitted as given).
        motor_model, link_model: the models fitted when ``select`` is False (or the log has
            too few segments to hold any back).
        ripple_candidates: spectral peaks tried as the ripple's period at most.
        selection_segments: training segments the candidates are fitted on (the chosen one
            is then refitted on all of them).
        max_nfev: iteration limit of the optimiser.
        max_segments: segments used at most, spread evenly over the log (the fit's cost grows
            with them; 20 one-second segments recover the bench joints within their goals).
    """

    segment: float = 1.0
    burn: float = 0.03
    motor_stribeck_velocity: float = 0.01
    link_stribeck_velocity: float = 0.05
    motor_stribeck_exponent: float = MOTOR_STRIBECK_EXPONENT
    smoothing: float = DEFAULT_SMOOTHING
    ripple: bool = True
    period_range: tuple[float, float] = (2.0 * math.pi / 1000.0, 2.0 * math.pi / 20.0)
    stribeck: bool = True
    select: bool = True
    motor_model: FrictionModel = FrictionModel.COULOMB
    link_model: FrictionModel = FrictionModel.COULOMB
    ripple_candidates: int = 3
    selection_segments: int = 10
    max_nfev: int = 25
    max_segments: int = 20

    def __post_init__(self) -> None:
        p = self.motor_stribeck_exponent
        if isinstance(p, bool) or not isinstance(p, int | float) or not 1.0 <= p <= 32.0:
            raise ParameterError(
                f"GreyBoxOptions: motor_stribeck_exponent must be a number in 1..32"
                f" (2: Gaussian, 8: plateau), got {p!r}"
            )
        object.__setattr__(self, "motor_stribeck_exponent", float(p))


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
        segments: segments fitted (training).
        selection: the friction models chosen on held-back segments with every candidate's
            score, or None (``select`` off or too short a log: the options' models).
        ripple_candidates: the periods the residual's spectrum offered (best first).
        motor_stribeck_exponent: ``p`` of the motor's excess ``Fx exp(-|w/vs|^p)``
            (``motor_friction`` is a :class:`LinkFriction`, whose form is the Gaussian ``p = 2``:
            its ``static`` and ``stribeck_velocity`` are the plateau's height and edge).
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
    motor_model: FrictionModel = FrictionModel.STRIBECK
    link_model: FrictionModel = FrictionModel.STRIBECK
    selection: ModelSelection | None = None
    ripple_candidates: tuple[PeriodCandidate, ...] = ()
    motor_stribeck_exponent: float = MOTOR_STRIBECK_EXPONENT

    def selection_dict(self) -> dict[str, Any]:
        """JSON ``model_selection``: the chosen models, the criterion, the runner-up's score."""
        if self.selection is not None:
            return self.selection.as_dict()
        return {
            "criterion": None,
            "motor": self.motor_model.value,
            "link": self.link_model.value,
            "runner_up": None,
            "candidates": [],
        }

    def friction_dict(self) -> dict[str, Any]:
        """JSON ``friction``: motor and link Coulomb, viscous, Stribeck, with intervals."""
        e = self.estimates

        def side(curve: LinkFriction, prefix: str, viscous: str | None) -> dict[str, Any]:
            model = self.motor_model if prefix == "motor" else self.link_model
            out = {
                "model": model.value,
                "coulomb": e[f"{prefix}_coulomb"].as_dict(),
                "static": curve.static,
                "stribeck_excess": e[f"{prefix}_stribeck"].as_dict(),
                "stribeck_velocity": curve.stribeck_velocity,
                "stribeck_velocity_fit": e[f"{prefix}_stribeck_velocity"].as_dict(),
                "stribeck_exponent": self.motor_stribeck_exponent if prefix == "motor" else 2.0,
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
            "candidates": [c.as_dict() for c in self.ripple_candidates],
        }

    def ripple_table(self) -> dict[str, Any] | None:
        """The ``[ripple]`` table with its 95 % half-widths."""
        if self.ripple is None:
            return None
        e = self.estimates
        half = {k: 0.5 * (e[k].high - e[k].low) for k in _RIPPLE}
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


@lru_cache(maxsize=4096)
def _discrete_cached(linear: tuple[float, ...], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_discrete` of ``(Jc, bc, Jl, bl, K)``, remembered (read-only arrays)."""
    ad, bd = _discrete(np.asarray(linear), dt)
    ad.setflags(write=False)
    bd.setflags(write=False)
    return ad, bd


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

    def subset(self, count: int) -> _Data:
        """At most ``count`` of the segments, spread evenly."""
        if self.segments <= count:
            return self
        pick = np.unique(np.round(np.linspace(0, self.segments - 1, count)).astype(int))
        return replace(
            self,
            tau_d=self.tau_d[:, pick],
            theta=self.theta[:, pick],
            tau=self.tau[:, pick],
            dtheta0=self.dtheta0[pick],
            dtau0=self.dtau0[pick],
            tau_prev=self.tau_prev[pick],
        )


def _segments(log: Log, delay: int, options: GreyBoxOptions, part: str = "train") -> _Data:
    """The log's one-second segments: ``part`` ``"train"`` (the even ones when there are at
    least four, else all), ``"held"`` (the odd ones, held back for the model selection), or
    ``"all"``; at most ``options.max_segments``, spread evenly."""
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
    if part != "all" and len(starts) >= 4:
        starts = starts[0::2] if part == "train" else starts[1::2]
    elif part == "held":
        raise LogError(f"{log.source}: too few segments to hold any back")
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


def _shape(square: np.ndarray, exponent: float) -> np.ndarray:
    """``|w/vs|^p`` from ``square = (w/vs)^2`` (squarings for ``p`` 2, 4, 8)."""
    if exponent == 2.0:
        return square
    if exponent == 4.0:
        return square * square
    if exponent == 8.0:
        q = square * square
        return q * q
    return square ** (0.5 * exponent)


def _simulate(data: _Data, X: np.ndarray, options: GreyBoxOptions) -> tuple[np.ndarray, ...]:
    """Outputs ``(theta_m, tau_J)`` of shape (B, L, S) for B parameter vectors ``X`` (B, P)."""
    nb = X.shape[0]
    length, ns = data.tau_d.shape
    ad = np.empty((nb, 4, 4))
    bd = np.empty((nb, 4, 3))
    # one ZOH step per distinct linear part (of a Jacobian's batch only the perturbations of
    # Jc, bc, Jl, bl, K have their own), remembered across calls
    for i in range(nb):
        ad[i], bd[i] = _discrete_cached(tuple(float(v) for v in X[i, :5]), data.dt)

    adt = np.ascontiguousarray(np.transpose(ad, (0, 2, 1)))  # x_row @ Ad^T
    bdt = np.ascontiguousarray(np.transpose(bd, (0, 2, 1)))

    def col(v: np.ndarray) -> np.ndarray:
        return v[:, None]

    jc, bc, _, _, k = (col(X[:, i]) for i in range(5))
    cm = bc / k
    fcm, fxm, fcl, fxl = (
        col(X[:, _I[n]])
        for n in ("motor_coulomb", "motor_stribeck", "link_coulomb", "link_stribeck")
    )
    amp, phase, period = (col(X[:, _I[n]]) for n in _RIPPLE)
    offset = col(X[:, _I["torque_offset"]])
    kr = 2.0 * math.pi / period
    # the sign's smoothing: as sharp as one sample allows (a velocity below eps is stopped
    # within a sample, as sticking does), never wider than options.smoothing
    dt, top = data.dt, options.smoothing
    iem = 1.0 / np.clip(dt * (fcm + fxm) / jc, _MIN_SMOOTHING, top)
    iel = 1.0 / np.clip(dt * (fcl + fxl) / col(X[:, 2]), _MIN_SMOOTHING, top)
    ivm = 1.0 / np.maximum(col(X[:, _I["motor_stribeck_velocity"]]), 1e-9)
    ivl = 1.0 / np.maximum(col(X[:, _I["link_stribeck_velocity"]]), 1e-9)
    pm = options.motor_stribeck_exponent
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
    # terms zero in every row of the batch are left out (the same numbers, fewer passes): a
    # candidate without a side's Stribeck excess, a side without friction, a fit without ripple
    ripple = bool(np.any(amp != 0.0))
    motor_on, motor_x = bool(np.any((fcm + fxm) != 0.0)), bool(np.any(fxm != 0.0))
    link_on, link_x = bool(np.any((fcl + fxl) != 0.0)), bool(np.any(fxl != 0.0))
    u[:, :, 1:] = 0.0
    for j in range(length):
        tm = x[:, :, 0]
        tj = k * (tm - x[:, :, 2])
        wl = x[:, :, 3]
        out_t[:, j] = tm
        out_j[:, j] = tj
        cmd = data.tau_d[j]
        u[:, :, 0] = cmd
        if motor_on:
            wm = (x[:, :, 1] + cm * (cmd - tj)) / jc
            level = fcm + fxm * exp(-_shape((wm * ivm) ** 2, pm)) if motor_x else fcm
            friction = level * tanh(wm * iem)
            u[:, :, 1] = amp * sin(kr * tm + phase) - friction if ripple else -friction
        elif ripple:
            u[:, :, 1] = amp * sin(kr * tm + phase)
        if link_on:
            level = fcl + fxl * exp(-((wl * ivl) ** 2)) if link_x else fcl
            u[:, :, 2] = -level * tanh(wl * iel)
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
        """The full parameter vector of the fit coordinates ``z`` (log ones exponentiated;
        ``z`` is bounded, so they stay finite)."""
        x = self.full.copy()
        islog = np.array([NAMES[idx] in _LOG for idx in self.free])
        with np.errstate(over="ignore"):
            x[self.free] = np.where(islog, np.exp(np.where(islog, z, 0.0)), z)
        return x

    def raw_residuals(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, L', S) residuals of theta_m (detrended) and tau_J, unscaled."""
        self.nfev += X.shape[0]
        with np.errstate(all="ignore"):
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
def _motor_residual(
    log: Log, x: np.ndarray, delay: int, exponent: float = 2.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(theta_m, residual, speed)``: the motor equation's error of the model ``x`` on the log.

    ``Jc w_m' - (tau_d - tau_J) - (bc/K)(tau_d - tau_J)' + f_m(w_m)`` from smoothed
    (Savitzky-Golay, 15 samples) derivatives of the measurement: what the model's ripple
    ``tau_r(theta_m)`` has to explain (N m, referred to ``tau_d``).
    """
    dt = log.dt
    n = len(log) - delay
    theta = np.asarray(log.theta_m, dtype=float)[delay:]
    tau = np.asarray(log.tau_J, dtype=float)[delay:] - x[_I["torque_offset"]]
    cmd = np.asarray(log.tau_d, dtype=float)[:n]
    win = 15
    acc = savgol_filter(theta, win, 3, deriv=2, delta=dt)
    speed = savgol_filter(theta, win, 3, deriv=1, delta=dt)
    err_d = savgol_filter(tau - cmd, win, 3, deriv=1, delta=dt)
    smooth = savgol_filter(tau - cmd, win, 3)
    vs = max(x[_I["motor_stribeck_velocity"]], 1e-9)
    shape = _shape((speed / vs) ** 2, exponent)
    friction = (x[_I["motor_coulomb"]] + x[_I["motor_stribeck"]] * np.exp(-shape)) * np.tanh(
        speed / DEFAULT_SMOOTHING
    )
    e = x[0] * acc + (x[1] / x[4]) * err_d + smooth + friction
    return theta, e - np.mean(e), speed


def _ripple_seed(
    problem: _Problem, x: np.ndarray, candidates: tuple[PeriodCandidate, ...]
) -> tuple[float, float, float, PeriodCandidate] | None:
    """``(period, amplitude, phase, candidate)`` of the candidate that best explains the output
    residual of ``x`` (no ripple), or None when none explains any of it.

    For each candidate period the outputs' sensitivities to a unit ``sin`` and ``cos`` ripple
    are simulated (one batch) and the residual is regressed on them: the ripple enters nearly
    linearly, so this is the output-error cost minimised over amplitude and phase there.
    """
    base = x.copy()
    base[_I["ripple_amplitude"]] = 0.0
    rows = [base]
    for cand in candidates:
        for phase in (0.0, 0.5 * math.pi):
            row = base.copy()
            row[[_I[n] for n in _RIPPLE]] = [1.0, phase, cand.period]
            rows.append(row)
    r = problem._stack(*problem.raw_residuals(np.stack(rows)))
    r0 = r[0]
    best = None
    for i, cand in enumerate(candidates):
        sens = (r0[None, :] - r[1 + 2 * i : 3 + 2 * i]).T  # d sim / d(A, B)
        coef, *_ = np.linalg.lstsq(sens, r0, rcond=None)
        gain = float(r0 @ r0 - np.sum((r0 - sens @ coef) ** 2))
        if gain > 0.0 and (best is None or gain > best[0]):
            best = (
                gain,
                cand.period,
                math.hypot(coef[0], coef[1]),
                math.atan2(coef[1], coef[0]),
                cand,
            )
    if best is None:
        return None
    return best[1], best[2], best[3], best[4]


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

    Raises
    ------
    LogError
        The log is too short.
    FitError
        The fit cannot succeed on this log: the start is outside physics (a log whose content
        is not a joint's response), the optimiser diverged or ended on a bound of
        ``Jc, bc, Jl, K`` (``START_RATIO`` from the start).
    """
    options = options or GreyBoxOptions()
    check_plausible_fit(start, log)
    try:
        with np.errstate(all="ignore"):
            return _fit(log, start, delay, options)
    except LbrtrackError:
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        raise FitError(
            f"{log.source}: the grey-box refinement cannot succeed on this log"
            f" ({type(exc).__name__}: {exc}); its content does not fit the joint model"
        ) from None


def check_plausible_fit(start: JointParams, log: Log) -> None:
    """Raise :class:`FitError` unless ``start``, the frequency-domain fit of ``log``, is
    physically plausible (``PLAUSIBLE_RANGES``): an implausible one means the log's content is
    not a joint's response, and nothing fitted from it can succeed."""
    for key in ("Jc", "bc", "Jl", "bl", "K"):
        value = float(getattr(start, key))
        lo, hi = PLAUSIBLE_RANGES[key]
        if not (math.isfinite(value) and lo <= value <= hi):
            raise FitError(
                f"{log.source}: the frequency-domain fit gave {key} = {value:.4g}, outside the"
                f" plausible {lo:g}..{hi:g}: the log's theta_m, tau_J and tau_d are not a"
                " joint's response to its command (wrong columns, units or scaling?);"
                " nothing refined"
            )


def _limits(start: JointParams, log: Log) -> dict[str, tuple[float, float]]:
    """Bounds of every fitted entry, natural units (log-coordinate entries: positive)."""
    tmax = float(np.max(np.abs(log.tau_d)) + np.max(np.abs(log.tau_J))) + 1.0
    out: dict[str, tuple[float, float]] = {}
    for key in ("Jc", "bc", "Jl", "K"):
        v = float(getattr(start, key))
        lo, hi = PLAUSIBLE_RANGES[key]
        out[key] = (max(v / START_RATIO, lo, 1e-12), min(v * START_RATIO, hi))
    bl = max(float(start.bl), 1e-3)
    out["bl"] = (bl * 1e-3, min(bl * START_RATIO, PLAUSIBLE_RANGES["bl"][1]))
    for side in ("motor", "link"):
        out[f"{side}_coulomb"] = (0.0, tmax)
        out[f"{side}_stribeck"] = (0.0, tmax)
        out[f"{side}_stribeck_velocity"] = STRIBECK_VELOCITY_RANGE
    out["ripple_amplitude"] = (0.0, tmax)
    out["ripple_phase"] = (-4.0 * math.pi, 4.0 * math.pi)
    out["torque_offset"] = (-tmax, tmax)
    return out


def _terms(models: tuple[FrictionModel, FrictionModel]) -> list[str]:
    return [*models[0].terms("motor"), *models[1].terms("link")]


def _prepared(x: np.ndarray, models: tuple[FrictionModel, FrictionModel]) -> np.ndarray:
    """``x`` with the terms ``models`` lack zeroed and those they add seeded."""
    x = x.copy()
    for side, model in zip(("motor", "link"), models, strict=True):
        c, e = _I[f"{side}_coulomb"], _I[f"{side}_stribeck"]
        if model is FrictionModel.VISCOUS:
            x[c] = x[e] = 0.0
        elif model is FrictionModel.COULOMB:
            x[e] = 0.0
        else:
            x[c] = max(x[c], 0.05)
            x[e] = max(x[e], 0.25 * x[c], 0.05)
    return x


@dataclass
class _Candidate:
    models: tuple[FrictionModel, FrictionModel]
    problem: _Problem
    sol: Any
    x: np.ndarray

    @property
    def parameters(self) -> int:
        return len(self.problem.free)


def _fit(log: Log, start: JointParams, delay: int, options: GreyBoxOptions) -> GreyBoxFit:
    train = _segments(log, delay, options, "train")
    held = None
    if options.select:
        try:
            held = _segments(log, delay, options, "held")
        except LogError:
            held = None
    limits = _limits(start, log)
    x0 = np.zeros(len(NAMES))
    x0[:5] = [start.Jc, start.bc, start.Jl, max(start.bl, 1e-3), start.K]
    x0[_I["motor_stribeck_velocity"]] = options.motor_stribeck_velocity
    x0[_I["link_stribeck_velocity"]] = options.link_stribeck_velocity
    x0[_I["ripple_period"]] = options.period_range[1]
    x0[_I["torque_offset"]] = float(
        np.median(np.asarray(log.tau_J) - _linear_tau(log, start, delay))
    )
    lin = _Problem(train, options, np.array([_I["torque_offset"]]), x0)
    rt, rj = lin.raw_residuals(x0[None, :])
    rms_start = (float(np.sqrt(np.mean(rt**2))), float(np.sqrt(np.mean(rj**2))))
    # a first fit without ripple, Coulomb on both sides: the residual the ripple search reads
    names_a = [*_BASE, "motor_coulomb", "link_coulomb"]
    problem, sol = _solve(train, options, names_a, x0, limits, passes=1, max_nfev=10)
    x = problem.expand(sol.x)
    candidates: tuple[PeriodCandidate, ...] = ()
    ripple_names: list[str] = []
    if options.ripple:
        candidates = tuple(
            ripple_period_candidates(
                *_motor_residual(log, x, delay, options.motor_stribeck_exponent),
                options.period_range,
                band_hz=_SCAN_BAND_HZ,
                max_candidates=options.ripple_candidates,
            )
        )
        # candidates as strong in the spectrum as half the strongest compete on the output
        strong = max((c.amplitude for c in candidates), default=0.0)
        contenders = tuple(c for c in candidates if c.amplitude >= 0.5 * strong)
        seed = _ripple_seed(problem, x, contenders) if contenders else None
        if seed is not None:
            period, amp, phase, cand = seed
            sd = (cand.period_ci95[1] - cand.period_ci95[0]) / (2.0 * _Z95)
            half = min(max(4.0 * sd, 0.015 * period), 0.05 * period)
            limits["ripple_period"] = (period - half, period + half)
            x[[_I[n] for n in _RIPPLE]] = [amp, phase, period]
            ripple_names = list(_RIPPLE)
            # the chosen candidate first
            candidates = (cand, *[c for c in candidates if c is not cand])
    fits: dict[tuple[FrictionModel, FrictionModel], _Candidate] = {}
    spent = [0]

    def run(models, xs, passes, nfev, data) -> _Candidate:
        names = [*_BASE, *_terms(models), *ripple_names]
        p, s = _solve(data, options, names, _prepared(xs, models), limits, passes, nfev)
        spent[0] += p.nfev
        return _Candidate(models, p, s, p.expand(s.x))

    C, V, S = FrictionModel.COULOMB, FrictionModel.VISCOUS, FrictionModel.STRIBECK
    selection = None
    if held is None:
        chosen = run((options.motor_model, options.link_model), x, 2, options.max_nfev, train)
    else:
        sub = train.subset(options.selection_segments)
        mid = run((C, C), x, 1, options.max_nfev, sub)
        others = (V, S) if options.stribeck else (V,)
        small = max(8, options.max_nfev // 3)
        # every candidate, the middle one too, continues from the same point with the same
        # budget: a candidate is not preferred for having iterated longer
        fits[(C, C)] = run((C, C), mid.x, 1, small, sub)
        for model in others:
            fits[(model, C)] = run((model, C), mid.x, 1, small, sub)
            fits[(C, model)] = run((C, model), mid.x, 1, small, sub)
        scorer = _Scorer(held, options, mid)
        scores = scorer.score(fits)

        def rank(m, side=""):  # candidates supported (on ``side``) first, then by the criterion
            return (any(n.startswith(side) for n in scores[m].unsupported), scores[m].bic)

        motor = min((m for m in fits if m[1] is C), key=lambda m: rank(m, "motor"))[0]
        link = min((m for m in fits if m[0] is C), key=lambda m: rank(m, "link"))[1]
        if (motor, link) not in fits:
            xs = fits[(motor, C)].x.copy()
            for name in ("coulomb", "stribeck", "stribeck_velocity"):
                xs[_I[f"link_{name}"]] = fits[(C, link)].x[_I[f"link_{name}"]]
            # both sides' choices together: fitted as fully as the middle candidate
            fits[(motor, link)] = run((motor, link), xs, 1, options.max_nfev, sub)
            scores.update(scorer.score({(motor, link): fits[(motor, link)]}))
        best = min(scores, key=rank)
        # the chosen candidate refitted on every training segment
        chosen = run(best, fits[best].x, 1, options.max_nfev, train)
        ranked = tuple(sorted(scores.values(), key=lambda s: (not s.supported, s.bic)))
        selection = ModelSelection(
            motor=best[0],
            link=best[1],
            scores=ranked,
            n=scorer.n,
            n_eff=scorer.n_eff,
            segments=held.segments,
        )
    problem, sol, x = chosen.problem, chosen.sol, chosen.x
    rt, rj = problem.raw_residuals(x[None, :])
    rms_final = (float(np.sqrt(np.mean(rt**2))), float(np.sqrt(np.mean(rj**2))))
    _check_result(log, start, problem, sol, x, limits, rms_final)
    sigma = _sandwich_sigma(problem, sol.x)
    estimates = _estimates(problem, sol.x, x, sigma)
    ph = estimates["ripple_phase"]
    turn = 2.0 * math.pi * math.floor((ph.value + math.pi) / (2.0 * math.pi))
    estimates["ripple_phase"] = Estimate(ph.value - turn, ph.low - turn, ph.high - turn, ph.fitted)
    params = replace(start, Jc=x[0], bc=x[1], Jl=x[2], bl=x[3], K=x[4], name="identified")

    def curve(side: str, viscous: float) -> LinkFriction:
        return LinkFriction(
            coulomb=float(x[_I[f"{side}_coulomb"]]),
            static=float(x[_I[f"{side}_coulomb"]] + x[_I[f"{side}_stribeck"]]),
            stribeck_velocity=float(x[_I[f"{side}_stribeck_velocity"]]),
            viscous=viscous,
            smoothing=options.smoothing,
        )

    ripple = None
    if ripple_names:
        ripple = RippleModel.single(
            float(x[_I["ripple_amplitude"]]),
            float(x[_I["ripple_period"]]),
            estimates["ripple_phase"].value,
        )
    return GreyBoxFit(
        params=params,
        motor_friction=curve("motor", 0.0),
        link_friction=curve("link", float(x[3])),
        ripple=ripple,
        estimates=estimates,
        torque_offset=float(x[_I["torque_offset"]]),
        delay=delay,
        rms_start=rms_start,
        rms_final=rms_final,
        nfev=spent[0],
        segments=train.segments,
        success=bool(sol.status > 0),
        message=str(sol.message),
        motor_model=chosen.models[0],
        link_model=chosen.models[1],
        selection=selection,
        ripple_candidates=candidates,
        motor_stribeck_exponent=options.motor_stribeck_exponent,
    )


class _Scorer:
    """Held-back residuals of candidates, scaled as the middle candidate's fit scaled them."""

    def __init__(self, held: _Data, options: GreyBoxOptions, reference: _Candidate):
        self.problem = _Problem(held, options, np.array([], dtype=int), reference.x)
        self.problem.scale = reference.problem.scale.copy()
        rt, rj = self.problem.raw_residuals(reference.x[None, :])
        nt, nj = rt[0].size, rj[0].size
        self.n = nt + nj
        self.n_eff = nt / autocorrelation_time(rt[0]) + nj / autocorrelation_time(rj[0])

    def score(self, fits: dict) -> dict:
        keys = list(fits)
        X = np.stack([fits[k].x for k in keys])
        rt, rj = self.problem.raw_residuals(X)
        st, sj = self.problem.scale
        out = {}
        for i, key in enumerate(keys):
            rss = float(np.sum((rt[i] / st) ** 2) + np.sum((rj[i] / sj) ** 2))
            k = fits[key].parameters
            out[key] = CandidateScore(
                motor=key[0],
                link=key[1],
                bic=information_criterion(rss, self.n, k, self.n_eff),
                rms=math.sqrt(rss / self.n) if math.isfinite(rss) else math.inf,
                parameters=k,
                unsupported=_unsupported(fits[key]),
            )
        return out


def _unsupported(cand: _Candidate) -> tuple[str, ...]:
    """The terms a candidate's models add (Coulomb's level; Stribeck's excess and velocity)
    that its training fit does not support: a level whose 95 % interval reaches zero, a
    Stribeck velocity on its bound (the term then models something
    else: sharper sticking, or a bend of the viscous law)."""
    problem, z = cand.problem, cand.sol.x
    sigma = _sandwich_sigma(problem, z)
    est = _estimates(problem, z, cand.x, sigma)
    out = []
    added = [  # the terms each side's model adds to the next smaller one
        name
        for side, model in zip(("motor", "link"), cand.models, strict=True)
        for name in model.terms(side)
        if model is FrictionModel.COULOMB or not name.endswith("_coulomb")
    ]
    for name in added:
        e = est[name]
        if name.endswith("_velocity"):
            lo, hi = STRIBECK_VELOCITY_RANGE
            if not (lo * 1.02 < e.value < hi / 1.02):
                out.append(name)
        elif not e.low > 0.0:
            out.append(name)
    return tuple(out)


def _check_result(
    log: Log,
    start: JointParams,
    problem: _Problem,
    sol: Any,
    x: np.ndarray,
    limits: dict[str, tuple[float, float]],
    rms: tuple[float, float],
) -> None:
    """FitError when the refinement did not succeed: non-finite, or on a bound of the joint."""
    if not (np.all(np.isfinite(x)) and all(math.isfinite(r) for r in rms)):
        raise FitError(
            f"{log.source}: the grey-box refinement diverged (non-finite parameters or"
            " residuals): the log's content does not fit the joint model"
        )
    for key in ("Jc", "bc", "Jl", "K"):
        lo, hi = limits[key]
        v = float(x[_I[key]])
        if v <= lo * (1.0 + 1e-3) or v >= hi * (1.0 - 1e-3):
            raise FitError(
                f"{log.source}: the grey-box refinement ran into its bound on {key}"
                f" ({v:.4g} against the frequency-domain fit's {getattr(start, key):.4g};"
                f" allowed {lo:.4g}..{hi:.4g}): the log's content does not fit the joint model"
            )


def _solve(
    data: _Data,
    options: GreyBoxOptions,
    names: list[str],
    x0: np.ndarray,
    limits: dict[str, tuple[float, float]],
    passes: int,
    max_nfev: int | None = None,
):
    """Robust least squares over ``names`` from ``x0`` in bounded coordinates (logarithmic for
    :data:`_LOG`, whose bounds are then ratios); each pass re-scales the residuals."""
    free = np.array([_I[nm] for nm in names])
    problem = _Problem(data, options, free, x0)
    lower = np.empty(len(free))
    upper = np.empty(len(free))
    for i, idx in enumerate(free):
        lo, hi = limits[NAMES[idx]]
        if NAMES[idx] in _LOG:
            lo, hi = math.log(lo), math.log(hi)
        lower[i], upper[i] = lo, hi
    z = np.array([math.log(max(x0[i], 1e-300)) if NAMES[i] in _LOG else x0[i] for i in free])
    z = np.clip(z, lower, upper)
    sol = None
    for k in range(passes + 1):
        rt, rj = problem.raw_residuals(problem.expand(z)[None, :])
        scale = [_ROBUST * float(np.median(np.abs(r))) for r in (rt[0], rj[0])]
        problem.scale = np.array([s if math.isfinite(s) and s > 1e-12 else 1e-12 for s in scale])
        problem._cache = None
        if sol is not None and k == passes:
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
            if name == "ripple_amplitude" or name.endswith(("coulomb", "stribeck")):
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
    x[_I["motor_stribeck_velocity"]] = x[_I["link_stribeck_velocity"]] = 1.0
    x[_I["ripple_period"]] = 1.0
    x[_I["torque_offset"]] = torque_offset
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
