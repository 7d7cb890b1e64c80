"""Summaries of live sessions: :class:`SessionResult` and :func:`summarise`, the common
figures of the typed :class:`~lbrtrack.live.result.SessionSummary`.

The figures are computed from the session log after the run (never on the 1 kHz path):
cycles and timing from the client's :meth:`~lbrtrack.fri.stats.SessionStats.summary`, link
errors against the eq. 3 estimate and (emulator) the ground truth, faults, the emulator's
counters, the share of active time per target status, and the saturation watchdog's counters
(:class:`~lbrtrack.live.result.WatchdogFigures`: saturated cycles, longest saturation, trips,
reason). The JSON is written from the typed summary
(:meth:`~lbrtrack.live.result.SessionSummary.as_dict`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lbrtrack.control.runtime import TrackingController
from lbrtrack.control.runtime.watchdog import WatchdogConfig
from lbrtrack.core.vocabulary import Fault
from lbrtrack.fri.schema import ConnectionQuality, SessionState
from lbrtrack.live.client import TrackingClient
from lbrtrack.live.result import (
    EmulatorFigures,
    ErrorStats,
    ResyncReasons,
    SessionSummary,
    TruthFigures,
    WatchdogFigures,
)
from lbrtrack.recording import Log
from lbrtrack.targets.status import TargetStatus

if TYPE_CHECKING:
    from lbrtrack.live.outcome import LoopOutcome

__all__ = [
    "SessionResult",
    "controller_gains",
    "quality_name",
    "resync_reasons",
    "state_name",
    "summarise",
]


@dataclass
class SessionResult:
    """A live tracking session: the log, statistics, ground truth (emulator) and summary.

    ``log``: the session log (project CSV format; with the emulator it includes
    :data:`lbrtrack.harness.emulated.TRUTH_COLUMNS`); ``summary``: the typed figures
    (:class:`~lbrtrack.live.result.SessionSummary`; its JSON: :meth:`as_dict`);
    ``client_stats``: :meth:`lbrtrack.fri.stats.SessionStats.summary`; ``emulator_stats``:
    the emulator's statistics or None; ``truth``: ground-truth arrays aligned to the log rows
    or None; ``target``: the conditioner's statistics (track) or None; ``target_stream``: the
    :class:`~lbrtrack.targets.sources.csv_source.SampleRecorder` (track) or None;
    ``outcome``: why the loop ended; ``log_path``/``stream_path``: files written.
    """

    log: Log
    summary: SessionSummary
    client_stats: dict[str, Any]
    emulator_stats: dict[str, Any] | None
    truth: dict[str, np.ndarray] | None
    target: dict[str, Any] | None
    target_stream: Any
    outcome: LoopOutcome
    log_path: Path | None = None
    stream_path: Path | None = None

    def column(self, name: str) -> np.ndarray:
        """The log's column ``name``."""
        return self.log.column(name)

    def as_dict(self) -> dict[str, Any]:
        """The session's JSON summary (:meth:`SessionSummary.as_dict`)."""
        return self.summary.as_dict()

    @property
    def active(self) -> np.ndarray:
        """Boolean mask of the COMMANDING_ACTIVE rows."""
        return self.log.column("active") > 0.5


def _stats(values: np.ndarray) -> ErrorStats:
    """Peak and RMS of ``values`` (None for no value)."""
    if values.size == 0:
        return ErrorStats(None, None)
    return ErrorStats(float(np.max(np.abs(values))), float(np.sqrt(np.mean(values * values))))


def _left_commanding_s(t: np.ndarray, active: np.ndarray) -> float | None:
    """Seconds after the first COMMANDING_ACTIVE row at which a later row is not active.

    None when the robot stayed in COMMANDING_ACTIVE from its first active cycle to the end of
    the log (or never got there): a dropout in between is a safety stop or an ended motion.
    """
    rows = np.flatnonzero(active)
    if rows.size == 0:
        return None
    after = np.flatnonzero(~active[rows[0] :])
    if after.size == 0:
        return None
    return float(t[rows[0] + after[0]] - t[rows[0]])


def _peak(log: Any, name: str, active: np.ndarray) -> float | None:
    """Peak |column| over the active rows (None when the log has no such column)."""
    if name not in log.columns or not np.any(active):
        return None
    return float(np.max(np.abs(np.asarray(log.column(name))[active])))


def resync_reasons(state: np.ndarray, resyncs: int) -> ResyncReasons:
    """Split the client's ``resyncs`` into the ones every session has and the ones gaps caused.

    The FRI client resyncs on its first message (``"start"``), on every entry into
    COMMANDING_* (``"commanding"``, counted from the log's ``state`` column) and after a gap
    (``"gaps"``: the rest; a gap in the cycle of an entry counts once, as the entry). A clean
    session that commands once reports ``ResyncReasons(start=1, commanding=1, gaps=0)``.

    Parameters
    ----------
    state : numpy.ndarray
        The log's ``state`` column (session state numbers).
    resyncs : int
        The client's resyncs (count).
    """
    commanding = state >= float(SessionState.COMMANDING_WAIT)
    entries = int(np.sum(commanding[1:] & ~commanding[:-1])) + int(commanding[:1].sum())
    start = 1 if resyncs > 0 else 0
    entries = min(entries, resyncs - start)
    return ResyncReasons(start, entries, resyncs - start - entries)


def summarise(
    log: Log,
    client: TrackingClient,
    client_stats: dict[str, Any],
    outcome: LoopOutcome,
    *,
    truth: dict[str, np.ndarray] | None = None,
    emulator_stats: dict[str, Any] | None = None,
    tip_radius: float | None = None,
) -> SessionSummary:
    """The common figures of a session (SI units: rad, N m, s, m), typed.

    Parameters
    ----------
    log : Log
        The session log (``active``, ``theta_l_des``, ``theta_l_est``, ``fault``, ...).
    client : TrackingClient
        The client that ran (anchors, errors, its log's dropped rows, the watchdog).
    client_stats : dict
        :meth:`lbrtrack.fri.stats.SessionStats.summary` of the session.
    outcome : LoopOutcome
        Why the loop ended.
    truth : dict, optional
        The emulator's ground truth aligned to the log's rows (``theta_l_true``, rad).
    emulator_stats : dict, optional
        The emulator's statistics.
    tip_radius : float, optional
        A1's tip radius for the tip's chord error, m.
    """
    active = log.column("active") > 0.5
    des = log.column("theta_l_des")[active]
    est = log.column("theta_l_est")[active]
    fault_bits = int(np.bitwise_or.reduce(log.column("fault").astype(int))) if len(log) else 0
    other_bits = (
        int(np.bitwise_or.reduce(log.column("faults_other").astype(int))) if len(log) else 0
    )
    codes = log.column("target")[active].astype(int)
    target_share = {
        TargetStatus(c).label: float(np.mean(codes == c)) for c in sorted(set(codes.tolist()))
    }
    truth_figures = None
    if truth is not None:
        e = des - truth["theta_l_true"][active]
        tip = _stats(2.0 * tip_radius * np.sin(0.5 * e)) if tip_radius is not None else None
        truth_figures = TruthFigures(_stats(e), tip)
    return SessionSummary(
        ended=outcome.ended,
        ended_text=outcome.reason,
        wall_s=outcome.wall_s,
        cycles=client_stats["accepted"],
        active_cycles=int(np.sum(active)),
        active_s=float(np.ptp(log.t[active])) if np.any(active) else 0.0,
        left_commanding_s=_left_commanding_s(log.t, active),
        late=client_stats["late"],
        late_fraction=client_stats["late_fraction"],
        missed=client_stats["missed"],
        resyncs=client_stats["resyncs"],
        measurement_held=client_stats.get("measurement_held", 0),
        resync_reasons=resync_reasons(log.column("state"), client_stats["resyncs"]),
        anchors=client.anchors,
        quality_seen={k: v for k, v in client_stats["quality_seen"].items() if v},
        state_seen={k: v for k, v in client_stats["state_seen"].items() if v},
        response_p50_s=client_stats["latency"]["p50_s"],
        response_p99_s=client_stats["latency"]["p99_s"],
        period_p99_s=client_stats["period"]["p99_s"],
        tracking_error_est=_stats(des - est),
        peak_tau_d=float(np.max(np.abs(log.tau_d[active]))) if np.any(active) else 0.0,
        peak_tau_sent=_peak(log, "tau_sent", active),
        fault=Fault(fault_bits),
        fault_other_joints=Fault(other_bits),
        client_errors=client.errors,
        hook_errors=client_stats["hook_errors"],
        log_rows_dropped=client.log.dropped,
        target_status_share=target_share,
        watchdog=_watchdog(client),
        truth=truth_figures,
        emulator=EmulatorFigures.from_dict(emulator_stats) if emulator_stats is not None else None,
    )


def _watchdog(client: Any) -> WatchdogFigures | None:
    """The client's watchdog counters with its bounds (None: the client has no watchdog)."""
    wd = getattr(client, "watchdog_summary", None)
    if wd is None:
        return None
    figures = WatchdogFigures.from_dict(wd())
    cfg = getattr(client, "watchdog", None)
    if isinstance(cfg, WatchdogConfig):
        figures = replace(figures, saturation_time=cfg.saturation_time, error_bound=cfg.error_bound)
    return figures


def controller_gains(controller: TrackingController) -> dict[str, float]:
    """The gains a built controller runs with (read back from it, SI units)."""
    gains = controller.describe()["gains"]
    assert isinstance(gains, dict)
    return {k: float(v) for k, v in gains.items()}


def quality_name(value: int) -> str:
    """Connection quality number -> name (status line)."""
    try:
        return ConnectionQuality(value).name
    except ValueError:
        return str(value)


def state_name(value: int) -> str:
    """Session state number -> name (status line)."""
    try:
        return SessionState(value).name
    except ValueError:
        return str(value)
