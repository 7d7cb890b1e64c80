"""From logs to a parameter file: the whole of Sec. IV in one call (used by ``lbrtrack identify``).

``identify_logs(free_log)`` estimates the free-space responses, fits ``Jc, bc, Jl, bl, K``;
with a clamped log it fits the paper's ``Jl* = Jl_fixed`` and ``Ke`` (given or fitted) to it
with the free-space ``Jc, bc, bl, K`` held (default), or, with ``joint=True``, both cases
together with shared ``Jc, bc, bl, K``. The separate fit is the default because the clamped
responses constrain the shared parameters poorly and, with friction and ripple, pull them off
(simulator, paper non-idealities: ``Jl``/``K`` errors grow from ~2 % to ~4 % in a joint fit);
with a torque-step log it fits the friction curve (Fig. 4). :func:`save_identified` writes the
parameter file every command accepts, with ``[friction]`` and ``[identification]`` tables.

After the frequency-domain fit the free-space log is refined in the time domain
(:mod:`.greybox`: Table I plus motor- and link-side Coulomb/Stribeck friction, ripple, delay;
``greybox=False`` skips it) and :mod:`.nonlinearity` reports how nonlinear the log was. The
refined ``Jc, bc, Jl, bl, K`` replace the linear ones unless every fitted nonlinear torque is
below :data:`NEGLIGIBLE_SHARE` of the command's RMS (then the joint is linear within what the log
resolves and the frequency-domain fit, the more efficient estimator for a linear joint, is
kept); the refined friction and ripple are reported either way. The clamped fit starts from the
final free-space parameters. The file then also has ``[motor_friction]`` (referred to
``tau_d``) and ``[ripple]`` tables.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.errors import LogError, ParameterError
from lbrtrack.identification.fit import (
    FitResult,
    fit_fixed,
    fit_free,
    fit_joint,
    residual_report,
)
from lbrtrack.identification.friction import FrictionFit, fit_friction, steady_state_points
from lbrtrack.identification.greybox import (
    GreyBoxFit,
    GreyBoxOptions,
    check_plausible_fit,
    fit_greybox,
    linear_vector,
    vector,
)
from lbrtrack.identification.nonlinearity import NonlinearityReport, assess_nonlinearity
from lbrtrack.identification.spectra import ResponseSet, estimate_responses
from lbrtrack.identification.validate import ValidationReport, validate_added_inertia
from lbrtrack.model import PAPER_A1, JointParams, save_params
from lbrtrack.recording import Log

__all__ = [
    "DEFAULT_BAND_HZ",
    "NEGLIGIBLE_SHARE",
    "Identification",
    "IdentificationOptions",
    "IllDeterminedWarning",
    "identify_logs",
    "save_identified",
]


#: Nonlinear torques below this share of the command's RMS leave the linear fit in place.
NEGLIGIBLE_SHARE = 0.01
#: Default analysis band, Hz (the default chirp sweeps 0.5-50 Hz).
DEFAULT_BAND_HZ: tuple[float, float] = (0.5, 50.0)


@dataclass(frozen=True)
class IdentificationOptions:
    """How :func:`identify_logs` analyses and fits its logs (immutable; checked when made).

    Attributes:
        ke: clamped environment stiffness ``Ke``, N m/rad, held in the clamped fit; None fits it.
        band_hz: analysis band ``(f_lo, f_hi)`` of the free-space (and added-inertia) log, Hz,
            ``0 < f_lo < f_hi`` (the upper edge is checked against each log's Nyquist frequency).
        fixed_band_hz: band of the clamped log, Hz; None uses ``band_hz``.
        min_coherence: coherence (dimensionless, in [0, 1)) below which frequency bins are
            excluded.
        start: start of the fit (None: the paper's A1, ``PAPER_A1``).
        joint: fit the free and clamped logs together with shared ``Jc, bc, bl, K`` (default:
            the clamped log fitted beside the free-space fit, module docstring).
        added_inertia: link inertia added in the added-inertia log, kg m^2 (> 0).
        greybox: refine the free-space fit in the time domain (module docstring).
        greybox_options: the refinement's options (None: :class:`GreyBoxOptions` defaults).
    """

    ke: float | None = None
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ
    fixed_band_hz: tuple[float, float] | None = None
    min_coherence: float = 0.8
    start: JointParams | None = None
    joint: bool = False
    added_inertia: float = 3.09
    greybox: bool = True
    greybox_options: GreyBoxOptions | None = None

    def __post_init__(self) -> None:
        if self.ke is not None and (not math.isfinite(self.ke) or self.ke <= 0):
            raise ParameterError(
                f"IdentificationOptions: ke must be a positive stiffness in N m/rad or None,"
                f" got {self.ke!r}"
            )
        _check_band("band_hz", self.band_hz)
        if self.fixed_band_hz is not None:
            _check_band("fixed_band_hz", self.fixed_band_hz)
        if not 0.0 <= self.min_coherence < 1.0:
            raise ParameterError(
                "IdentificationOptions: min_coherence must be in [0, 1), got"
                f" {self.min_coherence!r}"
            )
        if not math.isfinite(self.added_inertia) or self.added_inertia <= 0:
            raise ParameterError(
                "IdentificationOptions: added_inertia must be a positive inertia in kg m^2, got"
                f" {self.added_inertia!r}"
            )


def _check_band(name: str, band: tuple[float, float]) -> None:
    """Refuse a band that is not two finite frequencies ``0 < f_lo < f_hi`` in Hz."""
    try:
        lo, hi = (float(f) for f in band)
    except (TypeError, ValueError):
        raise ParameterError(
            f"IdentificationOptions: {name} must be two frequencies (f_lo, f_hi) in Hz,"
            f" got {band!r}"
        ) from None
    if not (0.0 < lo < hi < math.inf):
        raise ParameterError(
            f"IdentificationOptions: {name} must satisfy 0 < f_lo < f_hi (Hz), got {band!r}"
        )


@dataclass(frozen=True)
class Identification:
    """Everything one identification produced.

    Attributes:
        fit: the final fit (free space, plus the clamped parameters when a clamped log was given).
        free: the free-space responses.
        fixed: the clamped responses, or None.
        friction: the friction fit, or None.
        validation: the added-inertia prediction error, or None.
        greybox: the time-domain refinement, or None.
        linear: the frequency-domain free-space fit (before the refinement).
        nonlinearity: the nonlinearity assessment, or None.
        refined: True when the refined parameters replaced the linear ones.
    """

    fit: FitResult
    free: ResponseSet
    fixed: ResponseSet | None = None
    friction: FrictionFit | None = None
    validation: ValidationReport | None = None
    greybox: GreyBoxFit | None = None
    linear: FitResult | None = None
    nonlinearity: NonlinearityReport | None = None
    refined: bool = False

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
        friction: dict[str, Any] = {}
        if self.friction is not None:
            friction.update(self.friction.as_dict())
        if self.greybox is not None:
            friction.update(self.greybox.friction_dict())
            out["ripple"] = self.greybox.ripple_dict()
            gb = self.greybox
            out["refinement"] = {
                "applied": self.refined,
                "segments": gb.segments,
                "evaluations": gb.nfev,
                "rms_start": {"theta_m": gb.rms_start[0], "tau_J": gb.rms_start[1]},
                "rms_final": {"theta_m": gb.rms_final[0], "tau_J": gb.rms_final[1]},
                "converged": gb.success,
                "model_selection": gb.selection_dict(),
            }
        if friction:
            out["friction"] = friction
        if self.linear is not None and self.greybox is not None:
            linear = {k: e for k, e in self.linear.estimates.items() if k in _FREE}
            out["linear_fit"] = {k: e.value for k, e in linear.items()}
            out["linear_fit"]["ci95"] = {k: [e.low, e.high] for k, e in linear.items()}
        if self.nonlinearity is not None:
            out["nonlinearity"] = self.nonlinearity.as_dict()
        if self.validation is not None:
            out["validation"] = self.validation.as_dict()
        return out


def identify_logs(
    free_log: Log,
    fixed_log: Log | None = None,
    steps_log: Log | None = None,
    *,
    added_log: Log | None = None,
    options: IdentificationOptions | None = None,
) -> Identification:
    """Identify the joint from a free-space chirp log and optional clamped / step logs.

    ``free_log``: the free-space chirp (Sec. IV); ``fixed_log``: a chirp with the flange clamped
    (fits ``Jl_fixed`` and ``Ke``); ``steps_log``: torque steps for the friction curve (Fig. 4);
    ``added_log``: a free-space chirp with ``options.added_inertia`` kg m^2 on the link, which
    the identified parameters predict (nothing refitted) and :attr:`Identification.validation`
    reports the error of. ``options``: the band, coherence threshold, start, fit choices and
    refinement (:class:`IdentificationOptions`; None: its defaults).
    """
    o = options if options is not None else IdentificationOptions()
    ke, band_hz, min_coherence, joint = o.ke, o.band_hz, o.min_coherence, o.joint
    start = o.start or PAPER_A1
    free = estimate_responses(free_log, band_hz, min_coherence=min_coherence)
    fit = _plausible(fit_free(free, start), free_log)
    linear = fit
    refinement = None
    report = None
    refined = False
    if o.greybox:
        refinement = fit_greybox(free_log, fit.params, fit.delay, o.greybox_options)
        e = refinement.estimates
        nonlinear = [
            e["link_coulomb"].value + e["link_stribeck"].value,
            e["motor_coulomb"].value + e["motor_stribeck"].value,
            e["ripple_amplitude"].value,
        ]
        rms_cmd = float(np.sqrt(np.mean(np.square(free_log.tau_d - np.mean(free_log.tau_d)))))
        refined = max(nonlinear) > NEGLIGIBLE_SHARE * rms_cmd
        report = assess_nonlinearity(
            free_log,
            free,
            fit.params,
            refinement.params,
            fit.delay,
            link_friction_torque=nonlinear[0],
            motor_friction_torque=nonlinear[1],
            models=(vector(refinement), linear_vector(fit.params, refinement.torque_offset)),
        )
        if refined:
            fit = _refined_fit(fit, refinement, free)
    fixed = None
    if fixed_log is not None:
        fixed = estimate_responses(
            fixed_log, o.fixed_band_hz or band_hz, min_coherence=min_coherence
        )
        if not joint:
            # the clamped responses are a best linear approximation like the free ones: they are
            # fitted beside the free-space linear fit (the refined, friction-free bl and K made
            # Jl_fixed collapse to ~1e-7 kg m^2 on a log with the paper's friction)
            clamped = fit_fixed(fixed, linear.params, ke=ke)
            estimates = {**fit.estimates, **{k: clamped.estimates[k] for k in ("Jl_fixed", "Ke")}}
            _warn_ill_determined(estimates, ("Jl_fixed", "Ke"), fixed_log.source)
            fit = FitResult(
                params=replace(fit.params, Jl_fixed=clamped.params.Jl_fixed, Ke=clamped.params.Ke),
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
        validation = validate_added_inertia(fit.params, measured, o.added_inertia, fit.delay)
    return Identification(
        fit=fit,
        free=free,
        fixed=fixed,
        friction=friction,
        validation=validation,
        greybox=refinement,
        linear=linear,
        nonlinearity=report,
        refined=refined,
    )


_FREE = ("Jc", "bc", "Jl", "bl", "K")


def _plausible(fit: FitResult, log: Log) -> FitResult:
    """``fit`` when its parameters are physically plausible, else :class:`FitError` (exit 1)."""
    check_plausible_fit(fit.params, log)
    return fit


def _refined_fit(linear: FitResult, refinement: GreyBoxFit, free: ResponseSet) -> FitResult:
    """The linear fit with ``Jc, bc, Jl, bl, K`` and their intervals from the refinement."""
    estimates = dict(linear.estimates)
    for k in _FREE:
        estimates[k] = refinement.estimates[k]
    params = replace(linear.params, **{k: refinement.estimates[k].value for k in _FREE})
    return FitResult(
        params=params,
        estimates=estimates,
        delay=linear.delay,
        cost=linear.cost,
        residuals=residual_report(params, [(free, "free")], linear.delay),
        success=linear.success and refinement.success,
        message=f"{linear.message}; grey-box: {refinement.message}",
    )


def save_identified(result: Identification, path: str | Path) -> None:
    """Write the parameter file: ``[joint]``, ``[friction]`` (if fitted), ``[identification]``
    (the logs it came from relative to the file's folder)."""
    from lbrtrack.recording.provenance import relative_path

    params = result.params
    if result.fixed is None:
        params = replace(params, Jl_fixed=None, Ke=None)
    info: dict[str, Any] = {
        "delay_samples": result.fit.delay,
        "band_hz": list(result.free.band_hz),
        "source_free": relative_path(result.free.source, path),  # beside the file: movable
        "ci95": {k: [e.low, e.high] for k, e in result.fit.estimates.items() if e.fitted},
        "residual_db_rms": {
            f"{r.environment}_{r.output}": r.magnitude_db_rms for r in result.fit.residuals
        },
    }
    if result.fixed is not None:
        info["source_fixed"] = relative_path(result.fixed.source, path)
    extra: dict[str, dict[str, Any]] = {"identification": info}
    if result.friction is not None:
        extra["friction"] = {
            **result.friction.curve.as_dict(),
            "torque_offset": result.friction.torque_offset,
        }
    gb = result.greybox
    if gb is not None:
        if "friction" not in extra:
            extra["friction"] = {**gb.link_friction.as_dict(), "torque_offset": gb.torque_offset}
        extra["motor_friction"] = gb.motor_friction.as_dict()
        ripple = gb.ripple_table()
        if ripple is not None:
            extra["ripple"] = ripple
        info["greybox"] = {
            "applied": result.refined,
            "ci95": {k: [e.low, e.high] for k, e in gb.estimates.items() if e.fitted},
            "rms_final_tau_J": gb.rms_final[1],
            "motor_friction_model": gb.motor_model.value,
            "motor_stribeck_exponent": gb.motor_stribeck_exponent,
            "link_friction_model": gb.link_model.value,
        }
    save_params(params, path, extra=extra)


class IllDeterminedWarning(UserWarning):
    """A fitted parameter whose 95 % interval spans more than a decade: the log hardly
    determines it (a friction-dominated clamped log, a chirp too small for the joint)."""


def _warn_ill_determined(estimates: dict[str, Any], keys: tuple[str, ...], source: str) -> None:
    for key in keys:
        est = estimates.get(key)
        if est is None or not (est.low > 0 and est.high > 0):
            continue
        if est.high / est.low > 10.0 or est.value < est.low or est.value > est.high:
            warnings.warn(
                f"{source}: {key} = {est.value:.4g} is ill-determined (95 % interval"
                f" [{est.low:.4g}, {est.high:.4g}]); the clamped log is dominated by friction or"
                " noise: a larger chirp amplitude, or the joint fit (--joint), determines it",
                IllDeterminedWarning,
                stacklevel=3,
            )
