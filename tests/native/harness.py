"""A scripted robot for differential tests: one emulated arm, monitoring datagrams in lockstep.

Both client paths see the same datagrams; the Python path through a real loopback socket
(``FriSession.step``), the native one through ``Session.process`` (no socket). The robot applies
the Python path's reply, so as long as the replies agree byte for byte the streams are equal.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass

from lbrtrack.emulator.config import arm_config
from lbrtrack.emulator.robot import EmulatedArm
from lbrtrack.fri.protocol import CommandDecoder, MonitoringData, MonitoringEncoder
from lbrtrack.fri.schema import ClientCommandMode, ConnectionQuality, OverlayType, SessionState

READY = SessionState.MONITORING_READY
WAIT = SessionState.COMMANDING_WAIT
ACTIVE = SessionState.COMMANDING_ACTIVE


@dataclass
class Step:
    """One scripted cycle: the session state, how far the counter jumps, and extras."""

    state: int
    jump: int = 1
    duplicate: bool = False
    receive_multiplier: int | None = None


def script(active: int = 400) -> list[Step]:
    """Monitoring, waiting, commanding with a gap, a duplicate, a drop-out and a re-entry,
    a stretch with receive multiplier 2."""
    s = [Step(READY)] * 5 + [Step(WAIT)] * 3 + [Step(ACTIVE)] * active
    s += [Step(ACTIVE, jump=6)] + [Step(ACTIVE)] * 50 + [Step(ACTIVE, duplicate=True)]
    s += [Step(ACTIVE)] * 50 + [Step(ACTIVE, jump=2)] + [Step(ACTIVE)] * 30
    s += [Step(READY)] * 20 + [Step(WAIT)] * 5 + [Step(ACTIVE)] * 200
    s += [Step(ACTIVE, receive_multiplier=2)] * 40 + [Step(ACTIVE)] * 40
    return s


class ScriptedRobot:
    """An emulated arm (torque or position mode) that encodes its state per scripted step."""

    def __init__(self, version: str, mode: str = "torque", seed: int = 3) -> None:
        self.arm = EmulatedArm(arm_config(mode, seed=seed), 1)
        self.mode = mode
        self.enc = MonitoringEncoder(version)
        self.dec = CommandDecoder(version)
        self.seq = 0
        self.data = MonitoringData()

    def datagram(self, step: Step) -> bytes:
        self.seq += 0 if step.duplicate else step.jump
        d = self.data
        arm = self.arm
        d.sequence_counter = self.seq
        d.session_state = step.state
        d.quality = ConnectionQuality.EXCELLENT
        d.send_period_ms = 1
        d.receive_multiplier = step.receive_multiplier
        d.measured_joint_position = list(arm.measured_position)
        d.measured_torque = list(arm.measured_torque)
        d.commanded_joint_position = list(arm.commanded_position)
        d.commanded_torque = list(arm.commanded_torque)
        d.external_torque = [0.0] * 7
        if step.state in (WAIT, ACTIVE):
            d.ipo_joint_position = list(arm.ipo_position)
            d.client_command_mode = (
                ClientCommandMode.TORQUE if self.mode == "torque" else ClientCommandMode.POSITION
            )
            d.overlay_type = OverlayType.JOINT
        else:
            d.ipo_joint_position = d.client_command_mode = d.overlay_type = None
        return self.enc.encode(d)

    def apply(self, step: Step, reply: bytes | None) -> None:
        if step.state == ACTIVE and reply is not None:
            cmd = self.dec.decode(reply)
            self.arm.command(cmd.joint_position, cmd.joint_torque)
        elif step.state != ACTIVE:
            self.arm.hold()
        self.arm.advance()


class LoopbackRobot:
    """The robot's end of a loopback UDP pair for a Python ``FriSession``."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]

    def exchange(self, session, datagram: bytes) -> bytes | None:
        """Send ``datagram``, run one session step, return the reply (None if none)."""
        self.sock.sendto(datagram, session.local_address)
        session.step(5.0)
        try:
            return self.sock.recv(2048)
        except BlockingIOError:
            return None

    def close(self) -> None:
        self.sock.close()
