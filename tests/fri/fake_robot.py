"""A tiny fake robot for the client tests: a UDP socket on 127.0.0.1 that sends monitoring
messages and reads the replies (single-threaded: the test alternates robot and client)."""

from __future__ import annotations

import socket

from lbrtrack.fri.protocol import (
    CommandData,
    CommandDecoder,
    FriDecodeError,
    MonitoringData,
    MonitoringEncoder,
)
from lbrtrack.fri.schema import ClientCommandMode, ConnectionQuality, OverlayType, SessionState

Q0 = [0.1, -0.2, 0.3, -1.2, 0.5, 0.6, -0.7]


class FakeRobot:
    def __init__(self, version: str) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.address = self.sock.getsockname()
        self.encoder = MonitoringEncoder(version)
        self.decoder = CommandDecoder(version)
        self.client: tuple[str, int] | None = None
        self.seq = 0
        self.data = MonitoringData(
            session_state=SessionState.MONITORING_READY,
            quality=ConnectionQuality.EXCELLENT,
            send_period_ms=1,
            receive_multiplier=1,
            measured_joint_position=list(Q0),
            measured_torque=[0.0] * 7,
            commanded_joint_position=list(Q0),
            commanded_torque=[0.0] * 7,
        )

    def commanding(self, state: SessionState, mode: ClientCommandMode) -> None:
        self.data.session_state = state
        self.data.ipo_joint_position = list(self.data.measured_joint_position)
        self.data.client_command_mode = mode
        self.data.overlay_type = OverlayType.JOINT

    def send(self, skip: int = 0, **changes: object) -> int:
        """Send the next monitoring message (``skip`` sequence numbers left out)."""
        for key, value in changes.items():
            setattr(self.data, key, value)
        self.seq += skip
        self.data.sequence_counter = self.seq
        self.sock.sendto(self.encoder.encode(self.data), self.client)
        self.seq += 1
        return self.data.sequence_counter

    def receive(self, timeout: float = 1.0) -> CommandData | None:
        self.sock.settimeout(timeout)
        try:
            datagram, _ = self.sock.recvfrom(2048)
        except TimeoutError:
            return None
        try:
            return self.decoder.decode(datagram)
        except FriDecodeError as exc:  # a test failure, reported with the reason
            raise AssertionError(f"client sent a bad datagram: {exc}") from exc

    def close(self) -> None:
        self.sock.close()
