"""Live FRI runs: the glue between the FRI client and the controllers, trajectories, targets,
identification experiments and the emulator.

- :mod:`~lbrtrack.live.client`: :class:`TrackingClient`, the 1 kHz ``LBRClient``: A1 follows
  the desired motion with a tracking controller, A2-A7 hold, bumpless re-anchoring at the
  measured link estimate on every resync, a preallocated log; :class:`PositionClient`, the
  built-in position mode through FRI (the baseline).
- :mod:`~lbrtrack.live.desired`: :class:`AnchoredTrajectory` (relative trajectory),
  :class:`LiveTarget` (conditioned target, read without waiting), :class:`ReanchorBlend`.
- :mod:`~lbrtrack.live.session`: :func:`run_tracking_session` -> :class:`SessionResult`,
  :func:`run_excitation_session` -> ``Log``; :class:`LinkSettings` (robot or in-process
  lockstep emulator), :class:`TargetSettings` (source, mapping, conditioning).
- :mod:`~lbrtrack.live.status`: the live status line.

See ``docs/live.md``.
"""

from lbrtrack.live.client import (
    LOG_EXTRA,
    TARGET_CODES,
    PositionClient,
    TrackingClient,
    build_controllers,
    guarded_limits,
    target_code,
)
from lbrtrack.live.desired import AnchoredTrajectory, LiveTarget, ReanchorBlend
from lbrtrack.live.session import (
    POSITION_MODE,
    TRUTH_COLUMNS,
    LinkSettings,
    LoopOutcome,
    SessionError,
    SessionResult,
    TargetSettings,
    align_truth,
    default_emulator,
    is_emulator,
    parse_robot,
    run_excitation_session,
    run_tracking_session,
    summarise,
)

__all__ = [
    "LOG_EXTRA",
    "POSITION_MODE",
    "TARGET_CODES",
    "TRUTH_COLUMNS",
    "AnchoredTrajectory",
    "LinkSettings",
    "LiveTarget",
    "LoopOutcome",
    "PositionClient",
    "ReanchorBlend",
    "SessionError",
    "SessionResult",
    "TargetSettings",
    "TrackingClient",
    "align_truth",
    "build_controllers",
    "default_emulator",
    "guarded_limits",
    "is_emulator",
    "parse_robot",
    "run_excitation_session",
    "run_tracking_session",
    "summarise",
    "target_code",
]
