"""From logs to a parameter file: the whole of Sec. IV in one call (used by ``lbrtrack identify``).

``identify_logs(free_log)`` estimates the free-space responses, fits ``Jc, bc, Jl, bl, K``;
with a clamped log it fits the paper's ``Jl* = Jl_fixed`` and ``Ke`` (given or fitted) to it
with the free-space ``Jc, bc, bl, K`` held (default), or, with ``joint=True``, both cases
together with shared ``Jc, bc, bl, K``. The separate fit is the default because the clamped
responses constrain the shared parameters poorly and, with friction and ripple, pull them off
(simulator, paper non-idealities: ``Jl``/``K`` errors grow from ~2 % to ~4 % in a joint fit);
with a torque-step log it fits the friction curve (Fig. 4). :func:`save_identified` writes the
parameter file every command accepts, with ``[friction]`` and ``[identification]`` tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lbrtrack.errors import LogError
from lbrtrack.identification.fit import FitResult, fit_fixed, fit_free, fit_joint
from lbrtrack.identification.friction import FrictionFit, fit_friction, steady_state_points
from lbrtrack.identification.spectra import ResponseSet, estimate_responses
from lbrtrack.identification.validate import ValidationReport, validate_added_inertia
from lbrtrack.model import PAPER_A1, JointParams, save_params
from lbrtrack.recording import Log

#: Default analysis band, Hz (the default chirp sweeps 0.5-50 Hz).
DEFAULT_BAND_HZ: tuple[float, float] = (0.5, 50.0)


@dataclass(frozen=True)
class Identification:
    """Everything one identification produced.

    Attributes:
        fit: the final fit (free space, plus the clamped parameters when a clamped log was given).
        free: the free-space responses.
        fixed: the clamped responses, or None.
        friction: the friction fit, or None.
        validation: the added-inertia prediction error, or None.
    """

    fit: FitResult
    free: ResponseSet
    fixed: ResponseSet | None = None
    friction: FrictionFit | None = None
    validation: ValidationReport | None = None

    @property
    def params(self) -> JointParams:
        return self.fit.params

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: ``Jc, bc, Jl, bl, K`` (+``Jl_fixed, Ke``) in SI, ``ci95``, residuals..."""
        out = self.fit.as_dict()
        if self.fixed is None:
            out.pop("Jl_fixed", None)
            out.pop("Ke", None)
        out["band_hz"] = list(self.free.band_hz)
        out["bins"] = {"free": [len(self.free.theta.f_hz), len(self.free.tau.f_hz)]}
        if self.fixed is not None:
            out["bins"]["fixed"] = [len(self.fixed.theta.f_hz), len(self.fixed.tau.f_hz)]
        if self.friction is not None:
            out["friction"] = self.friction.as_dict()
        if self.validation is not None:
            out["validation"] = self.validation.as_dict()
        return out


def identify_logs(
    free_log: Log,
    fixed_log: Log | None = None,
    steps_log: Log | None = None,
    ke: float | None = None,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    fixed_band_hz: tuple[float, float] | None = None,
    min_coherence: float = 0.8,
    start: JointParams | None = None,
    joint: bool = False,
    added_log: Log | None = None,
    added_inertia: float = 3.09,
) -> Identification:
    """Identify the joint from a free-space chirp log and optional clamped / step logs.

    ``added_log``: a free-space chirp with ``added_inertia`` kg m^2 on the link; the identified
    parameters predict it (nothing refitted) and :attr:`Identification.validation` reports the
    error.
    """
    start = start or PAPER_A1
    free = estimate_responses(free_log, band_hz, min_coherence=min_coherence)
    fit = fit_free(free, start)
    fixed = None
    if fixed_log is not None:
        fixed = estimate_responses(fixed_log, fixed_band_hz or band_hz, min_coherence=min_coherence)
        if not joint:
            clamped = fit_fixed(fixed, fit.params, ke=ke)
            estimates = {**fit.estimates, **{k: clamped.estimates[k] for k in ("Jl_fixed", "Ke")}}
            fit = FitResult(
                params=clamped.params,
                estimates=estimates,
                delay=fit.delay,
                cost=fit.cost + clamped.cost,
                residuals=fit.residuals + clamped.residuals,
                success=fit.success and clamped.success,
                message=f"free: {fit.message}; clamped: {clamped.message}",
            )
        else:
            fit = fit_joint(free, fixed, fit.params, ke=ke)
    friction = None
    if steps_log is not None:
        points = steady_state_points(steps_log, link_inertia=fit.params.Jl)
        try:
            friction = fit_friction(points)
        except LogError as exc:
            raise LogError(f"{steps_log.source}: {exc}") from None
    validation = None
    if added_log is not None:
        measured = estimate_responses(added_log, band_hz, min_coherence=min_coherence)
        validation = validate_added_inertia(fit.params, measured, added_inertia, fit.delay)
    return Identification(fit=fit, free=free, fixed=fixed, friction=friction, validation=validation)


def save_identified(result: Identification, path: str | Path) -> None:
    """Write the parameter file: ``[joint]``, ``[friction]`` (if fitted), ``[identification]``."""
    params = result.params
    if result.fixed is None:
        from dataclasses import replace

        params = replace(params, Jl_fixed=None, Ke=None)
    info: dict[str, Any] = {
        "delay_samples": result.fit.delay,
        "band_hz": list(result.free.band_hz),
        "source_free": result.free.source,
        "ci95": {k: [e.low, e.high] for k, e in result.fit.estimates.items() if e.fitted},
        "residual_db_rms": {
            f"{r.environment}_{r.output}": r.magnitude_db_rms for r in result.fit.residuals
        },
    }
    if result.fixed is not None:
        info["source_fixed"] = result.fixed.source
    extra: dict[str, dict[str, Any]] = {"identification": info}
    if result.friction is not None:
        extra["friction"] = {
            **result.friction.curve.as_dict(),
            "torque_offset": result.friction.torque_offset,
        }
    save_params(params, path, extra=extra)
