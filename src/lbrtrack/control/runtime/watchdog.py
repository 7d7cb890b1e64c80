"""The saturation watchdog: when the loop is no longer in control, commanding ends.

Once per commanding cycle, after the command went out (the FRI guard's clamp and slew
applied), :func:`watch` looks at the seven joints' controllers and A1's link tracking error:

- ``SATURATION``: one joint's command has been limited (torque clamp, slew, or altered by
  the guard: ``ControllerState.saturated``) for ``saturation_time`` seconds of robot time
  without a free cycle of that joint in between. Each joint is its own loop, so each joint
  has its own run: short limits on different joints in turn (the slew limit spreading a
  command step over a few cycles, now on A2, then on A4) are no loop out of control, and
  counted as one run they chained into a trip on the arm (``docs/live.md``);
- ``TRACKING_ERROR``: ``|theta_l,des - theta_l,est|`` (eq. 3, rad) beyond ``error_bound``, or
  not finite;
- ``FAULT``: any joint's controller latched a fault (a reference beyond the joint's limits or
  non-finite, a non-finite measurement: :mod:`.limits`).

The first of these trips the watchdog; it stays tripped (``reason``) for the rest of the run.
What a trip does is the session's: the tracking client stops replying after that cycle, as the
vendor's client application does when its step fails, so the robot's own controller leaves
COMMANDING and holds/brakes the arm (``docs/controllers.md``). The native core has the same
watchdog (``native/include/lbrtrack/watchdog.hpp``) with the same arithmetic.

:class:`WatchdogConfig` is the immutable description, :class:`WatchdogState` the run state;
``watch`` allocates nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from lbrtrack.core.vocabulary import WatchdogCode
from lbrtrack.errors import ParameterError

__all__ = [
    "DEFAULT_WATCHDOG",
    "WATCHED_JOINTS",
    "WatchdogConfig",
    "WatchdogReason",
    "WatchdogState",
    "joint_label",
    "watch",
]

#: The joints the watchdog keeps a saturation run of (bits 0..6 of ``watch``'s mask).
WATCHED_JOINTS = 7


class WatchdogReason(IntEnum):
    """Why the watchdog tripped (0: it did not); ``label`` is the word in summaries."""

    NONE = WatchdogCode.NONE.value
    SATURATION = WatchdogCode.SATURATION.value
    TRACKING_ERROR = WatchdogCode.TRACKING_ERROR.value
    FAULT = WatchdogCode.FAULT.value

    @property
    def label(self) -> str:
        return _LABELS[self]


_LABELS = {
    WatchdogReason.NONE: "none",
    WatchdogReason.SATURATION: "saturation",
    WatchdogReason.TRACKING_ERROR: "tracking-error",
    WatchdogReason.FAULT: "controller-fault",
}


@dataclass(frozen=True, slots=True)
class WatchdogConfig:
    """When the watchdog trips (SI units).

    Attributes:
        saturation_time: s of uninterrupted limited command that trip it (default 50 ms: a
            slew-limited command reverses 100 N m in 50 ms at 2 N m/ms; the +-320 N m limit
            cycle spends 320 ms on each slope).
        error_bound: rad of A1 link tracking error that trip it (default 0.2 rad).
        trip_on_fault: whether a latched controller fault trips it.
        enabled: False: counts only, never trips.
    """

    saturation_time: float = 0.05
    error_bound: float = 0.2
    trip_on_fault: bool = True
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("saturation_time", "error_bound"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"WatchdogConfig: '{name}' must be a finite number, got {v!r}")
            if v <= 0.0:
                raise ParameterError(f"WatchdogConfig: '{name}' must be > 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name in ("trip_on_fault", "enabled"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"WatchdogConfig: '{name}' must be a bool")


#: The default watchdog.
DEFAULT_WATCHDOG = WatchdogConfig()


class WatchdogState:
    """Run state of the watchdog: ``saturated_cycles`` (commanding cycles with some joint's
    command limited), ``runs`` and ``t_runs`` (per joint: cycles of its current uninterrupted
    saturation and the robot time it began, s), ``run``, ``t_run`` and ``joint`` (the longest
    current run, its start and its joint, 0-based; -1: none), ``longest_run`` and
    ``longest_joint`` (the longest run of one joint so far and its joint), ``trips`` (0 or 1
    per run), ``reason`` (:class:`WatchdogReason` value), ``t_trip`` (robot time of the trip,
    s), ``value`` (what tripped it: s of saturation, rad of error or the fault bits)."""

    __slots__ = ("joint", "longest_joint", "longest_run", "reason", "run", "runs",
                 "saturated_cycles", "t_run", "t_runs", "t_trip", "trips", "value")  # fmt: skip

    def __init__(self) -> None:
        self.runs = [0] * WATCHED_JOINTS
        self.t_runs = [0.0] * WATCHED_JOINTS
        self.reset()

    def reset(self) -> None:
        self.saturated_cycles = 0
        for i in range(WATCHED_JOINTS):
            self.runs[i] = 0
            self.t_runs[i] = 0.0
        self.run = 0
        self.t_run = 0.0
        self.joint = -1
        self.longest_run = 0
        self.longest_joint = -1
        self.trips = 0
        self.reason = 0
        self.t_trip = 0.0
        self.value = 0.0

    def summary(self) -> dict[str, object]:
        """JSON-ready figures (the session summary's ``"watchdog"``)."""
        return {
            "saturated_cycles": self.saturated_cycles,
            "longest_saturation_cycles": self.longest_run,
            "longest_saturation_joint": joint_label(self.longest_joint),
            "trips": self.trips,
            "reason": None if not self.reason else WatchdogReason(self.reason).label,
            "t_trip": self.t_trip if self.reason else None,
            "value": self.value if self.reason else None,
        }


def joint_label(joint: int) -> str | None:
    """``A1``..``A7`` for a 0-based joint, None for -1 (no joint)."""
    return f"A{joint + 1}" if joint >= 0 else None


def watch(
    config: WatchdogConfig,
    state: WatchdogState,
    t: float,
    saturated: int,
    error: float,
    fault: int,
) -> int:
    """One commanding cycle at robot time ``t`` (s): which joints' commands were limited,
    A1's link tracking error (rad) and the OR of the joints' fault bits -> the reason it is
    tripped (0: not). See the module doc.

    ``config``: when it trips; ``state``: its run state (updated); ``saturated``: bit ``i``
    set when joint ``i``'s command (0-based, of :data:`WATCHED_JOINTS`) was limited this cycle
    (a bool: A1's).
    """
    mask = int(saturated)
    if mask:
        state.saturated_cycles += 1
    runs, t_runs = state.runs, state.t_runs
    run = 0
    t_run = t
    joint = -1
    for i in range(WATCHED_JOINTS):
        if (mask >> i) & 1:
            n = runs[i]
            if n == 0:
                t_runs[i] = t
            n += 1
            runs[i] = n
            if n > run:
                run, t_run, joint = n, t_runs[i], i
            if n > state.longest_run:
                state.longest_run = n
                state.longest_joint = i
        else:
            runs[i] = 0
    state.run, state.t_run, state.joint = run, t_run, joint
    if state.reason or not config.enabled:
        return state.reason
    reason = 0
    value = 0.0
    if fault and config.trip_on_fault:
        reason = WatchdogReason.FAULT
        value = float(fault)
    elif not (-config.error_bound <= error <= config.error_bound):
        reason = WatchdogReason.TRACKING_ERROR
        value = error
    elif run and t - t_run >= config.saturation_time:
        reason = WatchdogReason.SATURATION
        value = t - t_run
    if reason:
        state.reason = int(reason)
        state.trips += 1
        state.t_trip = t
        state.value = value
    return state.reason
