"""A scripted robot for differential tests: one emulated arm, monitoring datagrams in lockstep.

Both client paths see the same datagrams; the Python path through a real loopback socket
(``FriSession.step``), the native one through ``Session.process`` (no socket). The robot applies
the Python path's reply, so as long as the replies agree byte for byte the streams are equal.
"""

from __future__ import annotations

import math
import socket
from collections.abc import Callable
from dataclasses import dataclass

from lbrtrack.control.runtime import IIWA14_LIMITS
from lbrtrack.emulator.config import arm_config
from lbrtrack.emulator.robot import EmulatedArm
from lbrtrack.fri.client import ClientConfig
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


#: The arm pair's live targets run on robot time plus this (s).
ARM_CLOCK_OFFSET = 100.0


def loopback_config(
    loop: LoopbackRobot, mode: str, version: str = "2.7", **options: object
) -> ClientConfig:
    """The Python session's :class:`~lbrtrack.fri.client.ClientConfig` towards ``loop``
    (FRI ``version``, ``mode``; ``options`` more fields), gaps from counters only."""
    return ClientConfig(
        robot_host="127.0.0.1",
        robot_port=loop.port,
        port=0,
        bind_host="127.0.0.1",
        version=version,
        mode=mode,
        gap_timeout_s=1e6,  # gaps from counters only: no wall clock in the comparison
        **options,
    )


def _arm_targets(session):  # type: ignore[no-untyped-def]
    """Seven Python and seven native latest-target slots, and the targets' clock (robot time
    of ``session`` + :data:`ARM_CLOCK_OFFSET`, s)."""
    from lbrtrack.live.native_loop import NativeLatestTarget
    from lbrtrack.targets.handoff import LatestTarget

    latest_py = [LatestTarget(math.nan) for _ in range(7)]
    latest_nat = [NativeLatestTarget(math.nan) for _ in range(7)]

    def clock() -> float:
        return session.state.t + ARM_CLOCK_OFFSET

    return latest_py, latest_nat, clock


def same_logs(client, native, skip: tuple[str, ...] = ()) -> dict:  # type: ignore[no-untyped-def]
    """Drain ``native``'s log ring and check its log against the Python ``client``'s: the same
    columns, each equal to the bit (but those named in ``skip``); returns the Python columns."""
    import numpy as np

    native.drain()
    py_cols = client.log.columns()
    nat_cols = native.log.columns()
    assert set(py_cols) == set(nat_cols)
    for name in py_cols:
        if name not in skip:
            np.testing.assert_array_equal(nat_cols[name], py_cols[name], err_msg=name)
    return py_cols


@dataclass
class ArmPair:
    """The coupled emulated arm (2.7, torque mode, start pose) scripted into a Python
    :class:`~lbrtrack.live.arm.ArmTrackingClient` session and a native arm session, both with
    seven live targets; :meth:`publish` moves every joint's target (a sine per joint)."""

    robot: ScriptedRobot
    loop: LoopbackRobot
    session: object
    client: object
    native: object
    latest_py: list
    latest_nat: list

    def publish(self, now: float) -> None:
        """The targets at local time ``now`` (s): joint i a 0.15 rad sine at 1 + 0.3 i rad/s."""
        from lbrtrack.live.arm_session import ARM_START_POSE

        for i in range(7):
            w = 1.0 + 0.3 * i
            t = now - ARM_CLOCK_OFFSET
            seg = (now - 0.002, ARM_START_POSE[i] + 0.15 * math.sin(w * t),
                   0.15 * w * math.cos(w * t), 0.0, 0.0, "ok")  # fmt: skip
            self.latest_py[i].publish(seg)
            self.latest_nat[i].publish(seg)


def stream_pair(
    pair: ArmPair,
    steps: list[Step],
    *,
    stop: int = 640,
    extra: Callable[[int, float, ArmPair], None] | None = None,
) -> tuple[list[tuple[int, Step, bytes | None]], dict]:
    """Stream ``steps`` into both sessions of ``pair`` in lockstep (every joint's target at
    250 Hz for 20 < k < ``stop``, then ``extra(k, now, pair)`` each cycle, ``now`` the targets'
    clock): the replies agree byte for byte every cycle, then the logs column for column and
    the Python client counted no error. Returns ``(k, step, reply)`` per cycle and the Python
    log's columns."""
    robot, loop, session = pair.robot, pair.loop, pair.session
    client, native = pair.client, pair.native
    session.open()
    cycles = []
    try:
        for k, step in enumerate(steps):
            now = session.state.t + ARM_CLOCK_OFFSET
            if k % 4 == 0 and 20 < k < stop:
                pair.publish(now)
            if extra is not None:
                extra(k, now, pair)
            d = robot.datagram(step)
            a = loop.exchange(session, d)
            b = native.process(d, k * 1_000_000)
            assert a == b, f"cycle {k}: replies differ"
            cycles.append((k, step, a))
            robot.apply(step, a)
    finally:
        session.close()
        loop.close()
    py_cols = same_logs(client, native)
    assert client.errors == 0
    return cycles, py_cols


def arm_pair(
    controller: str,
    mass: float,
    *,
    core_gravity: bool,
    schedule: bool = False,
    replace_joint: tuple[int, object] | None = None,
    **options: object,
) -> ArmPair:
    """Both sessions on the coupled arm with a ``mass`` kg tool (centre of mass 6 cm out);
    the Python client's ``g(q)`` (and with ``schedule`` its ``M_ii(q)`` of the live gain
    schedule) is the core's own (bit-identical loops) with ``core_gravity``, else pinocchio's
    (as ``run_arm_session`` gives it). ``options``: ``ControllerSettings`` fields of every joint;
    ``replace_joint``: ``(joint, controller)``, that joint's controller instead (0-based)."""
    import numpy as np

    from lbrtrack import _core
    from lbrtrack.fri.client import FriSession
    from lbrtrack.live.arm import ArmTrackingClient
    from lbrtrack.live.arm_session import ARM_START_POSE, scheduled_params
    from lbrtrack.live.client import build_controllers
    from lbrtrack.live.desired import LiveTarget
    from lbrtrack.live.native_loop import NativeArmTrackingSession
    from lbrtrack.model.rigid import ArmDynamics, Payload
    from lbrtrack.model.robot import load_robot_model
    from lbrtrack.simulation import ARM_PARAMS

    dyn = ArmDynamics(load_robot_model("iiwa14"), payload=Payload(mass, (0.0, 0.0, 0.06)))
    rows = dyn.link_rows()
    grav = dyn.gravity_constant

    def gravity_core(q):  # type: ignore[no-untyped-def]
        return _core.arm_gravity(rows.ravel().tolist(), grav, list(q))

    robot = ScriptedRobot("2.7", "torque")
    robot.arm = EmulatedArm(
        arm_config(
            "torque",
            seed=3,
            dynamics="coupled",
            initial_position=ARM_START_POSE,
            payload_mass=mass,
            payload_com=(0.0, 0.0, 0.06),
        ),
        1,
    )
    loop = LoopbackRobot()
    cfg = loopback_config(loop, "torque")
    params7 = scheduled_params(controller, ARM_PARAMS, dyn.mass_matrix(np.array(ARM_START_POSE)))
    # a live schedule is a continuous placement: its controllers run the filter-aware design
    live = {"design_method": "filter-aware"} if schedule else {}
    controllers = build_controllers(controller, params7, **options, **live)
    if replace_joint is not None:
        controllers = list(controllers)
        controllers[replace_joint[0]] = replace_joint[1]
    gains = None
    mass_diagonal = None
    if schedule:
        from lbrtrack.control.gains import PAPER_FSF_POLES_HZ
        from lbrtrack.control.runtime.schedule import build_arm_schedule

        gains = build_arm_schedule(
            controller, ARM_PARAMS, controllers, dyn.mass_matrix, ARM_START_POSE,
            dyn.robot.position_max, poles_hz=PAPER_FSF_POLES_HZ, design_cutoff_hz=50.0,
        )  # fmt: skip
        which = [int(x) for x in gains.scheduled]
        flat = rows.ravel().tolist()
        if core_gravity:

            def mass_diagonal(q):  # type: ignore[no-untyped-def]
                return _core.arm_mass_diagonal(flat, list(q), which)
        else:

            def mass_diagonal(q):  # type: ignore[no-untyped-def]
                return np.diag(dyn.mass_matrix(np.asarray(q)))

    session = FriSession(cfg)
    latest_py, latest_nat, clock = _arm_targets(session)
    client = ArmTrackingClient(
        controllers,
        [LiveTarget(x, clock) for x in latest_py],
        gravity=gravity_core if core_gravity else dyn.gravity,
        schedule=gains,
        mass_diagonal=mass_diagonal,
        clock=clock,
    )
    native = NativeArmTrackingSession(
        cfg,
        [LiveTarget(x, clock) for x in latest_nat],
        controllers=controllers,
        gravity_rows=rows,
        gravity=grav,
        schedule=gains,
        robot_clock_offset=ARM_CLOCK_OFFSET,
        connect_robot=False,
    )
    session.client = client
    return ArmPair(robot, loop, session, client, native, latest_py, latest_nat)


#: The position guard's per-axis speed limits (rad/s): the iiwa 14's, as ``track --arm`` sets.
POSITION_VMAX = tuple(v.velocity for v in IIWA14_LIMITS)


def arm_position_pair() -> ArmPair:
    """Both position-mode sessions on the coupled emulated arm at the start pose, with seven
    live targets on robot time + :data:`ARM_CLOCK_OFFSET`."""
    from lbrtrack.fri.client import FriSession
    from lbrtrack.fri.guard import GuardLimits
    from lbrtrack.live.arm import ArmPositionClient
    from lbrtrack.live.arm_session import ARM_START_POSE
    from lbrtrack.live.desired import LiveTarget
    from lbrtrack.live.native_loop import NativeArmPositionSession
    from lbrtrack.simulation import ARM_PARAMS

    robot = ScriptedRobot("2.7", "position")
    robot.arm = EmulatedArm(
        arm_config("position", seed=3, dynamics="coupled", initial_position=ARM_START_POSE), 1
    )
    loop = LoopbackRobot()
    cfg = loopback_config(loop, "position", guard=GuardLimits(max_joint_velocity=POSITION_VMAX))
    session = FriSession(cfg)
    latest_py, latest_nat, clock = _arm_targets(session)
    client = ArmPositionClient(ARM_PARAMS, [LiveTarget(x, clock) for x in latest_py], clock=clock)
    native = NativeArmPositionSession(
        cfg,
        [LiveTarget(x, clock) for x in latest_nat],
        params=ARM_PARAMS,
        robot_clock_offset=ARM_CLOCK_OFFSET,
        connect_robot=False,
    )
    session.client = client
    return ArmPair(robot, loop, session, client, native, latest_py, latest_nat)
