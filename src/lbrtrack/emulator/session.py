"""The robot side's FRI session states and the rules that move between them.

States (FRISessionState, wire numbers): IDLE 0, MONITORING_WAIT 1, MONITORING_READY 2,
COMMANDING_WAIT 3, COMMANDING_ACTIVE 4. The machine is fed once per cycle, after the cycle's
reply was judged, with the connection quality and whether a valid command arrived:

- IDLE -> MONITORING_WAIT when the session opens (:meth:`SessionMachine.open`); the first message
  a robot sends is therefore never IDLE (vendor examples quit on IDLE).
- MONITORING_WAIT -> MONITORING_READY when quality is GOOD or EXCELLENT, and back when it falls.
- MONITORING_READY -> COMMANDING_WAIT when a motion with an FRI overlay is queued
  (:meth:`request_motion`) and the quality is sufficient.
- COMMANDING_WAIT -> COMMANDING_ACTIVE after ``wait_cycles`` valid commands (the robot checks the
  client's commands for consistency before it lets them act).
- COMMANDING_* -> MONITORING_* when the motion ends (:meth:`end_motion`), or as a **safety stop**
  when quality stays POOR for ``stop_poor_cycles``, no valid command came for
  ``reply_timeout_cycles`` or a joint is beyond its range (the axis range monitoring). A safety
  stop aborts the queued motion: commanding resumes only after a new :meth:`request_motion`.
- any -> IDLE on :meth:`close`.

Pure logic, no I/O; one small record is allocated per transition only.
"""

from __future__ import annotations

from dataclasses import dataclass

from lbrtrack.errors import ParameterError
from lbrtrack.fri.schema import ConnectionQuality, SessionState

__all__ = ["SessionMachine", "SessionPolicy", "SessionState", "Transition"]


@dataclass(frozen=True, slots=True)
class SessionPolicy:
    """Cycle counts of the session rules (see module docstring)."""

    wait_cycles: int = 10
    stop_poor_cycles: int = 20
    reply_timeout_cycles: int = 50

    def __post_init__(self) -> None:
        for key in ("wait_cycles", "stop_poor_cycles", "reply_timeout_cycles"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(
                    f"SessionPolicy: '{key}' must be an integer >= 1, got {value!r}"
                )


@dataclass(frozen=True, slots=True)
class Transition:
    """One change of session state at the end of cycle ``cycle``."""

    cycle: int
    old: SessionState
    new: SessionState
    reason: str
    safety_stop: bool = False


class SessionMachine:
    """Mutable session state of the emulated robot (see module docstring for the rules)."""

    __slots__ = (
        "_motion_requested",
        "_no_reply_run",
        "_poor_run",
        "_valid_in_wait",
        "cycles_in_state",
        "policy",
        "state",
    )

    def __init__(self, policy: SessionPolicy | None = None) -> None:
        self.policy = policy if policy is not None else SessionPolicy()
        self.state = SessionState.IDLE
        self.cycles_in_state = 0
        self._motion_requested = False
        self._valid_in_wait = 0
        self._poor_run = 0
        self._no_reply_run = 0

    @property
    def motion_requested(self) -> bool:
        """True while a motion with an FRI overlay is queued or running."""
        return self._motion_requested

    def open(self, cycle: int = 0) -> Transition:
        """Open a (new) session: MONITORING_WAIT, counters cleared, no motion queued."""
        self._motion_requested = False
        return self._go(cycle, SessionState.MONITORING_WAIT, "session opened")

    def close(self, cycle: int) -> Transition | None:
        """Close the session (-> IDLE)."""
        self._motion_requested = False
        if self.state is SessionState.IDLE:
            return None
        return self._go(cycle, SessionState.IDLE, "session closed")

    def request_motion(self) -> None:
        """Queue a motion with an FRI overlay (the robot program reaches its FRI motion)."""
        self._motion_requested = True

    def end_motion(self) -> None:
        """End the queued or running motion normally (no safety stop)."""
        self._motion_requested = False

    def step(
        self,
        cycle: int,
        quality: ConnectionQuality,
        valid_reply: bool,
        range_violation: str | None = None,
    ) -> Transition | None:
        """Apply the rules at the end of ``cycle``; return the transition taken, if any.

        ``range_violation``: why a joint is beyond its range (the arm's axis range
        monitoring), which stops a commanding session (a safety stop)."""
        self.cycles_in_state += 1
        state = self.state
        good = quality >= ConnectionQuality.GOOD
        if state is SessionState.IDLE:
            return None
        if state is SessionState.MONITORING_WAIT:
            if good:
                return self._go(cycle, SessionState.MONITORING_READY, "quality sufficient")
            return None
        if state is SessionState.MONITORING_READY:
            if not good:
                return self._go(cycle, SessionState.MONITORING_WAIT, "quality insufficient")
            if self._motion_requested:
                return self._go(cycle, SessionState.COMMANDING_WAIT, "motion with overlay queued")
            return None
        # COMMANDING_WAIT / COMMANDING_ACTIVE
        self._poor_run = self._poor_run + 1 if quality is ConnectionQuality.POOR else 0
        self._no_reply_run = 0 if valid_reply else self._no_reply_run + 1
        policy = self.policy
        back = SessionState.MONITORING_READY if good else SessionState.MONITORING_WAIT
        if self._no_reply_run >= policy.reply_timeout_cycles:
            self._motion_requested = False
            return self._go(
                cycle, back, f"no valid command for {self._no_reply_run} cycles", safety_stop=True
            )
        if range_violation is not None:
            self._motion_requested = False
            return self._go(cycle, back, range_violation, safety_stop=True)
        if self._poor_run >= policy.stop_poor_cycles:
            self._motion_requested = False
            return self._go(
                cycle, back, f"quality POOR for {self._poor_run} cycles", safety_stop=True
            )
        if not self._motion_requested:
            return self._go(cycle, back, "motion ended")
        if state is SessionState.COMMANDING_WAIT and valid_reply:
            self._valid_in_wait += 1
            if self._valid_in_wait >= policy.wait_cycles:
                return self._go(cycle, SessionState.COMMANDING_ACTIVE, "commands consistent")
        return None

    def _go(
        self, cycle: int, new: SessionState, reason: str, safety_stop: bool = False
    ) -> Transition:
        old = self.state
        self.state = new
        self.cycles_in_state = 0
        self._valid_in_wait = 0
        self._poor_run = 0
        self._no_reply_run = 0
        return Transition(cycle, old, new, reason, safety_stop)
