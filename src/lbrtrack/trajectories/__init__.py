"""Desired link trajectories theta_l,des(t) with consistent derivatives up to snap.

Each trajectory fills a preallocated :class:`~lbrtrack.core.reference.Reference` in
place (:meth:`Trajectory.sample`, for the 1 kHz loop) and evaluates on arrays offline
(:meth:`Trajectory.evaluate`).

- :class:`AccelSquareWave`: the paper's acceleration square wave (Sec. V, Fig. 8).
- :class:`Sinusoid`, :class:`MinimumJerk`: smooth test motions.
- :class:`SampledTrajectory`: a uniform table read at the nearest point (the native core's form).
- :func:`load_csv_trajectory` / :func:`replay_from_samples`: a recorded path, spline-tabulated.
"""

from lbrtrack.trajectories.base import DERIVATIVE_NAMES, Trajectory
from lbrtrack.trajectories.minjerk import MinimumJerk
from lbrtrack.trajectories.replay import (
    TabulatedTrajectory,
    load_csv_trajectory,
    replay_from_samples,
)
from lbrtrack.trajectories.sampled import SampledTrajectory
from lbrtrack.trajectories.sinusoid import Sinusoid
from lbrtrack.trajectories.square import AccelSquareWave

__all__ = [
    "DERIVATIVE_NAMES",
    "AccelSquareWave",
    "MinimumJerk",
    "SampledTrajectory",
    "Sinusoid",
    "TabulatedTrajectory",
    "Trajectory",
    "load_csv_trajectory",
    "replay_from_samples",
]
