"""Hand targets: sources (NatNet, UDP, CSV replay, synthetic), the hand-to-joint mapping, and
the conditioning that turns samples into a smooth, limited, latency-compensated joint target
that the 1 kHz loop reads without waiting (see docs/targets.md)."""

from lbrtrack.targets.conditioning import ConditioningConfig, TargetConditioner, TargetPump
from lbrtrack.targets.handoff import LatestTarget
from lbrtrack.targets.mapping import (
    A1PointingMapping,
    FrameTransform,
    JointTargetMapping,
    UnmappableTargetError,
)
from lbrtrack.targets.sample import TargetSample, TargetSource
from lbrtrack.targets.status import TARGET_CODES, TargetStatus, target_code

__all__ = [
    "TARGET_CODES",
    "A1PointingMapping",
    "ConditioningConfig",
    "FrameTransform",
    "JointTargetMapping",
    "LatestTarget",
    "TargetConditioner",
    "TargetPump",
    "TargetSample",
    "TargetSource",
    "TargetStatus",
    "UnmappableTargetError",
    "target_code",
]
