"""Parametric fit of the joint to measured responses (paper Sec. IV, Table I, Fig. 7).

The free-space pair (tau_d -> theta_m, tau_d -> tau_J) determines ``Jc, bc, Jl, bl, K`` jointly;
the clamped pair adds ``Jl_fixed`` (the paper's ``Jl*``) and ``Ke`` (given or fitted) with the
shared ``Jc, bc, bl, K``. The residual of one bin is the complex log ratio

    r = w (log Hmeas - log Hmodel) = w (ln|Hmeas/Hmodel| + j angle(Hmeas/Hmodel))

(real and imaginary parts stacked, so magnitude in nepers and phase in rad weigh equally) with
the coherence weight ``w = sqrt(g / (1 - g))``, ``g = min(coherence, 0.9999)``: the inverse of
the standard deviation of an H1 estimate's log (Bendat & Piersol). The model is the ZOH-sampled
plant (:func:`.response.zoh_response`) with a whole-sample delay ``d`` chosen from ``delays``
by the lowest median absolute residual. The parameters are fitted as logarithms (positive,
scale-free) with ``scipy.optimize.least_squares`` (Levenberg-Marquardt) from the paper's preset
or a given start; a few scaled restarts guard against a start far from the answer. A final
robust refinement (``soft_l1`` loss, scale 1.48 median ``|r|``) lowers the weight of bins that
nonlinear effects distort (ripple and friction on the simulator: worst Jc/Jl/K error 10 % -> 4 %).

Confidence intervals (95 %) come from the Jacobian at the optimum: ``cov = s^2 (J^T J)^-1``
in log-parameter space with ``s^2`` the residual variance (RMS, not the robust scale, so that
distorted bins widen the intervals; inflated by 1.5 for Hann-windowed Welch bins, whose
neighbours are correlated), mapped to ``value * exp(+-1.96 sigma)``. On the simulator they
contained the true value for every parameter of six joints, with and without the paper's
non-idealities (``benchmarks/bench_identification.py``): conservative rather than tight.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from lbrtrack.errors import LogError, ParameterError
from lbrtrack.identification.response import zoh_response
from lbrtrack.identification.spectra import ResponseSet
from lbrtrack.model import PAPER_A1, JointParams

__all__ = [
    "DEFAULT_DELAYS",
    "PARAMETER_NAMES",
    "DatasetResidual",
    "Estimate",
    "FitResult",
    "fit_fixed",
    "fit_free",
    "fit_joint",
    "fit_subset",
    "residual_report",
]


#: Every fittable parameter, in the order of the fit vector.
PARAMETER_NAMES: tuple[str, ...] = ("Jc", "bc", "Jl", "bl", "K", "Jl_fixed", "Ke")
_FREE_SPACE = ("Jc", "bc", "Jl", "bl", "K")
_CLAMPED = ("Jc", "bc", "bl", "K", "Jl_fixed", "Ke")
#: Default candidate whole-sample delays of the measurements (samples).
DEFAULT_DELAYS: tuple[int, ...] = (0, 1, 2, 3)
_COHERENCE_CAP = 0.9999
_Z95 = 1.959963984540054
_ROBUST = 1.4826  # median |r| -> standard deviation for Gaussian residuals


@dataclass(frozen=True, slots=True)
class Estimate:
    """One fitted parameter: ``value`` with a 95 % interval ``[low, high]`` (same unit)."""

    value: float
    low: float
    high: float
    fitted: bool = True

    @property
    def relative_std(self) -> float:
        """Standard deviation of ``ln(value)`` (~ relative standard deviation)."""
        if self.value <= 0 or self.high <= 0:
            return math.inf
        return math.log(self.high / self.value) / _Z95

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "ci95": [self.low, self.high], "fitted": self.fitted}


@dataclass(frozen=True)
class DatasetResidual:
    """Fit quality on one measured response: RMS error of magnitude (dB) and phase (deg)."""

    environment: str
    output: str
    n_bins: int
    magnitude_db_rms: float
    phase_deg_rms: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "environment": self.environment,
            "output": self.output,
            "n_bins": self.n_bins,
            "magnitude_db_rms": self.magnitude_db_rms,
            "phase_deg_rms": self.phase_deg_rms,
        }


@dataclass(frozen=True)
class FitResult:
    """A parametric fit: parameters, 95 % intervals, delay and residuals.

    Attributes:
        params: the fitted :class:`JointParams` (unfitted entries taken from the start).
        estimates: per parameter name, its :class:`Estimate` (fitted ones and fixed ones).
        delay: the whole-sample measurement delay chosen, samples.
        cost: final ``0.5 sum r^2``.
        residuals: fit quality per measured response.
        success: whether the optimiser reported convergence.
        message: the optimiser's message.
    """

    params: JointParams
    estimates: dict[str, Estimate]
    delay: int
    cost: float
    residuals: list[DatasetResidual] = field(default_factory=list)
    success: bool = True
    message: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary: values (SI), intervals, delay, residuals."""
        out: dict[str, Any] = {name: est.value for name, est in self.estimates.items()}
        out["ci95"] = {name: [e.low, e.high] for name, e in self.estimates.items() if e.fitted}
        out["delay_samples"] = self.delay
        out["residuals"] = [r.as_dict() for r in self.residuals]
        out["cost"] = self.cost
        out["converged"] = self.success
        return out


def _weights(coherence: np.ndarray) -> np.ndarray:
    g = np.minimum(coherence, _COHERENCE_CAP)
    return np.sqrt(g / (1.0 - g))


def _params_from(values: dict[str, float], base: JointParams) -> JointParams:
    return replace(base, **values)


class _Problem:
    """Residuals of a set of (ResponseSet, environment) for a chosen list of free parameters."""

    def __init__(
        self,
        data: Sequence[tuple[ResponseSet, str]],
        names: Sequence[str],
        base: JointParams,
    ) -> None:
        self.data = list(data)
        self.names = list(names)
        self.base = base
        self.weights = [
            (_weights(rs.theta.coherence), _weights(rs.tau.coherence)) for rs, _ in self.data
        ]
        self.m = 2 * sum(len(rs.theta.f_hz) + len(rs.tau.f_hz) for rs, _ in self.data)
        self.hann = any(rs.window == "hann" for rs, _ in self.data)
        self.delay = 0
        self.grids = []
        for rs, _ in self.data:
            grid = np.union1d(rs.theta.f_hz, rs.tau.f_hz)
            self.grids.append(
                (grid, np.searchsorted(grid, rs.theta.f_hz), np.searchsorted(grid, rs.tau.f_hz))
            )

    def params(self, x: np.ndarray) -> JointParams:
        return _params_from(dict(zip(self.names, np.exp(x).tolist(), strict=True)), self.base)

    def log_ratios(self, params: JointParams) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        for (rs, env), (grid, i_th, i_ta) in zip(self.data, self.grids, strict=True):
            model = zoh_response(params, grid, rs.dt, env, self.delay)
            out.append((np.log(rs.theta.H / model[0, i_th]), np.log(rs.tau.H / model[1, i_ta])))
        return out

    def residuals(self, x: np.ndarray) -> np.ndarray:
        try:
            params = self.params(x)
        except ParameterError:
            return np.full(self.m, 1e6)
        parts = []
        for (lr_th, lr_ta), (w_th, w_ta) in zip(self.log_ratios(params), self.weights, strict=True):
            for lr, w in ((lr_th, w_th), (lr_ta, w_ta)):
                parts.append(w * lr.real)
                parts.append(w * lr.imag)
        r = np.concatenate(parts)
        return np.where(np.isfinite(r), r, 1e6)


def _score(sol) -> float:
    """Robust size of a solution's residuals (median absolute), used to compare candidates."""
    return float(np.median(np.abs(sol.fun)))


def _solve(problem: _Problem, x0: np.ndarray, max_nfev: int = 200):
    return least_squares(
        problem.residuals, x0, method="lm", x_scale=1.0, max_nfev=max_nfev, xtol=1e-10
    )


def _fit(
    data: Sequence[tuple[ResponseSet, str]],
    names: Sequence[str],
    start: JointParams,
    delays: Sequence[int],
) -> FitResult:
    problem = _Problem(data, names, start)
    x_start = np.log([getattr(start, n) for n in names])
    best = None
    # Restarts: the start, then the stiffness and inertias scaled (the resonance moves most).
    scalings = [np.zeros(len(names))]
    for factor in (0.6, 1.6):
        s = np.zeros(len(names))
        for i, n in enumerate(names):
            if n in ("K", "Ke"):
                s[i] = math.log(factor)
            if n in ("Jc", "Jl", "Jl_fixed"):
                s[i] = -math.log(factor) / 2
        scalings.append(s)
    for delay in delays:
        problem.delay = delay
        sol = _solve(problem, x_start, max_nfev=40)
        if best is None or _score(sol) < _score(best[0]):
            best = (sol, delay)
    assert best is not None
    problem.delay = best[1]
    for s in scalings[1:]:
        sol = _solve(problem, x_start + s, max_nfev=40)
        if _score(sol) < _score(best[0]):
            best = (sol, best[1])
    sol = _solve(problem, best[0].x)
    if _score(best[0]) < _score(sol):
        sol = best[0]
    # robust refinement: bins distorted by nonlinear effects (ripple, friction) lose weight
    scale = max(_ROBUST * float(np.median(np.abs(sol.fun))), 1e-12)
    sol = least_squares(
        problem.residuals, sol.x, method="trf", loss="soft_l1", f_scale=scale, max_nfev=100
    )
    params = problem.params(sol.x)
    dof = max(problem.m - len(names), 1)
    s2 = float(np.sum(sol.fun**2)) / dof * (1.5 if problem.hann else 1.0)
    try:
        cov = s2 * np.linalg.inv(sol.jac.T @ sol.jac)
        sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        sigma = np.full(len(names), np.inf)
    estimates: dict[str, Estimate] = {}
    for name in PARAMETER_NAMES:
        value = getattr(params, name)
        if value is None:
            continue
        if name in names:
            sd = min(float(sigma[names.index(name)]), 50.0)  # an unidentifiable one: huge
            estimates[name] = Estimate(
                value, value * math.exp(-_Z95 * sd), value * math.exp(_Z95 * sd)
            )
        else:
            estimates[name] = Estimate(value, value, value, fitted=False)
    return FitResult(
        params=replace(params, name="identified"),
        estimates=estimates,
        delay=best[1],
        cost=float(0.5 * np.sum(sol.fun**2)),
        residuals=residual_report(params, data, best[1]),
        success=bool(sol.success),
        message=str(sol.message),
    )


def residual_report(
    params: JointParams, data: Sequence[tuple[ResponseSet, str]], delay: int = 0
) -> list[DatasetResidual]:
    """RMS magnitude (dB) and phase (deg) error of ``params`` on each measured response."""
    out = []
    for rs, env in data:
        for fr, row in ((rs.theta, 0), (rs.tau, 1)):
            lr = np.log(fr.H / zoh_response(params, fr.f_hz, rs.dt, env, delay)[row])
            out.append(
                DatasetResidual(
                    environment=str(env),
                    output=fr.output,
                    n_bins=len(fr.f_hz),
                    magnitude_db_rms=float(np.sqrt(np.mean((20 / math.log(10) * lr.real) ** 2))),
                    phase_deg_rms=float(np.sqrt(np.mean(np.degrees(lr.imag) ** 2))),
                )
            )
    return out


def _check_env(rs: ResponseSet, expected: str, role: str) -> None:
    if not isinstance(rs, ResponseSet):
        raise LogError(f"{role}: expected a ResponseSet from estimate_responses()")
    if rs.environment not in ("", expected):
        raise LogError(
            f"{rs.source}: recorded in environment '{rs.environment}', used as the {role} log"
            f" (expected '{expected}')"
        )


def fit_free(
    free: ResponseSet, start: JointParams | None = None, delays: Sequence[int] = DEFAULT_DELAYS
) -> FitResult:
    """Fit ``Jc, bc, Jl, bl, K`` to the free-space pair (Table I ``H_free``)."""
    _check_env(free, "free", "free-space")
    return _fit([(free, "free")], _FREE_SPACE, start or PAPER_A1, delays)


def fit_subset(
    free: ResponseSet,
    start: JointParams,
    names: Sequence[str],
    delays: Sequence[int] = DEFAULT_DELAYS,
) -> FitResult:
    """Fit only ``names`` (a subset of ``Jc, bc, Jl, bl, K``) to the free-space pair, the other
    parameters held at ``start``'s (a prior known from elsewhere: a link inertia from the rigid
    model, ``lbrtrack.identification.arm``); ``delays``: the whole-sample delays searched."""
    _check_env(free, "free", "free-space")
    bad = [n for n in names if n not in _FREE_SPACE]
    if not names or bad or len(set(names)) != len(names):
        raise ParameterError(
            f"fit_subset: names must be distinct ones of {_FREE_SPACE}, got {names}"
        )
    return _fit([(free, "free")], tuple(names), start, delays)


def fit_fixed(
    fixed: ResponseSet,
    base: JointParams,
    ke: float | None = None,
    delays: Sequence[int] = DEFAULT_DELAYS,
) -> FitResult:
    """Fit ``Jl_fixed`` (and ``Ke`` unless given, N m/rad) to the clamped pair, the rest fixed."""
    _check_env(fixed, "fixed", "clamped")
    start = _clamped_start(base, ke)
    names = ["Jl_fixed"] + ([] if ke is not None else ["Ke"])
    return _fit([(fixed, "fixed")], names, start, delays)


def fit_joint(
    free: ResponseSet,
    fixed: ResponseSet,
    start: JointParams | None = None,
    ke: float | None = None,
    delays: Sequence[int] = DEFAULT_DELAYS,
) -> FitResult:
    """Fit both cases together: shared ``Jc, bc, bl, K``; ``Jl`` free, ``Jl_fixed`` (+``Ke``)."""
    _check_env(free, "free", "free-space")
    _check_env(fixed, "fixed", "clamped")
    base = start or PAPER_A1
    first = fit_free(free, base, delays)
    seeded = _clamped_start(first.params, ke)
    names = list(_FREE_SPACE) + ["Jl_fixed"] + ([] if ke is not None else ["Ke"])
    return _fit([(free, "free"), (fixed, "fixed")], names, seeded, (first.delay,))


def _clamped_start(base: JointParams, ke: float | None) -> JointParams:
    if ke is not None and (not math.isfinite(ke) or ke <= 0):
        raise ParameterError(f"Ke must be a positive stiffness in N m/rad, got {ke!r}")
    jl_fixed = base.Jl_fixed if base.Jl_fixed is not None else PAPER_A1.Jl_fixed
    ke_start = ke if ke is not None else (base.Ke if base.Ke is not None else PAPER_A1.Ke)
    return replace(base, Jl_fixed=jl_fixed, Ke=ke_start)
