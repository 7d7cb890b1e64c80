"""Connection quality of the FRI link as the emulated robot sees it.

KUKA does not publish how the controller rates a connection; this emulator uses its own,
documented rule (docs/emulator.md). Every cycle whose reply is *due* yields one sample: a **hit**
when a valid command reflecting that cycle's monitoring message arrived before the cycle's deadline
(one send period after the message left), a **miss** otherwise (reply late, lost, malformed or
rejected). Over a sliding window of the last ``window`` samples the miss fraction ``m`` and the
current run of consecutive misses ``c`` give the quality:

=========  =====================================
EXCELLENT  m <= ``excellent_miss`` and c == 0
GOOD       m <= ``good_miss`` and c < ``good_run``
FAIR       m <= ``fair_miss`` and c < ``poor_run``
POOR       anything else, and until ``min_samples`` samples were seen
=========  =====================================

Defaults: window 100 samples, 1 % / 5 % / 20 %, runs 3 and 10, 20 samples to rate at all. At 1 ms
a client that stops answering is POOR after 10 ms; one that misses a reply now and then stays
EXCELLENT or GOOD.

The estimator is on the real-time path: a preallocated ring of 0/1 samples, integer counts, no
allocation per cycle.
"""

from __future__ import annotations

from dataclasses import dataclass

from lbrtrack.errors import ParameterError
from lbrtrack.fri.schema import ConnectionQuality

__all__ = ["ConnectionQuality", "QualityEstimator", "QualityThresholds"]


@dataclass(frozen=True, slots=True)
class QualityThresholds:
    """Thresholds of the quality rule (fractions are misses per due reply; runs are cycles)."""

    window: int = 100
    min_samples: int = 20
    excellent_miss: float = 0.01
    good_miss: float = 0.05
    fair_miss: float = 0.20
    good_run: int = 3
    poor_run: int = 10

    def __post_init__(self) -> None:
        where = "QualityThresholds"
        for key in ("window", "min_samples", "good_run", "poor_run"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"{where}: '{key}' must be an integer >= 1, got {value!r}")
        if self.min_samples > self.window:
            raise ParameterError(
                f"{where}: 'min_samples' ({self.min_samples}) must not exceed 'window'"
                f" ({self.window})"
            )
        if self.good_run > self.poor_run:
            raise ParameterError(f"{where}: 'good_run' must be <= 'poor_run'")
        fractions = (self.excellent_miss, self.good_miss, self.fair_miss)
        for key, value in zip(("excellent_miss", "good_miss", "fair_miss"), fractions, strict=True):
            if not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
                raise ParameterError(f"{where}: '{key}' must be in [0, 1], got {value!r}")
        if not fractions[0] <= fractions[1] <= fractions[2]:
            raise ParameterError(f"{where}: need excellent_miss <= good_miss <= fair_miss")


class QualityEstimator:
    """Sliding-window connection quality from per-cycle hit/miss samples (mutable run state)."""

    __slots__ = ("_count", "_index", "_misses", "_ring", "_run", "quality", "thresholds")

    def __init__(self, thresholds: QualityThresholds | None = None) -> None:
        self.thresholds = thresholds if thresholds is not None else QualityThresholds()
        self._ring = [0] * self.thresholds.window
        self.reset()

    def reset(self) -> None:
        """Forget every sample (a new session): quality POOR until ``min_samples`` are seen."""
        ring = self._ring
        for i in range(len(ring)):
            ring[i] = 0
        self._index = 0
        self._count = 0
        self._misses = 0
        self._run = 0
        self.quality = ConnectionQuality.POOR

    @property
    def miss_fraction(self) -> float:
        """Misses per sample over the current window (0 with no samples)."""
        return self._misses / self._count if self._count else 0.0

    @property
    def consecutive_misses(self) -> int:
        """Length of the current run of misses, cycles."""
        return self._run

    def add(self, hit: bool) -> ConnectionQuality:
        """Record one due reply (``hit`` = valid and on time) and return the new quality."""
        th = self.thresholds
        miss = 0 if hit else 1
        ring = self._ring
        i = self._index
        if self._count == th.window:
            self._misses -= ring[i]
        else:
            self._count += 1
        ring[i] = miss
        self._misses += miss
        i += 1
        self._index = 0 if i == th.window else i
        self._run = self._run + 1 if miss else 0
        self.quality = self._rate()
        return self.quality

    def _rate(self) -> ConnectionQuality:
        th = self.thresholds
        if self._count < th.min_samples:
            return ConnectionQuality.POOR
        m = self._misses / self._count
        run = self._run
        if m <= th.excellent_miss and run == 0:
            return ConnectionQuality.EXCELLENT
        if m <= th.good_miss and run < th.good_run:
            return ConnectionQuality.GOOD
        if m <= th.fair_miss and run < th.poor_run:
            return ConnectionQuality.FAIR
        return ConnectionQuality.POOR
