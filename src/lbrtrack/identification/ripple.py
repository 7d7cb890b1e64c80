"""Harmonic identification of the gearing torque ripple (Sec. VI, Fig. 9) from torque-mode logs.

What is observable. With the identified joint (eq. 6 with eq. 3 substituted; Jc, bc, K) the
torque-mode motor obeys

    Jc theta_m'' = (tau_d - tau_J) + (bc/K)(tau_d' - tau_J') + tau_r(theta_m)

where ``tau_r`` is the ripple referred to ``tau_d`` (:class:`lbrtrack.model.ripple.RippleModel`:
a motor-side ripple behind the hidden torque loop appears divided by ``1 + Kp``). So the residual

    y = Jc theta_m'' - (tau_d - tau_J) - (bc/K)(tau_d' - tau_J')                  (N m)

is ``tau_r(theta_m)`` plus noise and what the model misses (friction, offsets). It is regressed
on ``sin/cos(2 pi h theta_m / period)`` for each harmonic ``h`` (position-domain regressors:
the fit does not care how fast the motor passes a position), with nuisance regressors for a
torque offset, viscous and Coulomb mismatch. Noisy, quantised, delayed signals:

- the sensed ``theta_m``, ``tau_J`` are shifted back by the sensor delay (whole samples,
  searched 0..3 unless given), and the zero-order-held ``tau_d`` is taken at the sample instant
  as the mean of the two commands around it;
- the equation is linear, so one zero-phase low-pass ``G`` (4th-order Butterworth) is applied to
  every signal *and to every regressor*; derivatives are central differences of the filtered
  signals (``G D^2 theta = D^2 G theta``), never of the raw ones; the regression stays exact;
- only samples moving faster than ``min_velocity`` are used (at rest the ripple is not
  traversed and stiction dominates).

Intervals (95 %) are delete-one-block jackknife intervals over contiguous blocks of the used
samples (the residuals are strongly correlated in time, so the OLS covariance would be far too
narrow). Load dependence: the fundamental's sine and cosine terms are also multiplied by the
slowly varying sensed torque (``tau_J`` low-passed at 2 Hz), giving the relative amplitude of a
load-proportional ripple per N m with its interval; ``load_dependent`` says whether either term's
interval excludes zero.

The period is the gearing's (a 160:1 harmonic drive: two ripples per wave-generator revolution,
2 pi / 320 rad) or searched over a range (fundamental-only fits on a grid, refined locally).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.model.params import JointParams
from lbrtrack.model.ripple import RippleModel
from lbrtrack.recording import Log

__all__ = [
    "GEARING_PERIOD",
    "PeriodCandidate",
    "RippleFit",
    "RippleValidation",
    "identify_ripple",
    "ripple_period_candidates",
    "ripple_residual",
    "validate_ripple",
]

#: Ripple period of a 160:1 harmonic drive in motor position, rad (two per wave-generator turn).
GEARING_PERIOD = 2.0 * math.pi / 320.0

#: Largest sensor delay (samples) the fit searches.
_MAX_DELAY = 3


@dataclass(frozen=True)
class RippleFit:
    """An identified ripple and the record of its fit (SI units).

    Attributes:
        model: the ripple referred to ``tau_d`` (what the compensation evaluates).
        amplitude_interval, phase_interval: 95 % half-widths per harmonic, N m and rad.
        period_interval: 95 % half-width of the period, rad (0 when the period was given).
        load_coefficient: amplitude of the load-proportional part of the fundamental (its sine
            and cosine terms times the sensed load torque) relative to the fundamental's
            amplitude, per N m of load, 1/(N m); ``load_interval`` its 95 % half-width.
        load_dependent: True if either load term's 95 % interval excludes zero.
        delay_samples: the sensor delay used (given or searched).
        rms_residual: RMS of the regression residual over the used samples, N m.
        points: number of samples used; ``position_range`` motor travel covered, rad.
        velocity_range: (min, max) |theta_m'| over the used samples, rad/s.
    """

    model: RippleModel
    amplitude_interval: tuple[float, ...]
    phase_interval: tuple[float, ...]
    period_interval: float
    load_coefficient: float
    load_interval: float
    load_dependent: bool
    delay_samples: int
    rms_residual: float
    points: int
    position_range: float
    velocity_range: tuple[float, float]
    source: str = ""
    sources: tuple[str, ...] = field(default_factory=tuple)

    def as_table(self) -> dict[str, Any]:
        """The ``[ripple]`` table of a parameter file (model plus the fit's record)."""
        out = self.model.as_dict()
        out["amplitude_interval"] = list(self.amplitude_interval)
        out["phase_interval"] = list(self.phase_interval)
        out["period_interval"] = self.period_interval
        out["rms_residual"] = self.rms_residual
        out["points"] = self.points
        if self.source:
            out["source"] = self.source
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            **self.as_table(),
            "load_coefficient": self.load_coefficient,
            "load_interval": self.load_interval,
            "load_dependent": self.load_dependent,
            "delay_samples": self.delay_samples,
            "position_range": self.position_range,
            "velocity_range": list(self.velocity_range),
        }


@dataclass(frozen=True)
class _Prepared:
    theta: np.ndarray  # aligned motor position (unfiltered), rad
    y: np.ndarray  # filtered residual, N m
    omega: np.ndarray  # filtered velocity, rad/s
    load: np.ndarray  # tau_J low-passed at 2 Hz, N m
    mask: np.ndarray
    sos: np.ndarray


def _lowpass(fs: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    from scipy import signal

    return signal.butter(order, cutoff_hz, fs=fs, output="sos")


def _filt(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    from scipy import signal

    return signal.sosfiltfilt(sos, x)


def ripple_residual(
    log: Log,
    params: JointParams,
    *,
    delay_samples: int = 1,
    lowpass_hz: float = 80.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filtered residual ``y`` of the module docstring, aligned to the true motor position.

    Parameters
    ----------
    log : Log
        ``t, tau_d, theta_m, tau_J`` (torque mode, 1 row per cycle).
    params : JointParams
        The identified joint (``Jc``, ``bc``, ``K``).
    delay_samples : int
        Sensor delay of ``theta_m`` and ``tau_J``, samples.
    lowpass_hz : float
        Cut-off of the common zero-phase low-pass, Hz.

    Returns
    -------
    theta, y, omega : ndarray
        Aligned motor position (rad), residual (N m) and filtered velocity (rad/s), one per
        sample (the last ``delay_samples`` rows are dropped).
    """
    prep = _prepare(log, params, delay_samples, lowpass_hz, min_velocity=0.0)
    return prep.theta, prep.y, prep.omega


def _prepare(
    log: Log, params: JointParams, delay: int, lowpass_hz: float, min_velocity: float
) -> _Prepared:
    dt = log.dt
    fs = 1.0 / dt
    if not 0.0 < lowpass_hz < 0.45 * fs:
        raise ParameterError(f"ripple fit: lowpass_hz must be in (0, {0.45 * fs:g}) Hz")
    n = len(log) - delay
    if n < 400:
        raise ParameterError(
            f"{log.source}: ripple fit needs at least {400 + delay} samples, got {len(log)}"
        )
    theta = np.asarray(log.theta_m[delay:], dtype=float)
    tau_J = np.asarray(log.tau_J[delay:], dtype=float)
    cmd = np.asarray(log.tau_d, dtype=float)
    # the command held over [k, k+1) taken at the sample instant k: mean of cmd[k-1] and cmd[k]
    tau_d = 0.5 * (np.concatenate(([cmd[0]], cmd[:-1])) + cmd)[:n]
    sos = _lowpass(fs, lowpass_hz)
    th_f = _filt(sos, theta)
    e_f = _filt(sos, tau_d - tau_J)
    omega = np.gradient(th_f, dt)
    acc = np.gradient(omega, dt)
    y = params.Jc * acc - e_f - (params.bc / params.K) * np.gradient(e_f, dt)
    load = _filt(_lowpass(fs, 2.0, order=2), tau_J)
    edge = max(round(0.2 * fs), 1)
    mask = np.zeros(n, dtype=bool)
    mask[edge : n - edge] = True
    mask &= np.abs(omega) > min_velocity
    return _Prepared(theta=theta, y=y, omega=omega, load=load, mask=mask, sos=sos)


def _design(
    prep: _Prepared,
    period: float,
    harmonics: Sequence[int],
    load_terms: bool,
) -> np.ndarray:
    k = 2.0 * math.pi / period
    cols = []
    th = prep.theta
    for h in harmonics:
        cols.append(np.sin(h * k * th))
        cols.append(np.cos(h * k * th))
    w = prep.omega
    if load_terms:
        s, c = np.sin(k * th), np.cos(k * th)
        cols.append(s * prep.load)
        cols.append(c * prep.load)
        # a speed-proportional phase (a time lag of the ripple) is kept apart from the load
        cols.append(s * w)
        cols.append(c * w)
    cols.append(np.ones_like(th))
    cols.append(w)
    cols.append(np.tanh(w / 0.01))
    X = np.column_stack([_filt(prep.sos, c) for c in cols])
    return X


def _solve(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return coef


def _explained(prep: _Prepared, period: float) -> float:
    """Share of the residual's variance a fundamental of ``period`` explains (used samples)."""
    X = _design(prep, period, (1,), False)[prep.mask]
    y = prep.y[prep.mask]
    coef = _solve(X, y)
    r = y - X @ coef
    return 1.0 - float(r @ r) / float(y @ y)


def _search_period(prep: _Prepared, period_range: tuple[float, float]) -> float:
    lo, hi = period_range
    if not 0.0 < lo < hi:
        raise ParameterError(f"ripple fit: period_range must be 0 < low < high, got {period_range}")
    travel = float(np.ptp(prep.theta[prep.mask])) if np.any(prep.mask) else 0.0
    if travel <= 0.0:
        raise ParameterError("ripple fit: the motor did not move; no period can be searched")
    # grid fine enough that the phase drifts < 0.1 cycle over the travel
    step = 0.1 * lo * lo / travel
    n = int(min(4000, max(50, math.ceil((hi - lo) / step))))
    grid = np.linspace(lo, hi, n)
    scores = np.array([_explained(prep, p) for p in grid])
    i = int(np.argmax(scores))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, n - 1)]
    # golden-section refinement inside the neighbouring grid cells
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = _explained(prep, c), _explained(prep, d)
    for _ in range(30):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = _explained(prep, c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = _explained(prep, d)
    return 0.5 * (a + b)


def _amp_phase(coef: np.ndarray, n_harm: int) -> tuple[np.ndarray, np.ndarray]:
    S = coef[0 : 2 * n_harm : 2]
    C = coef[1 : 2 * n_harm : 2]
    return np.hypot(S, C), np.arctan2(C, S)


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def _fit_period(
    preps: list[_Prepared], period: float | None, period_range: tuple[float, float] | None
) -> tuple[float, float]:
    """The fundamental period (rad) and its interval: ``period`` as given, or searched in
    ``period_range`` on the longest log with the spread over halves of its travel."""
    if period is not None:
        per = float(period)
        if not math.isfinite(per) or per <= 0.0:
            raise ParameterError(f"ripple fit: period must be > 0 rad, got {period!r}")
        return per, 0.0
    rng = period_range or (0.8 * GEARING_PERIOD, 1.25 * GEARING_PERIOD)
    # the longest log decides the period; the others only add samples afterwards
    main = max(preps, key=lambda p: int(p.mask.sum()))
    per = _search_period(main, rng)
    # interval: the local optimum's spread over halves of the travel
    m = np.flatnonzero(main.mask)
    halves = []
    for part in (m[: len(m) // 2], m[len(m) // 2 :]):
        sub = np.zeros_like(main.mask)
        sub[part] = True
        sp = _Prepared(main.theta, main.y, main.omega, main.load, sub, main.sos)
        width = 0.01 * per
        halves.append(_search_period(sp, (per - width, per + width)))
    return per, float(max(abs(h - per) for h in halves) + abs(halves[0] - halves[1]))


def _jackknife(
    X: np.ndarray,
    y: np.ndarray,
    nh: int,
    ph: np.ndarray,
    blocks: int,
    load_terms: Callable[[np.ndarray], np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """95 % half-widths of the amplitudes, phases (rad) and load terms: a delete-one-block
    jackknife over ``blocks`` contiguous blocks of the used samples."""
    N = len(y)
    edges = np.linspace(0, N, blocks + 1).astype(int)
    jack_amp, jack_ph, jack_load = [], [], []
    for b in range(blocks):
        keep = np.ones(N, dtype=bool)
        keep[edges[b] : edges[b + 1]] = False
        cb = _solve(X[keep], y[keep])
        ab, pb = _amp_phase(cb, nh)
        jack_amp.append(ab)
        jack_ph.append(_wrap(pb - ph))
        jack_load.append(load_terms(cb))
    from scipy import stats

    q = float(stats.t.ppf(0.975, blocks - 1))
    scale = math.sqrt((blocks - 1) / blocks)

    def half_width(values: np.ndarray) -> np.ndarray:
        v = np.asarray(values)
        return q * scale * np.sqrt(np.sum((v - v.mean(axis=0)) ** 2, axis=0))

    return (
        half_width(np.array(jack_amp)),
        half_width(np.array(jack_ph)),
        half_width(np.array(jack_load)),
    )


def identify_ripple(
    logs: Log | Sequence[Log],
    params: JointParams,
    *,
    harmonics: Sequence[int] = (1, 2, 3),
    period: float | None = GEARING_PERIOD,
    period_range: tuple[float, float] | None = None,
    delay_samples: int | None = 1,
    min_velocity: float = 0.02,
    lowpass_hz: float | None = None,
    blocks: int = 10,
) -> RippleFit:
    """Identify the ripple as harmonics of the motor position (module docstring).

    Parameters
    ----------
    logs : Log or sequence of Log
        Torque-mode logs (a slow constant-velocity ramp, Fig. 9, or ordinary tracking logs);
        several logs are fitted together (each filtered on its own).
    params : JointParams
        The identified joint (``Jc``, ``bc``, ``K``).
    harmonics : sequence of int
        Harmonic numbers to fit (1 = the fundamental).
    period : float or None
        Fundamental period in motor position, rad (default the gearing's); None searches
        ``period_range`` (default 0.8..1.25 x the gearing's).
    delay_samples : int or None
        Sensor delay, samples (FRI and the simulator: 1); None searches 0..3 for the smallest
        residual (weakly determined: the ripple's phase barely depends on it at ramp speeds).
    min_velocity : float
        Samples slower than this (rad/s) are not used.
    lowpass_hz : float or None
        Common zero-phase low-pass, Hz; default 3x the highest ripple frequency passed
        (clipped to 40..200 Hz).
    blocks : int
        Jackknife blocks for the intervals (>= 4).

    Returns
    -------
    RippleFit
    """
    log_list = [logs] if isinstance(logs, Log) else list(logs)
    if not log_list:
        raise ParameterError("ripple fit: no logs")
    harmonics = tuple(int(h) for h in harmonics)
    if not harmonics or min(harmonics) < 1 or len(set(harmonics)) != len(harmonics):
        raise ParameterError(f"ripple fit: harmonics must be distinct integers >= 1, {harmonics}")
    if blocks < 4:
        raise ParameterError(f"ripple fit: blocks must be >= 4, got {blocks}")
    nominal = GEARING_PERIOD if period is None else float(period)
    if lowpass_hz is None:
        vmax = max(float(np.percentile(np.abs(np.diff(lg.theta_m)) / lg.dt, 99)) for lg in log_list)
        lowpass_hz = float(np.clip(3.0 * max(harmonics) * vmax / nominal, 40.0, 200.0))

    def prepare_all(delay: int) -> list[_Prepared]:
        return [_prepare(lg, params, delay, lowpass_hz, min_velocity) for lg in log_list]

    def stack(preps: list[_Prepared], per: float, load: bool) -> tuple[np.ndarray, np.ndarray]:
        Xs, ys = [], []
        for p in preps:
            Xs.append(_design(p, per, harmonics, load)[p.mask])
            ys.append(p.y[p.mask])
        return np.vstack(Xs), np.concatenate(ys)

    if delay_samples is None:
        best = None
        for d in range(_MAX_DELAY + 1):
            preps = prepare_all(d)
            if sum(int(p.mask.sum()) for p in preps) < 200:
                continue
            X, y = stack(preps, nominal, False)
            r = y - X @ _solve(X, y)
            score = float(r @ r) / len(y)
            if best is None or score < best[0]:
                best = (score, d, preps)
        if best is None:
            raise ParameterError(
                f"ripple fit: fewer than 200 samples move faster than {min_velocity} rad/s"
            )
        delay, preps = best[1], best[2]
    else:
        if not 0 <= int(delay_samples) <= 100:
            raise ParameterError(f"ripple fit: delay_samples must be 0..100, got {delay_samples}")
        delay = int(delay_samples)
        preps = prepare_all(delay)
    used = sum(int(p.mask.sum()) for p in preps)
    if used < 200:
        raise ParameterError(
            f"ripple fit: {used} samples move faster than {min_velocity} rad/s; need >= 200"
        )

    per, period_interval = _fit_period(preps, period, period_range)

    X, y = stack(preps, per, True)
    coef = _solve(X, y)
    resid = y - X @ coef
    nh = len(harmonics)
    amp, ph = _amp_phase(coef, nh)
    load_idx = 2 * nh

    # relative load coefficient: projection of the load terms on the fundamental's direction
    def load_terms(c: np.ndarray) -> np.ndarray:
        """The load-proportional sine/cosine terms relative to the fundamental, 1/(N m)."""
        return c[load_idx : load_idx + 2] / max(float(np.hypot(c[0], c[1])), 1e-12)

    N = len(y)
    amp_ci, ph_ci, load_vec_ci = _jackknife(X, y, nh, ph, blocks, load_terms)
    load_vec = load_terms(coef)
    load_c = float(np.hypot(*load_vec))
    # interval of the magnitude: the components' half-widths combined (delta method)
    load_ci = float(
        np.hypot(*(load_vec * load_vec_ci)) / load_c if load_c > 0 else np.hypot(*load_vec_ci)
    )
    significant = bool(load_c > load_ci)  # the magnitude against the interval printed with it
    model = RippleModel(
        period=per,
        harmonics=harmonics,
        amplitude=tuple(float(a) for a in amp),
        phase=tuple(float(p) for p in ph),
    )
    w_used = np.abs(np.concatenate([p.omega[p.mask] for p in preps]))
    return RippleFit(
        model=model,
        amplitude_interval=tuple(float(v) for v in amp_ci),
        phase_interval=tuple(float(v) for v in ph_ci),
        period_interval=period_interval,
        load_coefficient=load_c,
        load_interval=load_ci,
        load_dependent=significant,
        delay_samples=delay,
        rms_residual=float(np.sqrt(np.mean(resid * resid))),
        points=N,
        position_range=float(sum(np.ptp(p.theta[p.mask]) for p in preps if p.mask.any())),
        velocity_range=(float(w_used.min()), float(w_used.max())),
        source=", ".join(lg.source for lg in log_list),
    )


@dataclass(frozen=True)
class RippleValidation:
    """How much of a log's residual each harmonic of a ripple model explains.

    Attributes:
        reduction: per harmonic of the model, the share of the residual's variance removed by
            subtracting that harmonic's prediction (negative: the harmonic makes it worse).
        model: the model with only the harmonics whose reduction exceeds ``min_reduction``
            (None if none does): what the compensation should run with.
    """

    reduction: tuple[float, ...]
    model: RippleModel | None


def validate_ripple(
    model: RippleModel,
    log: Log,
    params: JointParams,
    *,
    delay_samples: int = 1,
    min_velocity: float = 0.02,
    min_reduction: float = 0.01,
) -> RippleValidation:
    """Check a ripple model against a log (e.g. an uncompensated tracking log of this joint).

    The residual ``y`` of :func:`ripple_residual` is compared with each harmonic's prediction
    (filtered by the same low-pass): a harmonic is kept if subtracting it removes more than
    ``min_reduction`` of the residual's variance over the moving samples. A model wrong by a
    whole harmonic (or by half a period of phase) increases the residual and is dropped, so a
    compensation built from the validated model cannot add a ripple the joint does not have.
    """
    vmax = float(np.percentile(np.abs(np.diff(log.theta_m)) / log.dt, 99))
    lowpass = float(np.clip(3.0 * max(model.harmonics) * vmax / model.period, 40.0, 200.0))
    prep = _prepare(log, params, delay_samples, lowpass, min_velocity)
    if int(prep.mask.sum()) < 200:
        raise ParameterError(
            f"{log.source}: fewer than 200 samples move faster than {min_velocity} rad/s;"
            " the ripple model cannot be checked"
        )
    y = prep.y - np.mean(prep.y[prep.mask])
    base = float(np.sum(y[prep.mask] ** 2))
    k0 = 2.0 * math.pi / model.period
    reductions = []
    for h, a, p in zip(model.harmonics, model.amplitude, model.phase, strict=True):
        pred = _filt(prep.sos, a * np.sin(h * k0 * prep.theta + p))
        r = (y - pred)[prep.mask]
        reductions.append(1.0 - float(np.sum(r * r)) / base)
    keep = [i for i, red in enumerate(reductions) if red > min_reduction]
    validated = (
        RippleModel(
            period=model.period,
            harmonics=tuple(model.harmonics[i] for i in keep),
            amplitude=tuple(model.amplitude[i] for i in keep),
            phase=tuple(model.phase[i] for i in keep),
        )
        if keep
        else None
    )
    return RippleValidation(reduction=tuple(reductions), model=validated)


# ------------------------------------------------------------- period candidates by a spectrum
@dataclass(frozen=True)
class PeriodCandidate:
    """A spatial period the motor-equation residual has a peak at.

    Attributes:
        period: rad of motor position (refined by nonlinear least squares).
        amplitude: N m (of the residual it was found in), ``phase`` rad (``a sin(2 pi th/P + ph)``).
        period_ci95: 95 % interval of ``period`` (Jacobian with the residual variance), rad.
        share: share of the position-binned residual's variance the sinusoid explains.
    """

    period: float
    amplitude: float
    phase: float
    period_ci95: tuple[float, float]
    share: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "period": self.period,
            "period_ci95": list(self.period_ci95),
            "amplitude": self.amplitude,
            "phase": self.phase,
            "share": self.share,
        }


def _binned(
    theta: np.ndarray, y: np.ndarray, width: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin centres, mean ``y`` and (capped) counts of ``y`` resampled uniformly in ``theta``."""
    lo = float(np.min(theta))
    idx = np.floor((theta - lo) / width).astype(np.int64)
    nb = int(idx.max()) + 1
    count = np.bincount(idx, minlength=nb).astype(float)
    total = np.bincount(idx, weights=y, minlength=nb)
    keep = count > 0
    centres = lo + (np.arange(nb) + 0.5) * width
    mean = np.where(keep, total / np.maximum(count, 1.0), 0.0)
    cap = float(np.percentile(count[keep], 90)) if keep.any() else 1.0
    return centres[keep], mean[keep], np.minimum(count[keep], cap)


def _sinusoid_share(
    x: np.ndarray, y: np.ndarray, w: np.ndarray, nu: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weighted LS of ``y`` on ``1, sin, cos(2 pi nu x)`` per ``nu``: (share, a_sin, b_cos)."""
    ym = np.sum(w * y) / np.sum(w)
    yc = y - ym
    total = float(np.sum(w * yc * yc))
    share = np.zeros(len(nu))
    a = np.zeros(len(nu))
    b = np.zeros(len(nu))
    if total <= 0.0:
        return share, a, b
    for chunk in np.array_split(np.arange(len(nu)), max(1, len(nu) // 200)):
        ph = 2.0 * math.pi * np.outer(nu[chunk], x)
        s, c = np.sin(ph), np.cos(ph)
        sw = np.sum(w * s, axis=1) / np.sum(w)
        cw = np.sum(w * c, axis=1) / np.sum(w)
        s = s - sw[:, None]
        c = c - cw[:, None]
        ss = np.sum(w * s * s, axis=1)
        cc = np.sum(w * c * c, axis=1)
        sc = np.sum(w * s * c, axis=1)
        sy = np.sum(w * s * yc, axis=1)
        cy = np.sum(w * c * yc, axis=1)
        det = np.maximum(ss * cc - sc * sc, 1e-300)
        aa = (cc * sy - sc * cy) / det
        bb = (ss * cy - sc * sy) / det
        share[chunk] = (aa * sy + bb * cy) / total
        a[chunk], b[chunk] = aa, bb
    return share, a, b


def _refine_candidate(
    x: np.ndarray, y: np.ndarray, w: np.ndarray, nu0: float, a0: float, b0: float
) -> tuple[float, float, float, float, float]:
    """``(nu, a, b, sd_nu, share)``: nonlinear LS of ``c + a sin + b cos(2 pi nu x)`` on bins."""
    from scipy.optimize import least_squares

    sw = np.sqrt(w)
    ym = float(np.sum(w * y) / np.sum(w))
    span = float(np.ptp(x))

    def fun(p: np.ndarray) -> np.ndarray:
        ph = 2.0 * math.pi * p[0] * x
        return sw * (y - p[3] - p[1] * np.sin(ph) - p[2] * np.cos(ph))

    width = 1.0 / max(span, 1e-12)
    sol = least_squares(
        fun,
        np.array([nu0, a0, b0, ym]),
        bounds=([nu0 - width, -np.inf, -np.inf, -np.inf], [nu0 + width, np.inf, np.inf, np.inf]),
        x_scale=np.array([width, 1.0, 1.0, 1.0]) * max(math.hypot(a0, b0), 1e-12),
        method="trf",
    )
    nu, a, b, _ = sol.x
    r = sol.fun
    dof = max(len(r) - 4, 1)
    # bins are weighted by counts: the variance per unit weight, summed weights as sample count
    s2 = float(r @ r) / dof
    try:
        cov = np.linalg.pinv(sol.jac.T @ sol.jac) * s2
        sd = float(math.sqrt(max(cov[0, 0], 0.0)))
    except np.linalg.LinAlgError:
        sd = math.inf
    yc = y - ym
    total = float(np.sum(w * yc * yc))
    share = 1.0 - float(r @ r) / total if total > 0 else 0.0
    return float(nu), float(a), float(b), sd, share


def ripple_period_candidates(
    theta: np.ndarray,
    residual: np.ndarray,
    speed: np.ndarray,
    period_range: tuple[float, float],
    *,
    band_hz: float = 30.0,
    max_candidates: int = 3,
    relative: float = 0.1,
) -> list[PeriodCandidate]:
    """Spatial periods at which ``residual`` (N m) is periodic in ``theta`` (rad), best first.

    The residual (the motor equation's, eq. 6, of the start model) is resampled uniformly in
    motor position (bins as narrow as an eighth of the shortest period of each band, their
    means: what depends on velocity rather than position averages out) and a periodogram (the
    weighted least-squares share of a sinusoid, Lomb-Scargle) is taken over spatial
    frequencies ``1/period_range[1] .. 1/period_range[0]``, oversampled 8x against the
    travel's resolution. Samples whose ripple frequency ``speed / P`` would exceed ``band_hz``
    (the band of the derivatives behind the residual) are left out per band of periods. At
    most ``max_candidates`` (a count) peaks are returned, one at a time: the highest peak
    standing out of the spectrum's median by 4x (and holding at least ``relative``, a
    fraction, of the first one's share) is refined by nonlinear least squares on the bins
    (period, amplitude, phase) with a 95 % interval from the Jacobian and the residual
    variance, then subtracted from the residual where it was measured (prewhitening, so that
    its aliases in sparsely covered bands do not return); peaks closer than two resolution
    widths to one found are its side lobes and skipped.
    """
    theta = np.asarray(theta, dtype=float)
    residual = np.array(residual, dtype=float)
    speed = np.abs(np.asarray(speed, dtype=float))
    travel = float(np.ptp(theta))
    p_lo, p_hi = period_range
    p_hi = min(p_hi, travel / 2.0)
    if travel <= 0.0 or p_hi <= p_lo:
        return []
    edges = np.geomspace(1.0 / p_hi, 1.0 / p_lo, 5)
    step = 1.0 / (8.0 * travel)
    out: list[PeriodCandidate] = []
    first = None
    for _ in range(max_candidates):
        spectra = []
        for k in range(len(edges) - 1):
            lo, hi = edges[k], edges[k + 1]
            mask = speed * hi < band_hz
            if np.count_nonzero(mask) < 100:
                continue
            x, y, w = _binned(theta[mask], residual[mask], 1.0 / (8.0 * hi))
            if len(x) < 16:
                continue
            nu = np.arange(lo, hi + step, step)
            spectra.append((nu, *_sinusoid_share(x, y, w, nu), (x, y, w)))
        if not spectra:
            break
        floor = float(np.median(np.concatenate([sp[1] for sp in spectra])))
        best = None
        for nu, share, a, b, bins in spectra:
            ok = np.array([all(abs(v - 1.0 / c.period) >= 2.0 / travel for c in out) for v in nu])
            if not ok.any():
                continue
            i = int(np.argmax(np.where(ok, share, -1.0)))
            if share[i] >= 4.0 * floor and (best is None or share[i] > best[0]):
                best = (float(share[i]), float(nu[i]), float(a[i]), float(b[i]), bins)
        if best is None or (first is not None and best[0] < relative * first):
            break
        first = best[0] if first is None else first
        x, y, w = best[4]
        nu_i, aa, bb, sd, sh = _refine_candidate(x, y, w, best[1], best[2], best[3])
        period = 1.0 / nu_i
        rel = 1.959963984540054 * sd / nu_i
        ci = (period / (1.0 + rel), period / max(1.0 - rel, 1e-12)) if rel < 1 else (0, math.inf)
        out.append(PeriodCandidate(period, math.hypot(aa, bb), math.atan2(bb, aa), ci, sh))
        # prewhiten: the found sinusoid leaves the residual where it was measured (CLEAN), so
        # its aliases in sparsely covered bands do not come back as candidates
        where = speed * nu_i < band_hz
        residual[where] -= aa * np.sin(2.0 * math.pi * nu_i * theta[where]) + bb * np.cos(
            2.0 * math.pi * nu_i * theta[where]
        )
    return out
