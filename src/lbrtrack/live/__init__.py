"""Live FRI runs: the glue between the FRI client and the controllers, trajectories, targets,
identification experiments and the emulator.

- :mod:`~lbrtrack.live.client`: :class:`TrackingClient`, the 1 kHz ``LBRClient``: A1 follows
  the desired motion with a tracking controller, A2-A7 hold, bumpless re-anchoring at the
  measured link estimate on every resync, a preallocated log; :class:`PositionClient`, the
  built-in position mode through FRI (the baseline).
- :mod:`~lbrtrack.live.desired`: :class:`AnchoredTrajectory` (relative trajectory),
  :class:`LiveTarget` (conditioned target, read without waiting), :class:`ReanchorBlend`.
- :mod:`~lbrtrack.live.link`: :class:`LinkSettings` (a robot, or the in-process emulator of
  an emulator harness passed in as ``LinkSettings(harness=...)``), :func:`open_link`.
- :mod:`~lbrtrack.live.settings`: :class:`RunSettings` (one frozen input object per run),
  :class:`TargetSettings` (source, mapping, conditioning).
- :mod:`~lbrtrack.live.native_loop`: the native core's sessions (the compiled backend).
- :mod:`~lbrtrack.live.session`: :func:`run_session` / :func:`run_tracking_session` ->
  :class:`SessionResult`, :func:`run_excitation_session` -> ``Log``, the run loop.
- :mod:`~lbrtrack.live.result`: :class:`SessionSummary`, the typed figures of a session (its
  JSON: :meth:`~lbrtrack.live.result.SessionSummary.as_dict`).
- :mod:`~lbrtrack.live.summary`: :class:`SessionResult`, :func:`summarise`.
- :mod:`~lbrtrack.live.status`: the live status line.

See ``docs/live.md``.
"""

from lbrtrack.live.client import (
    LOG_EXTRA,
    PositionClient,
    TrackingClient,
    build_controllers,
    guarded_limits,
)
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget, ReanchorBlend
from lbrtrack.live.link import LinkSettings, SessionError, is_emulator, open_link, parse_robot
from lbrtrack.live.result import SessionSummary
from lbrtrack.live.session import (
    LoopOutcome,
    run_excitation_session,
    run_session,
    run_tracking_session,
)
from lbrtrack.live.settings import POSITION_MODE, RunSettings, TargetSettings
from lbrtrack.live.summary import SessionResult, summarise
from lbrtrack.targets.status import TARGET_CODES, TargetStatus, target_code

__all__ = [
    "LOG_EXTRA",
    "POSITION_MODE",
    "TARGET_CODES",
    "AnchoredTrajectory",
    "LinkSettings",
    "LiveTarget",
    "LoopOutcome",
    "PositionClient",
    "ReanchorBlend",
    "RunSettings",
    "SessionError",
    "SessionResult",
    "SessionSummary",
    "TargetSettings",
    "TargetStatus",
    "TrackingClient",
    "build_controllers",
    "guarded_limits",
    "is_emulator",
    "open_link",
    "parse_robot",
    "run_excitation_session",
    "run_session",
    "run_tracking_session",
    "summarise",
    "target_code",
]
