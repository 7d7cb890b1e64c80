"""The link to the robot: KUKA's Fast Robot Interface (FRI).

- :mod:`lbrtrack.fri.schema`: the project's wire schema for FRI 1.11, 1.14-1.16, 2.5, 2.7, enums.
- :mod:`lbrtrack.fri.protocol`: validated encode/decode of monitoring and command datagrams.

See ``docs/fri.md``.
"""

from lbrtrack.fri.protocol import (
    REJECT_REASONS,
    CommandData,
    CommandDecoder,
    CommandEncoder,
    FriDecodeError,
    FriEncodeError,
    MonitoringData,
    MonitoringDecoder,
    MonitoringEncoder,
    decode_command,
    decode_monitoring,
    encode_command,
    encode_monitoring,
)
from lbrtrack.fri.schema import (
    COMMAND_MESSAGE_ID,
    MAX_DATAGRAM_SIZE,
    MONITORING_MESSAGE_ID,
    NUMBER_OF_JOINTS,
    ClientCommandMode,
    ConnectionQuality,
    ControlMode,
    DriveState,
    FriVersion,
    OperationMode,
    OverlayType,
    SafetyState,
    SessionState,
)

__all__ = [
    "COMMAND_MESSAGE_ID",
    "MAX_DATAGRAM_SIZE",
    "MONITORING_MESSAGE_ID",
    "NUMBER_OF_JOINTS",
    "REJECT_REASONS",
    "ClientCommandMode",
    "CommandData",
    "CommandDecoder",
    "CommandEncoder",
    "ConnectionQuality",
    "ControlMode",
    "DriveState",
    "FriDecodeError",
    "FriEncodeError",
    "FriVersion",
    "MonitoringData",
    "MonitoringDecoder",
    "MonitoringEncoder",
    "OperationMode",
    "OverlayType",
    "SafetyState",
    "SessionState",
    "decode_command",
    "decode_monitoring",
    "encode_command",
    "encode_monitoring",
]
