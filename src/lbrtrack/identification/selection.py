"""Friction-model selection for the grey-box refinement: candidates and the information criterion.

Each side of the spring (motor, link) gets one of three nested friction models
(:class:`FrictionModel`)::

    VISCOUS   f(w) = 0                                   (the linear bc / bl carry the viscous part)
    COULOMB   f(w) = Fc tanh(w/eps)
    STRIBECK  f(w) = (Fc + Fx exp(-|w/vs|^p)) tanh(w/eps)   (vs fitted, not fixed; p = 2 on the
                                                          link, 8 on the motor: its stuck band)

The candidates are fitted on the *training* segments of a log and scored on the *held-back*
segments (interleaved one-second segments the fit never saw) by the Bayesian information
criterion with an effective sample count::

    BIC = n_eff ln(RSS / n) + k ln(n_eff)

``RSS`` is the sum of squared held-back residuals (each output divided by its robust scale, the
same for every candidate), ``n`` their count, ``k`` the candidate's free parameters and
``n_eff = n / tau`` with ``tau`` the residuals' integrated autocorrelation time (samples):
residuals of a one-kilohertz log are correlated over many samples, and counting them as
independent would make any extra term look supported. The lowest BIC among the candidates
whose every friction term is supported by its own fit (a level whose 95 % interval excludes
zero, a Stribeck velocity inside its bounds) wins; the report keeps every candidate's score so
that the runner-up's margin is visible.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "CandidateScore",
    "FrictionModel",
    "ModelSelection",
    "autocorrelation_time",
    "information_criterion",
]


class FrictionModel(enum.Enum):
    """A side's friction model (nested: each adds terms to the one before)."""

    VISCOUS = "viscous"
    COULOMB = "viscous+coulomb"
    STRIBECK = "viscous+coulomb+stribeck"

    def terms(self, side: str) -> tuple[str, ...]:
        """The fit-vector names this model frees on ``side`` (``"motor"`` or ``"link"``)."""
        if self is FrictionModel.VISCOUS:
            return ()
        if self is FrictionModel.COULOMB:
            return (f"{side}_coulomb",)
        return (f"{side}_coulomb", f"{side}_stribeck", f"{side}_stribeck_velocity")

    @property
    def label(self) -> str:
        return self.value


@dataclass(frozen=True)
class CandidateScore:
    """One candidate's held-back score.

    Attributes:
        motor, link: the candidate's friction models.
        bic: the criterion (lower is better).
        rms: RMS of the scaled held-back residuals (1: the robust scale).
        parameters: free parameters ``k``.
        unsupported: the candidate's friction terms its fit does not support (a level whose
            95 % interval reaches zero, a Stribeck velocity on its bound); such a candidate is
            chosen only when no candidate is fully supported.
    """

    motor: FrictionModel
    link: FrictionModel
    bic: float
    rms: float
    parameters: int
    unsupported: tuple[str, ...] = ()

    @property
    def supported(self) -> bool:
        return not self.unsupported

    @property
    def key(self) -> tuple[FrictionModel, FrictionModel]:
        return (self.motor, self.link)

    def as_dict(self) -> dict[str, Any]:
        return {
            "motor": self.motor.value,
            "link": self.link.value,
            "bic": self.bic,
            "rms_scaled": self.rms,
            "parameters": self.parameters,
            "supported": self.supported,
            "unsupported": list(self.unsupported),
        }


@dataclass(frozen=True)
class ModelSelection:
    """The chosen friction models and every candidate's score.

    Attributes:
        motor, link: the chosen models.
        scores: every candidate scored, best first (supported ones first, then by BIC).
        n: held-back residuals scored; ``n_eff``: their effective count.
        segments: held-back segments.
    """

    motor: FrictionModel
    link: FrictionModel
    scores: tuple[CandidateScore, ...]
    n: int
    n_eff: float
    segments: int

    @property
    def chosen(self) -> CandidateScore:
        return next(s for s in self.scores if s.key == (self.motor, self.link))

    @property
    def runner_up(self) -> CandidateScore | None:
        """The best candidate other than the chosen one (supported ones first, then by BIC:
        an unsupported runner-up may score lower than the chosen one)."""
        others = [s for s in self.scores if s.key != (self.motor, self.link)]
        return min(others, key=lambda s: (not s.supported, s.bic)) if others else None

    def as_dict(self) -> dict[str, Any]:
        runner = self.runner_up
        return {
            "criterion": "BIC on held-back segments",
            "motor": self.motor.value,
            "link": self.link.value,
            "bic": self.chosen.bic,
            "runner_up": None
            if runner is None
            else {**runner.as_dict(), "bic_margin": runner.bic - self.chosen.bic},
            "candidates": [s.as_dict() for s in self.scores],
            "held_back_segments": self.segments,
            "n": self.n,
            "n_eff": self.n_eff,
        }


def autocorrelation_time(residuals: np.ndarray) -> float:
    """Integrated autocorrelation time (samples) of ``residuals`` (L, S): one series per column.

    ``1 + 2 sum rho(lag)`` over the lags before the mean autocorrelation first drops below 0.05.
    """
    r = np.asarray(residuals, dtype=float)
    r = r - np.mean(r, axis=0, keepdims=True)
    length = r.shape[0]
    nfft = 1 << (2 * length - 1).bit_length()
    spec = np.fft.rfft(r, nfft, axis=0)
    acf = np.fft.irfft(np.abs(spec) ** 2, nfft, axis=0)[:length].mean(axis=1)
    if acf[0] <= 0.0:
        return 1.0
    rho = acf / acf[0]
    below = np.nonzero(rho < 0.05)[0]
    stop = int(below[0]) if len(below) else length
    return float(max(1.0, 1.0 + 2.0 * np.sum(rho[1:stop])))


def information_criterion(rss: float, n: int, k: int, n_eff: float) -> float:
    """``n_eff ln(rss / n) + k ln(n_eff)`` (module docstring); +inf for a non-finite ``rss``."""
    if not math.isfinite(rss) or rss <= 0.0 or n <= 0:
        return math.inf
    return n_eff * math.log(rss / n) + k * math.log(max(n_eff, 2.0))
