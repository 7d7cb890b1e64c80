"""The kind of an identification log, recognised from its signals (not from its name).

Each identification command needs one kind of experiment: the frequency-response fit
(``identify FREE.csv``, ``--fixed``, ``--added``) a chirp, the friction curve (``--steps``) the
settled runs of torque steps, the ripple fit (``--ripple``) slow motion at near-constant torque
(steps, ramps or tracking logs). A log of another kind fits to numbers that look like a result
(the default ``excite steps`` log read as a chirp gave ``bc`` 2.9e8 N m s/rad and ``K`` 7.5e9
N m/rad for the paper's 56.5 and 18500, with exit status 0), so the commands check the
kind first (:func:`require_kind`) and refuse a log of a kind they cannot use, saying what to run.

:func:`classify_log` looks at the excitation ``u`` (the ``tau_exc`` column when present: the
excitation before the weak position loop; else the commanded torque ``tau_d``, N m):

- **step** (:attr:`LogKind.STEP`): ``u`` held (at least 95 % of the samples, :data:`FLAT_FRACTION`,
  change by at most 1e-6 of its range: a command constant to the last digit between jumps,
  :data:`FLAT_TOLERANCE`) at two or more distinct non-zero levels (``excite steps``, the Fig. 4
  friction experiment);
- **ramp** (:attr:`LogKind.RAMP`): ``u`` piecewise linear and changing most of the time (a
  torque ramp: at least half the samples moving and at least 95 % of the second differences
  below 1e-3 of the median change per sample, :data:`LINEAR_TOLERANCE`), or ``u`` one constant
  non-zero level while the motor position runs at constant velocity (``R^2`` of a line >= 0.99:
  a velocity ramp);
- **chirp** (:attr:`LogKind.CHIRP`): ``u`` less its 0.25 s moving mean (:data:`HIGH_PASS_S`: a
  weak loop's or a bias carrier's slow torque) oscillating with an instantaneous frequency
  (from half-periods between hysteresis zero crossings at 10 % of its 90th-percentile
  magnitude, Hz) whose 5th-95th percentiles span at least a factor 3 (:data:`MIN_SWEEP`), over
  at least 20 half-periods, changing smoothly from one half-period to the next (at least 80 %
  of consecutive ratios within 0.7-1.43; a periodic chirp's restarts are the exceptions);
- **unknown** (:attr:`LogKind.UNKNOWN`) otherwise (a tracking log, a multisine, one sinusoid).

A log of another known kind is refused by :func:`require_kind`; so is an unknown one unless the
caller accepts it (``identify --any-kind``: an excitation this module does not know, whose fit
the coherence and residual checks then judge; a tracking log given as a chirp fits to bc 1e-7).
Off the 1 kHz path; one pass over the log (a 40 s log: a few ms).
"""

from __future__ import annotations

import enum
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lbrtrack.errors import LogError
from lbrtrack.recording import Log

__all__ = [
    "FLAT_FRACTION",
    "MIN_SWEEP",
    "LogClassification",
    "LogKind",
    "LogKindError",
    "classify_log",
    "require_kind",
]

#: Share of samples a piecewise-constant (step) or piecewise-linear (ramp) command keeps.
FLAT_FRACTION = 0.95
#: Change per sample (relative to the command's range) below which the command is held: a
#: step command is constant to the last digit between its jumps (a slow ramp is not).
FLAT_TOLERANCE = 1e-6
#: Second difference (relative to the median change per sample) below which a moving
#: command is linear (a ramp; a sinusoid bends everywhere but at its crests).
LINEAR_TOLERANCE = 1e-3
#: Window of the moving mean taken off the command before its zero crossings are found, s.
HIGH_PASS_S = 0.25
#: Relative change per sample (of the range) above which the command "jumped".
JUMP_TOLERANCE = 0.05
#: Smallest ratio of a chirp's highest to lowest instantaneous frequency (5th-95th percentile).
MIN_SWEEP = 3.0
#: Fewest half-periods of a chirp.
MIN_HALF_PERIODS = 20
#: Share of consecutive half-period ratios within [1/1.43, 1.43] of a smooth sweep.
SMOOTH_FRACTION = 0.8
#: R^2 of a line through the motor position of a velocity ramp.
RAMP_R2 = 0.99


class LogKind(enum.Enum):
    """What experiment a log records (its ``value`` is the name printed and in JSON)."""

    CHIRP = "chirp"
    STEP = "step"
    RAMP = "ramp"
    UNKNOWN = "unknown"


#: What each kind is recorded with (the command a refusal suggests).
RECORDED_BY: dict[LogKind, str] = {
    LogKind.CHIRP: "lbrtrack excite chirp",
    LogKind.STEP: "lbrtrack excite steps",
    LogKind.RAMP: "lbrtrack excite steps (constant-torque holds: the motor position ramps)",
}


@dataclass(frozen=True)
class LogClassification:
    """The kind of one log and the figures that decided it.

    Attributes:
        kind: the kind recognised.
        signal: the column classified (``tau_exc`` or ``tau_d``).
        flat_share: share of samples whose change is below :data:`FLAT_TOLERANCE` of the range.
        jumps: samples whose change exceeds :data:`JUMP_TOLERANCE` of the range.
        levels: distinct non-zero levels of a piecewise-constant command.
        sweep: ratio of the 95th to the 5th percentile of the instantaneous frequency (1 when
            there are too few half-periods).
        smooth_share: share of consecutive half-period ratios within the smooth band.
        half_periods: half-periods counted between hysteresis zero crossings.
        f_range_hz: 5th and 95th percentiles of the instantaneous frequency, Hz.
    """

    kind: LogKind
    signal: str
    flat_share: float
    jumps: int
    levels: int
    sweep: float
    smooth_share: float
    half_periods: int
    f_range_hz: tuple[float, float]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the kind's name and the figures."""
        return {
            "kind": self.kind.value,
            "signal": self.signal,
            "flat_share": self.flat_share,
            "jumps": self.jumps,
            "levels": self.levels,
            "sweep": self.sweep,
            "smooth_share": self.smooth_share,
            "half_periods": self.half_periods,
            "f_range_hz": list(self.f_range_hz),
        }


class LogKindError(LogError):
    """A log of a kind the command cannot use (exit status 2): ``source`` the file, ``found``
    and ``needed`` the kinds, ``instead`` what to run; :meth:`details` for the JSON error."""

    def __init__(
        self,
        message: str,
        *,
        source: str,
        found: LogKind,
        needed: tuple[LogKind, ...],
        instead: str,
    ) -> None:
        super().__init__(message)
        self.source = source
        self.found = found
        self.needed = needed
        self.instead = instead

    def details(self) -> dict[str, Any]:
        """The fields a ``--json`` error object carries beside its message."""
        return {
            "file": self.source,
            "kind_found": self.found.value,
            "kind_needed": [k.value for k in self.needed],
            "instead": self.instead,
        }


def _high_passed(u: np.ndarray, dt: float) -> np.ndarray:
    """``u`` less its moving mean over :data:`HIGH_PASS_S` (a weak loop's or a carrier's slow
    torque under a chirp moves its zero crossings, not its sweep above a few Hz)."""
    n = max(1, round(HIGH_PASS_S / dt))
    if n >= u.size:
        return u - np.mean(u)
    kernel = np.ones(n) / n
    return u - np.convolve(np.pad(u, (n // 2, n - 1 - n // 2), mode="edge"), kernel, "valid")


def _half_periods(u: np.ndarray, dt: float) -> np.ndarray:
    """Times between successive hysteresis crossings of ``u`` about zero, s."""
    level = 0.1 * float(np.percentile(np.abs(u), 90))
    if not level > 0.0:
        return np.zeros(0)
    state = np.where(u > level, 1, np.where(u < -level, -1, 0))
    idx = np.flatnonzero(state)
    if idx.size < 2:
        return np.zeros(0)
    signs = state[idx]
    changes = idx[1:][signs[1:] != signs[:-1]]
    return np.diff(changes) * dt


def _line_r2(y: np.ndarray) -> float:
    """R^2 of a straight line through ``y`` against its index (0 for a constant)."""
    x = np.arange(y.size, dtype=float)
    x -= x.mean()
    yc = y - y.mean()
    total = float(yc @ yc)
    if not total > 0.0:
        return 0.0
    slope = float(x @ yc) / float(x @ x)
    residual = yc - slope * x
    return 1.0 - float(residual @ residual) / total


def _kind(u: np.ndarray, theta_m: np.ndarray, span: float, jumps: int, levels: int) -> LogKind:
    """Step or ramp from the held and sloped shares of ``u`` (module doc); else UNKNOWN."""
    du = np.abs(np.diff(u))
    held = du <= FLAT_TOLERANCE * span
    if np.mean(held) >= FLAT_FRACTION:
        if levels >= 2:
            return LogKind.STEP
        if levels == 1 and _line_r2(theta_m) >= RAMP_R2:
            return LogKind.RAMP
        return LogKind.UNKNOWN
    moving = du[~held]
    if np.mean(~held) >= 0.5 and moving.size:
        d2u = np.abs(np.diff(u, 2))
        if np.mean(d2u <= LINEAR_TOLERANCE * float(np.median(moving))) >= FLAT_FRACTION:
            return LogKind.RAMP
    return LogKind.UNKNOWN


def classify_log(log: Log) -> LogClassification:
    """The kind of ``log`` from its excitation (``tau_exc``, else ``tau_d``) and ``theta_m``
    (module doc for the rules and thresholds)."""
    signal = "tau_exc" if "tau_exc" in log.columns else "tau_d"
    u = np.asarray(log.columns[signal], dtype=float)
    theta_m = np.asarray(log.theta_m, dtype=float)
    if u.size < 3:
        return _classified(LogKind.UNKNOWN, signal, 1.0, 0, 0, np.zeros(0))
    span = float(np.ptp(u))
    if not span > 0.0:  # one constant command: a velocity ramp when the motor runs steadily
        steady = u[0] != 0.0 and _line_r2(theta_m) >= RAMP_R2
        kind = LogKind.RAMP if steady else LogKind.UNKNOWN
        return _classified(kind, signal, 1.0, 0, int(u[0] != 0.0), np.zeros(0))
    du = np.abs(np.diff(u))
    flat_share = float(np.mean(du <= FLAT_TOLERANCE * span))
    jumps = int(np.count_nonzero(du > JUMP_TOLERANCE * span))
    levels = _levels(u, du <= FLAT_TOLERANCE * span, span)
    halves = _half_periods(_high_passed(u, log.dt), log.dt)
    kind = _kind(u, theta_m, span, jumps, levels)
    result = _classified(kind, signal, flat_share, jumps, levels, halves)
    if (
        kind is LogKind.UNKNOWN
        and result.half_periods >= MIN_HALF_PERIODS
        and result.sweep >= MIN_SWEEP
        and result.smooth_share >= SMOOTH_FRACTION
    ):
        return replace(result, kind=LogKind.CHIRP)
    return result


def _levels(u: np.ndarray, flat: np.ndarray, span: float) -> int:
    """Distinct non-zero values ``u`` holds on its flat samples (within 1 % of the range)."""
    held = u[1:][flat]
    held = held[np.abs(held) > JUMP_TOLERANCE * span]
    if held.size == 0:
        return 0
    bins = np.unique(np.round(held / (0.01 * span)))
    return int(bins.size)


def _classified(
    kind: LogKind,
    signal: str,
    flat_share: float,
    jumps: int,
    levels: int,
    halves: np.ndarray,
) -> LogClassification:
    """The classification record, with the frequency figures of ``halves`` (s)."""
    halves = halves[halves > 0.0]
    if halves.size >= 2:
        f = 0.5 / halves
        lo, hi = (float(v) for v in np.percentile(f, [5.0, 95.0]))
        ratio = halves[1:] / halves[:-1]
        smooth = float(np.mean((ratio > 1.0 / 1.43) & (ratio < 1.43)))
    else:
        lo = hi = 0.0
        smooth = 0.0
    return LogClassification(
        kind=kind,
        signal=signal,
        flat_share=flat_share,
        jumps=jumps,
        levels=levels,
        sweep=hi / lo if lo > 0.0 else 1.0,
        smooth_share=smooth,
        half_periods=int(halves.size),
        f_range_hz=(lo, hi),
    )


def require_kind(
    log: Log,
    needed: Iterable[LogKind],
    *,
    role: str,
    instead: dict[LogKind, str] | None = None,
    accept_unknown: bool = False,
) -> LogClassification:
    """The classification of ``log`` when its kind is one of ``needed`` (or unknown with
    ``accept_unknown``); else a :class:`LogKindError` in one line naming the file, the kind
    found, the kind needed and what to run instead (``instead[found]``, else how the needed
    kind is recorded).

    ``role`` names the log's place on the command line (``FREE.csv``, ``--steps``), so the
    message reads ``chirp.csv (--steps): a chirp log (recognised from tau_exc), not a step log
    (record one with lbrtrack excite steps); run instead: lbrtrack identify chirp.csv``.
    """
    wanted = tuple(needed)
    found = classify_log(log)
    if found.kind in wanted or (accept_unknown and found.kind is LogKind.UNKNOWN):
        return found
    names = " or ".join(k.value for k in wanted)
    recorded = "; ".join(RECORDED_BY[k] for k in wanted if k in RECORDED_BY)
    hint = (instead or {}).get(found.kind) or recorded
    what = (
        f"of no recognised kind ({found.signal} neither sweeps in frequency, holds levels"
        " nor ramps)"
        if found.kind is LogKind.UNKNOWN
        else f"a {found.kind.value} log (recognised from {found.signal})"
    )
    message = (
        f"{log.source} ({role}): {what}, not a {names} log (record one with {recorded});"
        f" run instead: {hint}"
    )
    raise LogKindError(message, source=log.source, found=found.kind, needed=wanted, instead=hint)
