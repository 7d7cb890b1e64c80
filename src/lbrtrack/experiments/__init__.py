"""The paper's experiments on the simulator (Sec. V, Fig. 8): runner, metrics, tracker, plot;
``feasibility``: a reference checked against the joint's limits before it runs."""

from lbrtrack.experiments.metrics import (
    DEFAULT_BAND_HZ,
    TrackingMetrics,
    band_rms,
    tracking_metrics,
)
from lbrtrack.experiments.runner import (
    EXPERIMENT_CONTROLLERS,
    POSITION_MODE,
    TrackingResult,
    TrackingRun,
    friction_from_simulation,
    run_controller,
    run_tracking,
)
from lbrtrack.experiments.tracker import OpticalTracker

__all__ = [
    "DEFAULT_BAND_HZ",
    "EXPERIMENT_CONTROLLERS",
    "POSITION_MODE",
    "OpticalTracker",
    "TrackingMetrics",
    "TrackingResult",
    "TrackingRun",
    "band_rms",
    "friction_from_simulation",
    "run_controller",
    "run_tracking",
    "tracking_metrics",
]
