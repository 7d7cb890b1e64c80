"""One session loop: a frozen :class:`SessionPlan` run by :func:`run_plan`.

Every tracking session (A1 on a trajectory or a live target, the whole arm, torque or position
mode) is built as a plan by its mode's builder (:func:`lbrtrack.live.session.run_session`,
:func:`lbrtrack.live.arm_session.run_arm_session`) and run here the same way: the link is
opened with the plan's client (a Python ``LBRClient`` or the native session's factory), the
status line and the live view run beside the loop, the plan's :class:`LoopBackend` runs the
cycles (:mod:`lbrtrack.live.loop`: Python or native), and everything is closed in one place.
The results are then assembled by the same fragments: :func:`session_log` (log, ground truth,
metadata), :func:`session_summary` (the summary's common figures) and :func:`write_outputs`
(the log with its controller and statistics extras, and the target stream beside it).

Mutable run state (the target pump, the conditioner, the recorder of received samples) lives
in the plan's :class:`TargetFeed`, created at the first cycle; the plan itself never changes.
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
from collections.abc import Callable
from contextlib import ExitStack, nullcontext
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

from lbrtrack.core.modes import SessionCommandMode
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.fri.rt import RealtimeOptions, realtime
from lbrtrack.live.link import LinkSettings, OpenLink, SessionError, open_link
from lbrtrack.live.loop import LIVE_SWITCH_INTERVAL_S, LoopBackend
from lbrtrack.live.outcome import LoopOutcome
from lbrtrack.live.result import LoopKind, SessionSummary
from lbrtrack.live.summary import summarise
from lbrtrack.recording import Log, make_log, write_log
from lbrtrack.recording.blocks import RunBlocks
from lbrtrack.recording.provenance import session_provenance

__all__ = [
    "LoopRun",
    "SessionPlan",
    "TargetFeed",
    "run_plan",
    "session_log",
    "session_summary",
    "write_outputs",
]


class TargetFeed(Protocol):
    """The run state that feeds a live target (a pump thread or lockstep ticks)."""

    def cycle(self, client: Any) -> None:
        """Called after every cycle (Python) or poll (native): start or tick the feed."""
        ...

    def stop(self) -> None:
        """Stop the feed's thread (after the loop)."""
        ...


@dataclass(frozen=True)
class SessionPlan:
    """Everything the one loop needs, fixed before it starts (immutable).

    Attributes
    ----------
    link : LinkSettings
        Where the robot is (an emulated link with its emulator template filled in).
    client : object
        The cycle's Python client, or a factory ``ClientConfig -> native session``.
    mode : SessionCommandMode
        The FRI command mode (torque or position).
    guard : GuardLimits
        The FRI guard of this session.
    backend : LoopBackend
        Python or native (:mod:`lbrtrack.live.loop`).
    run_s : float
        Robot time of COMMANDING_ACTIVE the run lasts, s.
    pace : bool
        Pace the loop to the wall clock (a live target).
    wall_limit : float
        Wall-clock limit of the whole loop, s.
    live : bool
        A target is pumped beside the loop (the GIL switch interval is shortened).
    handle_sigint : bool
        Ctrl-C ends the session cleanly.
    feed : TargetFeed or None
        The live target's run state (its ``cycle`` runs after every cycle).
    on_cycle : callable or None
        ``on_cycle(client)`` after every cycle (tests inject faults; Python loop only).
    status : callable or None
        ``status(client, session)`` every ``status_period`` s from its own thread.
    status_period : float
        Seconds between status lines.
    view : LiveView or None
        The live view, fed from drained log rows beside the loop.
    view_description : dict or None
        The view's ``/controller`` message, sent before the loop.
    thread_rt : RealtimeOptions or None
        SCHED_FIFO for this (the polling) thread during the loop.
    log_path : str or Path or None
        The log file written in blocks during the run (a killed run leaves its log up to the
        last block, :class:`~lbrtrack.recording.blocks.RunBlocks`), None: no log.
    log_header : dict or None
        The block log's metadata lines (source, controller, ...).
    """

    link: LinkSettings
    client: Any
    mode: SessionCommandMode
    guard: GuardLimits
    backend: LoopBackend
    run_s: float
    pace: bool
    wall_limit: float
    live: bool
    handle_sigint: bool = True
    feed: TargetFeed | None = None
    on_cycle: Callable[[Any], None] | None = None
    status: Callable[[Any, Any], None] | None = None
    status_period: float = 0.2
    view: Any = None
    view_description: dict[str, Any] | None = None
    thread_rt: RealtimeOptions | None = None
    log_path: str | Path | None = None
    log_header: dict[str, str] | None = None

    @property
    def trace_seconds(self) -> float:
        """Ground truth the emulator keeps, s: the run, the connection and a margin."""
        return self.run_s + self.link.connect_timeout + 5.0


@dataclass(frozen=True)
class LoopRun:
    """What one run of the loop leaves: the client that ran, the session, how it ended, the
    statistics and the emulator's traces (None against a robot)."""

    opened: OpenLink
    client: Any
    outcome: LoopOutcome
    client_stats: dict[str, Any]
    emulator_stats: dict[str, Any] | None
    trace: dict[str, Any] | None
    arm_trace: dict[str, Any] | None
    main_report: Any = None
    pump_error: str | None = None

    @property
    def session(self) -> Any:
        """The FRI session (Python) or the native session."""
        return self.opened.session


def _side_thread(name: str, period: float, work: Callable[[], None]) -> threading.Event:
    """Run ``work`` every ``period`` s in a daemon thread until the returned event is set (an
    exception in ``work`` never stops the session); the thread is ``stop.thread``."""
    stop = threading.Event()

    def loop() -> None:
        while not stop.wait(period):
            with contextlib.suppress(Exception):
                work()

    thread = threading.Thread(target=loop, name=name, daemon=True)
    thread.start()
    stop.thread = thread  # type: ignore[attr-defined]
    return stop


def run_plan(plan: SessionPlan) -> LoopRun:
    """Open the link, run the plan's loop with its status line and view, close everything.

    Parameters
    ----------
    plan : SessionPlan
        The session to run.

    Returns
    -------
    LoopRun
        The client, outcome, statistics and the emulator's traces.
    """
    native = plan.backend.native
    opened = open_link(
        plan.link, plan.client, trace_seconds=plan.trace_seconds, mode=plan.mode, guard=plan.guard
    )
    session = opened.session
    client = session if native else plan.client
    side: list[threading.Event] = []
    if plan.status is not None:
        status = plan.status
        side.append(
            _side_thread("lbrtrack-status", plan.status_period, lambda: status(client, session))
        )
    view = plan.view
    if view is not None:
        view.describe("/controller", plan.view_description or {})
        if not native:  # the Python loop is the 1 kHz thread: feed the view from another
            side.append(_side_thread("lbrtrack-view", view.period, lambda: view.poll(client.log)))
    feed, on_cycle = plan.feed, plan.on_cycle
    blocks = None
    if plan.log_path is not None:  # a killed run leaves its log up to the last block
        blocks = RunBlocks(
            plan.log_path,
            lambda: client.log,
            {**(plan.log_header or {}), "loop": "native" if native else "python"},
            own_thread=not native,
            drain=client.drain if native else None,
        )

    def cycle() -> None:
        if feed is not None:
            feed.cycle(client)
        if on_cycle is not None:
            on_cycle(client)
        if view is not None and native:  # the Python thread watching the loop
            view.poll(client.log, drain=client.drain)
        if blocks is not None and native:  # the Python thread watching the loop
            blocks.poll()

    switch = sys.getswitchinterval()
    if plan.live:  # the target pump must not wait 5 ms for the GIL behind the emulator's thread
        sys.setswitchinterval(LIVE_SWITCH_INTERVAL_S)
    main_rt = ExitStack()
    main_report = None
    emulator_stats = trace = arm_trace = None
    pump_error = None
    try:
        rt = plan.thread_rt
        main_report = main_rt.enter_context(realtime(rt) if rt is not None else nullcontext(None))
        outcome = plan.backend.run(
            opened, client, run_s=plan.run_s, connect_timeout=plan.link.connect_timeout,
            wall_limit=plan.wall_limit, pace=plan.pace, on_cycle=cycle,
            handle_sigint=plan.handle_sigint,
        )  # fmt: skip
    finally:
        main_rt.close()
        sys.setswitchinterval(switch)
        for stop in side[:1] if plan.status is not None else ():
            stop.set()
        pump_error = _pump_error(getattr(feed, "pump", None))
        if feed is not None:
            feed.stop()
        if opened.emulator is not None:
            emulator = opened.emulator
            emulator_stats = opened.close()
            trace = emulator.trace.columns() if emulator.trace is not None else None
            recorded = getattr(emulator, "arm_trace", None)
            arm_trace = recorded.columns() if recorded is not None else None
        else:
            opened.close()
        for stop in side:
            stop.set()
            stop.thread.join(1.0)  # type: ignore[attr-defined]
        if blocks is not None:
            blocks.end()
    client_stats = session.stats.summary()
    if view is not None:
        view.flush(client.log)
        view.describe("/statistics", {"client": client_stats, "emulator": emulator_stats}, client.t)
    return LoopRun(
        opened, client, outcome, client_stats, emulator_stats, trace, arm_trace, main_report,
        pump_error,
    )  # fmt: skip


def _pump_error(pump: Any) -> str | None:
    """Why the target pump (or its source) died before the loop ended, or None: an exception
    in its thread, or the thread gone."""
    if pump is None:
        return None
    if pump.error is not None:
        return f"{type(pump.error).__name__}: {pump.error}"
    thread = getattr(pump, "_thread", None)
    if thread is not None and not thread.is_alive():
        return "the target thread ended"
    return None


def session_log(
    run: LoopRun, link: LinkSettings, metadata: dict[str, str]
) -> tuple[Log, dict[str, Any], dict[str, Any] | None]:
    """The session's log (with the emulator's ground truth aligned to its rows), its columns
    and the truth (None against a robot); ``metadata`` gains ``ended`` and the alignment.

    Parameters
    ----------
    run : LoopRun
        The loop's run.
    link : LinkSettings
        The link it ran on (an emulated one's harness aligns the truth).
    metadata : dict
        The log's ``# key = value`` lines of the mode (controller, params, ...).
    """
    client = run.client
    if client.log.count < 2:
        raise SessionError(
            f"session ended before anything was logged ({run.outcome.reason});"
            f" {run.client_stats['received']} datagrams received"
        )
    columns = client.log.columns()
    metadata["ended"] = run.outcome.reason
    truth = None
    if run.trace is not None:
        truth, match = link.require_harness().align_truth(
            columns["t"], columns["theta_m"], run.trace, run.opened.period_guess
        )
        columns.update(truth)
        metadata["truth_alignment"] = f"{match:.4f}"
    return make_log(columns, metadata, sampling_tolerance=math.inf), columns, truth


def session_summary(
    run: LoopRun,
    log: Log,
    truth: dict[str, Any] | None,
    *,
    native: bool,
    tip_radius: float | None = None,
) -> SessionSummary:
    """The figures every session's summary has (:func:`lbrtrack.live.summary.summarise`), the
    loop that ran, the real-time report and the truth alignment (a run that did not end
    ``done`` carries the reason as its JSON ``"warning"``).

    Parameters
    ----------
    run : LoopRun
        The loop's run.
    log : Log
        Its log (:func:`session_log`).
    truth : dict or None
        The aligned ground truth.
    native : bool
        Whether the native core ran the loop.
    tip_radius : float, optional
        A1's tip radius for the tip error, m.
    """
    summary = summarise(
        log,
        run.client,
        run.client_stats,
        run.outcome,
        truth=truth,
        emulator_stats=run.emulator_stats,
        tip_radius=tip_radius,
    )
    report = run.session.realtime_report
    realtime = report if isinstance(report, dict) or report is None else report.as_dict()
    truth_figures = summary.truth
    if truth_figures is not None and "truth_alignment" in log.metadata:
        alignment = float(log.metadata["truth_alignment"])
        truth_figures = replace(truth_figures, alignment=alignment)
    return replace(summary, loop=LoopKind.of(native), realtime=realtime, truth=truth_figures)


def write_outputs(
    log: Log,
    summary: SessionSummary,
    run: LoopRun,
    *,
    log_path: str | Path | None,
    stream_path: str | Path | None,
    recorder: Any,
    controller: dict[str, Any],
    target_stats: dict[str, Any] | None,
    stream_comment: str,
    mapping: Any = None,
) -> tuple[Log, SessionSummary]:
    """Write the log (with its controller and statistics extras) and the target stream
    (``FILE.targets.csv`` beside the log unless ``stream_path``); the log as written and the
    summary with the files written (``log``, ``target_stream``; None when not written).

    Parameters
    ----------
    log, summary, run
        The session's log, summary and loop run.
    log_path : str or Path, optional
        Where to write the log (CSV, or MCAP by the extension).
    stream_path : str or Path, optional
        Where to write the received target samples.
    recorder : SampleRecorder or None
        The received target samples (None without a live target).
    controller : dict
        The MCAP log's ``/controller`` message.
    target_stats : dict or None
        The conditioner's statistics.
    stream_comment : str
        The target stream file's comment line.
    mapping : object, optional
        A live target's mapping (its ``base_from_tracker`` goes into the provenance).
    """
    out_log = Path(log_path) if log_path is not None else None
    if out_log is not None:
        figures = summary.as_dict()
        log = write_log(
            out_log,
            log,
            session_provenance(figures, mapping),
            target_stream=_target_stream(recorder, log, out_log),
            controller=controller,
            statistics={
                "client": run.client_stats,
                "emulator": run.emulator_stats,
                "target": target_stats,
                "summary": figures,
            },
        )
        summary = replace(summary, log=str(out_log))
    out_stream = None
    if recorder is not None and (stream_path is not None or out_log is not None):
        out_stream = (
            Path(stream_path)
            if stream_path is not None
            else out_log.with_name(out_log.stem + ".targets.csv")  # type: ignore[union-attr]
        )
        recorder.write(out_stream, comment=stream_comment)
        summary = replace(summary, target_stream=str(out_stream))
    return log, summary


def _target_stream(recorder: Any, log: Log, path: Path) -> list[dict] | None:
    """``track``'s received target samples as the MCAP log's ``/target/stream`` messages, at
    the robot time of their receipt (the log's ``t_local`` maps the local clock); None for a
    CSV log (the stream goes beside it) or a run without a live target."""
    from lbrtrack.recording.log import is_mcap

    if recorder is None or not is_mcap(path) or "t_local" not in log.columns or not len(log):
        return None
    from lbrtrack.recording.channels import target_stream_messages

    return target_stream_messages(recorder.samples(), log.column("t_local"), log.t)
