"""The robot side of FRI: an emulated LBR iiwa controller any FRI client can connect to.

- :mod:`~lbrtrack.emulator.server`: :class:`Emulator`, the UDP loop (start/stop/run, statistics).
- :mod:`~lbrtrack.emulator.config`: :class:`EmulatorConfig` (network, version, period, clock, arm).
- :mod:`~lbrtrack.emulator.session`: the session states and their rules.
- :mod:`~lbrtrack.emulator.quality`: connection quality from reply timeliness and loss.
- :mod:`~lbrtrack.emulator.robot`: seven simulated joints, command checks, hold.
- :mod:`~lbrtrack.emulator.clock`: real-time and lockstep clocks.
- :mod:`~lbrtrack.emulator.faults`: lost, delayed, duplicated, reordered datagrams; restarts.
- :mod:`~lbrtrack.emulator.stats`: counters and the response-time histogram.

The vendor-like test client is :class:`lbrtrack.testing.reference_client.ReferenceClient`.
See ``docs/emulator.md``.
"""

from lbrtrack.emulator.config import EmulatorConfig, arm_config
from lbrtrack.emulator.faults import FaultConfig, FaultSpec
from lbrtrack.emulator.quality import ConnectionQuality, QualityEstimator, QualityThresholds
from lbrtrack.emulator.robot import ArmConfig, EmulatedArm, default_joint_configs
from lbrtrack.emulator.server import Emulator, EmulatorError
from lbrtrack.emulator.session import SessionMachine, SessionPolicy, SessionState, Transition
from lbrtrack.emulator.stats import EmulatorStats, ResponseHistogram

__all__ = [
    "ArmConfig",
    "ConnectionQuality",
    "EmulatedArm",
    "Emulator",
    "EmulatorConfig",
    "EmulatorError",
    "EmulatorStats",
    "FaultConfig",
    "FaultSpec",
    "QualityEstimator",
    "QualityThresholds",
    "ResponseHistogram",
    "SessionMachine",
    "SessionPolicy",
    "SessionState",
    "Transition",
    "arm_config",
    "default_joint_configs",
]
