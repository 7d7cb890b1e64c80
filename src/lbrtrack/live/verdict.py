"""Whether a live session did its job: the reasons a ``run``/``track`` summary is a failure.

A command exits 0 only when the job was done; otherwise it exits 1, names every reason on
stderr and lists them in its ``--json`` object as ``"failures"`` (``"completed": false``).
The reasons are read from the typed session summary
(:class:`~lbrtrack.live.result.SessionSummary`, :func:`lbrtrack.live.summary.summarise`):

- the loop did not end with :attr:`~lbrtrack.core.vocabulary.EndReason.DONE` (``ended``);
- the robot left COMMANDING_ACTIVE before the end (``left_commanding_s``), or commanded for
  less than the planned time (``active_s``);
- controller faults on A1 or A2-A7 (``faults``, ``faults_other_joints``);
- the emulator's safety stops or rejected commands (``emulator.safety_stops``,
  ``emulator.rejected``);
- errors raised in the client (``client_errors``);
- ``track``: no valid target sample ever accepted (``target.counters.accepted``);
- the saturation watchdog tripped (``watchdog.reason``: the command limited too long, the
  tracking error beyond its bound, a latched fault; commanding then ended), or A1's link
  tracking error (eq. 3 estimate, ``tracking_error_est.max``) exceeded the bound
  (``error_bound``, the watchdog's, rad);
- the target pump or its source died (``target.pump_error``).

``excite`` judges its logged command with :func:`command_saturation`: at the torque limit or
moving at the slew limit (what the FRI guard would change) for the watchdog's
``saturation_time`` in a row fails the run (the excitation the joint felt is not the one
designed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lbrtrack.live.result import SessionSummary

#: The watchdog's default ``saturation_time`` (s; :data:`lbrtrack.control.runtime.watchdog.
#: DEFAULT_WATCHDOG`, not imported here so that the verdict stays light).
SATURATION_TIME_S = 0.05

__all__ = [
    "ACTIVE_TOLERANCE_S",
    "Verdict",
    "command_saturation",
    "saturation_failures",
    "session_failures",
    "target_failures",
]

#: Commanding may fall short of the planned time by this much (s): a few 1 ms cycles of
#: start-up and the span between the first and last active rows.
ACTIVE_TOLERANCE_S = 0.02


def _ended(summary: SessionSummary) -> list[str]:
    return [] if summary.done else [f"session ended: {summary.ended_text}"]


def _commanding(summary: SessionSummary, planned_s: float | None) -> list[str]:
    out = []
    active_s = float(summary.active_s or 0.0)
    left = summary.left_commanding_s
    if left is not None:
        out.append(f"robot left COMMANDING_ACTIVE {left:.2f} s after commanding started")
    if planned_s is not None and active_s < planned_s - ACTIVE_TOLERANCE_S:
        out.append(f"commanded {active_s:.2f} s of the planned {planned_s:.2f} s")
    return out


def _faults(summary: SessionSummary) -> list[str]:
    out = []
    if summary.faults:
        out.append(f"controller faults: {', '.join(summary.faults)}")
    if summary.faults_other_joints:
        out.append(f"A2-A7 controller faults: {', '.join(summary.faults_other_joints)}")
    if summary.client_errors:
        out.append(f"{summary.client_errors} errors in the client")
    return out


def _emulator(summary: SessionSummary) -> list[str]:
    emulator = summary.emulator
    if emulator is None:
        return []
    out = []
    if emulator.safety_stops:
        out.append(f"emulator safety stops: {emulator.safety_stops}")
    if emulator.rejected:
        reasons = emulator.rejected_reasons or {}
        why = ", ".join(f"{k} {v}" for k, v in sorted(reasons.items(), key=lambda kv: -kv[1]))
        out.append(
            f"commands rejected by the robot: {emulator.rejected}" + (f" ({why})" if why else "")
        )
    return out


def saturation_failures(summary: SessionSummary, error_bound: float | None = None) -> list[str]:
    """The watchdog's trip and a tracking error beyond ``error_bound`` as failures.

    Parameters
    ----------
    summary : SessionSummary
        The session's figures.
    error_bound : float, optional
        A1's tracking error bound, rad (None: the watchdog's own bound, if any).
    """
    out = []
    wd = summary.watchdog
    if error_bound is None and wd is not None:
        error_bound = wd.error_bound
    if wd is not None and wd.tripped:
        out.append(
            f"watchdog tripped ({wd.reason.label}, {wd.value!r} at t = "
            f"{wd.t_trip or 0.0:.3f} s): commanding ended;"
            f" {wd.saturated_cycles} saturated cycles"
            + (
                f", longest {wd.longest_saturation_cycles} on {wd.longest_saturation_joint}"
                if wd.longest_saturation_joint
                else ""
            )
        )
    if error_bound is not None:
        err = summary.tracking_error_est.max
        if err is not None and not err <= error_bound:
            out.append(f"tracking error {err:.4f} rad beyond its bound {error_bound:.4f} rad")
    return out


def session_failures(
    summary: SessionSummary,
    planned_s: float | None = None,
    error_bound: float | None = None,
) -> list[str]:
    """Every reason the session in ``summary`` did not complete (empty: it did).

    Parameters
    ----------
    summary : SessionSummary
        The session's figures (:func:`lbrtrack.live.summary.summarise`).
    planned_s : float, optional
        Seconds of COMMANDING_ACTIVE the job needed, s (None: not checked).
    error_bound : float, optional
        A1 tracking error beyond which the run failed, rad (None: not checked; the
        watchdog's own bound still ends a run).
    """
    return [
        *_ended(summary),
        *_commanding(summary, planned_s),
        *_faults(summary),
        *_emulator(summary),
        *saturation_failures(summary, error_bound),
    ]


def target_failures(summary: SessionSummary) -> list[str]:
    """``track``: a failure when no target sample was ever accepted (the arm never followed).

    Parameters
    ----------
    summary : SessionSummary
        The session's figures (its ``target``; None: no live target, no failure).
    """
    target = summary.target
    if target is None:
        return []
    if target.pump_error:
        return [f"target pump died: {target.pump_error}"]
    if target.accepted > 0:
        return []
    return [f"no valid target: no sample was ever accepted (last status: {target.status})"]


@dataclass(frozen=True)
class Verdict:
    """Whether a session did its job: the reasons it did not (empty: it did)."""

    failures: tuple[str, ...]

    @property
    def completed(self) -> bool:
        """True when nothing failed."""
        return not self.failures

    @classmethod
    def of(
        cls,
        summary: SessionSummary,
        planned_s: float | None = None,
        *,
        target: bool = False,
    ) -> Verdict:
        """The verdict on ``summary``: :func:`session_failures` and, with ``target``,
        :func:`target_failures`.

        Parameters
        ----------
        summary : SessionSummary
            The session's figures.
        planned_s : float, optional
            Seconds of COMMANDING_ACTIVE the job needed, s.
        target : bool
            Judge the live target too (``track``).
        """
        failures = session_failures(summary, planned_s=planned_s)
        if target:
            failures += target_failures(summary)
        return cls(tuple(failures))


def command_saturation(
    t: Sequence[float],
    tau_d: Sequence[float],
    max_torque: float,
    max_rate: float,
    saturation_time: float = SATURATION_TIME_S,
) -> tuple[dict[str, Any], list[str]]:
    """A logged command (s, N m) against the torque limit (N m) and slew limit (N m/s): the
    cycles at the limit (``|tau_d| >= max_torque`` or ``|d tau_d| >= max_rate dt``), the
    longest run of them (s) and, as failures, a run of ``saturation_time`` s or more.

    ``t``: the log's robot time (s).
    """
    cycles = 0
    longest = 0.0
    start = None
    n = len(t)
    for k in range(n):
        tau = tau_d[k]
        limited = abs(tau) >= max_torque
        if k > 0 and not limited:
            dt = t[k] - t[k - 1]
            limited = dt > 0.0 and abs(tau - tau_d[k - 1]) >= max_rate * dt * (1.0 - 1e-9)
        if not math.isfinite(tau):
            limited = True
        if limited:
            cycles += 1
            if start is None:
                start = t[k - 1] if k > 0 else t[k]
            longest = max(longest, t[k] - start)
        else:
            start = None
    figures = {"saturated_cycles": cycles, "longest_saturation_s": longest}
    failures = []
    if longest >= saturation_time:
        failures.append(
            f"command saturated for {longest * 1e3:.0f} ms in a row (torque limit"
            f" {max_torque:g} N m, slew {max_rate:g} N m/s; {cycles} cycles at the limit)"
        )
    return figures, failures
