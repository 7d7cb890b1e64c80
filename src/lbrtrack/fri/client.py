"""The FRI client session: follows the robot's session states and answers every cycle.

Usage (a tracking controller on the robot, torque mode)::

    config = ClientConfig(robot_host="192.170.10.2", version="1.15", mode="torque")
    with FriSession(config, ControllerClient(my_controller)) as session:
        stats = session.run(duration_s=60.0)          # Ctrl-C stops it cleanly

Hooks (as the vendor SDK's ``LBRClient``): subclass :class:`LBRClient` and override
``on_state_change``, ``resync``, ``monitor``, ``wait_for_command``, ``command``. Each hook gets
the :class:`RobotState` (measured ``theta_m`` rad, ``tau_J`` N m with ``torque_sign`` applied,
robot time ``t`` s, ...) and, where it commands, the :class:`RobotCommand` whose lists it may
overwrite. Before every hook the command is pre-filled with the safe default, so a hook that
sets nothing holds the arm and a command is never left over from an earlier cycle:

- torque mode (robot's ``clientCommandMode`` TORQUE): joint position = measured position
  (+ optional dither), joint torque = 0; **both** are sent every cycle, waiting included;
- position mode: joint position = the robot's interpolated position ``ipoData.jointPosition``;
- MONITORING_*: 1.x echoes ``commandedJointPosition`` as ``jointPosition``, 2.x sends a
  header-only command; IDLE: nothing is sent.

Pluggable controllers (:class:`TorqueController`): ``reset(t, theta_m, tau_J)`` and
``step(t, theta_m, tau_J, tau_d)`` writing seven torques (N m) into the preallocated ``tau_d``.
:class:`ControllerClient` calls them from the hooks.

Per cycle the session: takes the newest valid datagram (by sequence counter) from the robot
address (the other queued ones are skipped as stale, foreign ones and rejected ones counted),
checks it is plausible (:meth:`FriSession._plausible`), detects gaps (sequence counter jump
of more than ``max_missed`` + 1, a counter that runs backwards by more than the reorder
window, a silence over ``gap_timeout_s``, (re-)entry into COMMANDING_*), on a gap
re-starts the hooks and the guard from the measured state (``resync``), applies
``receiveMultiplier`` (hooks every message, a reply every n-th one), guards the command
(:mod:`lbrtrack.fri.guard`), encodes and replies to the address the datagram came from, and
records the statistics (:mod:`lbrtrack.fri.stats`). Duplicated or late reordered datagrams are
not answered (the robot has its answer already). Hook exceptions are caught: the safe default
command is sent and the next cycle resyncs. Robot time ``t`` advances by the sequence-counter
difference times the send period (one period after a confirmed jump beyond ``max_jump``), so
it is the same in real time and in a lockstep emulator.
"""

from __future__ import annotations

import math
import select
import signal
import socket
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

from lbrtrack.core.vocabulary import EndReason
from lbrtrack.errors import ParameterError
from lbrtrack.fri.guard import CommandGuard, GuardLimits, MeasurementCheck
from lbrtrack.fri.protocol import (
    CommandData,
    CommandEncoder,
    FriDecodeError,
    FriEncodeError,
    MonitoringData,
    MonitoringDecoder,
)
from lbrtrack.fri.rt import RealtimeOptions, RealtimeReport, realtime
from lbrtrack.fri.schema import (
    DEFAULT_FRI_VERSION,
    MAX_DATAGRAM_SIZE,
    NUMBER_OF_JOINTS,
    ClientCommandMode,
    FriVersion,
    SessionState,
)
from lbrtrack.fri.stats import SessionStats

__all__ = [
    "REORDER_WINDOW",
    "ClientConfig",
    "ControllerClient",
    "FriSession",
    "LBRClient",
    "RobotCommand",
    "RobotState",
    "TorqueController",
]


_N = NUMBER_OF_JOINTS
_IDLE = SessionState.IDLE
_WAIT = SessionState.COMMANDING_WAIT
_ACTIVE = SessionState.COMMANDING_ACTIVE
_COMMANDING_STATES = (_WAIT, _ACTIVE)
_MONITORING_STATES = (SessionState.MONITORING_WAIT, SessionState.MONITORING_READY)
_TORQUE = ClientCommandMode.TORQUE
_POSITION = ClientCommandMode.POSITION
_WRENCH = ClientCommandMode.WRENCH
_U32 = 0xFFFFFFFF
#: A counter this many messages (or fewer) behind the last one is a reordered datagram.
REORDER_WINDOW = 8
_MODES = {"torque": _TORQUE, "position": _POSITION}
#: Why a session ended when too many measurements in a row were implausible.
IMPLAUSIBLE_END = EndReason.IMPLAUSIBLE.label


def implausible_reason(run: int, joint: int, unconfirmed: int) -> str:
    """The end reason (both paths): ``run`` implausible samples in a row (the last refused on
    joint index ``joint``), or, with ``run`` 0, ``unconfirmed`` samples without a confirmed
    state."""
    if run > 0:
        return f"{IMPLAUSIBLE_END} ({run} samples in a row, the last refused on A{joint + 1})"
    return f"{IMPLAUSIBLE_END} (no confirmed state for {unconfirmed} samples)"


class TorqueController(Protocol):
    """A joint-torque controller the session can run (the tracking controllers, adapted).

    Units: ``t`` s (robot time), ``theta_m`` measured motor-side joint positions rad,
    ``tau_J`` measured joint torques N m (docs/conventions.md sign), ``tau_d`` commanded
    torques N m (written in place, seven values). Called on the 1 kHz path: no allocation,
    no I/O, never raise.
    """

    def reset(self, t: float, theta_m: Sequence[float], tau_J: Sequence[float]) -> None: ...

    def step(
        self, t: float, theta_m: Sequence[float], tau_J: Sequence[float], tau_d: list[float]
    ) -> None: ...


@dataclass(frozen=True, slots=True)
class ClientConfig:
    """Immutable description of one client session.

    ``robot_host``: the robot's address (only datagrams from ``robot_host:robot_port`` are
    accepted; ``robot_port`` defaults to ``port``, the robot sends from its FRI port).
    ``port``: local UDP port (30200), bound on ``bind_host``. ``version``: wire version.
    ``mode``: ``"torque"`` or ``"position"``, the command mode the client expects; if the robot
    announces another one the session only holds (counted ``mode_mismatch``).
    ``torque_sign``: +1 or -1, multiplies every torque read from the robot (docs/conventions.md).
    ``max_missed``: missed monitoring messages tolerated without resync. ``gap_timeout_s``:
    silence after which the next message resyncs. ``default_send_period_s``: used when the
    robot omits ``sendPeriod``. ``dither_rad`` / ``dither_hz``: torque-mode joint-position dither
    amplitude and frequency (0.1 rad at 1/(2 pi) Hz restores the friction compensation).
    ``poll_timeout_s``: longest wait in :meth:`FriSession.run` between stop-flag checks.

    Plausibility (nothing in FRI authenticates the robot, so a message is checked before it is
    trusted; see :meth:`FriSession._plausible`): a counter that jumps ahead by more than
    ``max_jump`` messages or runs backwards beyond the reorder window, and a step from
    MONITORING_* straight into COMMANDING_ACTIVE (a robot passes COMMANDING_WAIT; a client
    that starts while the robot commands sees COMMANDING_ACTIVE first, which is accepted) and a
    step from COMMANDING_* straight to IDLE (a robot ends the motion, MONITORING_*, before it
    closes the session; one forged IDLE must not end a run, and a robot that closes and falls
    silent ends it by silence), are
    acted on only once ``confirm``
    consecutive messages continue them (a real robot's restart or long outage does); a measured
    position beyond ``max_abs_position`` rad or a measured or reported commanded torque beyond
    ``max_abs_torque`` N m is never acted on. Such messages are counted ``implausible``.

    Measurements (:class:`lbrtrack.fri.guard.MeasurementCheck` with the guard's limits): a
    sample that no joint can reach from the last accepted one in the robot time between them
    is not passed on: the hooks see the last accepted measurement (counted
    ``measurement_held``; :attr:`RobotState.measurement_held`), and a state is *confirmed*
    (:attr:`RobotState.confirmed`) after ``confirm`` plausible samples in a row. More than
    ``max_implausible_run`` implausible samples in a row, or more than ``max_unconfirmed_run``
    samples in a row without a confirmed state (implausible ones coming between plausible
    ones), end the session: nothing more is answered (the robot's own hold and brake take
    over) and :attr:`FriSession.end_reason` says why.
    """

    robot_host: str
    port: int = 30200
    robot_port: int | None = None
    bind_host: str = "0.0.0.0"
    version: FriVersion | str = DEFAULT_FRI_VERSION
    mode: str = "torque"
    torque_sign: float = 1.0
    guard: GuardLimits = field(default_factory=GuardLimits)
    realtime: RealtimeOptions = field(default_factory=RealtimeOptions)
    max_missed: int = 2
    gap_timeout_s: float = 0.1
    default_send_period_s: float = 1e-3
    dither_rad: float = 0.0
    dither_hz: float = 1.0 / (2.0 * math.pi)
    poll_timeout_s: float = 0.05
    max_jump: int = 100
    confirm: int = 2
    max_abs_position: float = 3.5
    max_abs_torque: float = 1000.0
    max_implausible_run: int = 5
    max_unconfirmed_run: int = 50

    def __post_init__(self) -> None:
        object.__setattr__(self, "version", FriVersion.parse(self.version))
        if self.mode not in _MODES:
            raise ParameterError(f"mode must be 'torque' or 'position', got {self.mode!r}")
        if self.torque_sign not in (1.0, -1.0):
            raise ParameterError(f"torque_sign must be +1 or -1, got {self.torque_sign!r}")
        for name in ("port", "robot_port"):
            value = getattr(self, name)
            if value is not None and not 0 <= int(value) <= 65535:
                raise ParameterError(f"{name} must be a UDP port 0..65535, got {value!r}")
        if int(self.max_missed) < 0:
            raise ParameterError(f"max_missed must be >= 0, got {self.max_missed!r}")
        for name in ("gap_timeout_s", "default_send_period_s", "poll_timeout_s", "dither_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"{name} must be a positive number of seconds/Hz")
        if not (math.isfinite(self.dither_rad) and self.dither_rad >= 0.0):
            raise ParameterError(f"dither_rad must be >= 0, got {self.dither_rad!r}")
        if int(self.max_jump) < int(self.max_missed) + 1 or int(self.confirm) < 1:
            raise ParameterError(
                f"max_jump must be > max_missed and confirm >= 1, got {self.max_jump!r},"
                f" {self.confirm!r}"
            )
        for name in ("max_implausible_run", "max_unconfirmed_run"):
            if int(getattr(self, name)) < 1:
                raise ParameterError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("max_abs_position", "max_abs_torque"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"{name} must be a positive number, got {value!r}")

    @property
    def command_mode(self) -> int:
        return _MODES[self.mode]


class RobotState:
    """What the hooks read, refreshed every cycle (lists are reused; do not keep them).

    ``theta_m`` rad and ``tau_J`` N m are the last *accepted* measurement: a sample the
    plausibility check refused leaves them as they were (``measurement_held`` True);
    ``confirmed`` is True once the session has seen ``confirm`` plausible samples in a row
    (re-anchoring waits for it); ``torque_anchor`` (N m, seven) is the torque the guard's rate
    limiter continues from (after a resync: its anchor, never a reported torque alone).
    """

    __slots__ = (
        "client_command_mode",
        "commanded_torque",
        "confirmed",
        "external_torque",
        "ipo_joint_position",
        "measurement_held",
        "monitoring",
        "overlay_type",
        "quality",
        "receive_multiplier",
        "send_period_s",
        "sequence_counter",
        "session_state",
        "t",
        "tau_J",
        "theta_m",
        "torque_anchor",
        "tracking_performance",
    )

    def __init__(self) -> None:
        self.t = 0.0
        self.session_state = SessionState.IDLE
        self.quality = 0
        self.sequence_counter = 0
        self.send_period_s = 1e-3
        self.receive_multiplier = 1
        self.client_command_mode: int | None = None
        self.overlay_type: int | None = None
        self.tracking_performance: float | None = None
        self.theta_m = [0.0] * _N
        self.tau_J = [0.0] * _N
        self.ipo_joint_position: list[float] | None = None
        self.commanded_torque: list[float] | None = None
        self.external_torque: list[float] | None = None
        self.measurement_held = False
        self.confirmed = True
        self.torque_anchor = [0.0] * _N
        self.monitoring = MonitoringData()


class RobotCommand:
    """What the commanding hooks write: seven joint positions (rad) and torques (N m)."""

    __slots__ = ("joint_position", "joint_torque")

    def __init__(self) -> None:
        self.joint_position = [0.0] * _N
        self.joint_torque = [0.0] * _N


class LBRClient:
    """Base client with the vendor SDK's hooks; the defaults hold the arm."""

    def on_state_change(self, old: SessionState, new: SessionState, state: RobotState) -> None:
        """Called once per session-state change, before the cycle's other hook."""

    def resync(self, state: RobotState) -> None:
        """Restart from the measured state (session start, a gap, entering COMMANDING_*)."""

    def monitor(self, state: RobotState, command: RobotCommand) -> None:
        """MONITORING_WAIT/READY: nothing to command."""

    def wait_for_command(self, state: RobotState, command: RobotCommand) -> None:
        """COMMANDING_WAIT: the pre-filled hold command is sent unless changed."""

    def command(self, state: RobotState, command: RobotCommand) -> None:
        """COMMANDING_ACTIVE: set ``command.joint_torque`` / ``joint_position``."""

    def sent(self, state: RobotState, command: RobotCommand) -> None:
        """COMMANDING_*, on cycles that reply: ``command`` as it goes out, after the guard (in
        torque mode ``command.joint_torque`` N m, for the log, the controllers' anti-windup and
        the watchdog)."""


class ControllerClient(LBRClient):
    """Runs a :class:`TorqueController` in COMMANDING_ACTIVE (torque mode)."""

    def __init__(self, controller: TorqueController) -> None:
        self.controller = controller

    def resync(self, state: RobotState) -> None:
        self.controller.reset(state.t, state.theta_m, state.tau_J)

    def command(self, state: RobotState, command: RobotCommand) -> None:
        if state.client_command_mode == _TORQUE:
            self.controller.step(state.t, state.theta_m, state.tau_J, command.joint_torque)


class FriSession:
    """One client session: a UDP socket, the hooks, the guard and the statistics (run state)."""

    def __init__(self, config: ClientConfig, client: LBRClient | None = None) -> None:
        self.config = config
        self.client = client or LBRClient()
        self.stats = SessionStats()
        self.guard = CommandGuard(config.guard)
        self.measurement = MeasurementCheck(self.guard.limits)
        self.end_reason: str | None = None
        self._unconfirmed = 0
        self.state = RobotState()
        self.state.torque_anchor = self.guard.torque_anchor
        self.command = RobotCommand()
        self.realtime_report: RealtimeReport | None = None
        version = FriVersion.parse(config.version)
        self._decoder = MonitoringDecoder(version)
        self._encoder = CommandEncoder(version)
        self._is_1x = version.is_1x
        self._scratch = MonitoringData()
        self._cmd = CommandData()
        self._buf = bytearray(MAX_DATAGRAM_SIZE + 64)
        self._view = memoryview(self._buf)
        self._sock: socket.socket | None = None
        self._poll: select.poll | None = None
        self._robot_addr: tuple[str, int] | None = None
        self._seq = 0
        self._last_seq: int | None = None
        self._last_recv_ns = 0
        self._last_accept_ns = 0
        self._rm_count = 0
        self._need_resync = True
        self._prev_state = SessionState.IDLE
        # a position command went out in this commanding period: a gap within it holds and
        # re-anchors at that command (the robot holds it), not at the motion's base (ipo)
        self._position_sent = False
        self._t_sent: float | None = None
        self._suspect_seq: int | None = None
        self._suspect_count = 0
        self._stop = threading.Event()

    # --- socket -------------------------------------------------------------------------

    def open(self) -> FriSession:
        """Bind the local port and resolve the robot address."""
        if self._sock is not None:
            return self
        cfg = self.config
        try:
            robot_ip = socket.gethostbyname(cfg.robot_host)
        except OSError as exc:
            raise ParameterError(
                f"robot_host {cfg.robot_host!r} cannot be resolved: {exc}"
            ) from exc
        robot_port = cfg.port if cfg.robot_port is None else cfg.robot_port
        self._robot_addr = (robot_ip, int(robot_port))
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((cfg.bind_host, int(cfg.port)))
        except OSError as exc:
            sock.close()
            raise ParameterError(f"cannot bind {cfg.bind_host}:{cfg.port}: {exc}") from exc
        sock.setblocking(False)
        self._poll = select.poll()
        self._poll.register(sock, select.POLLIN)
        self._sock = sock
        return self

    @property
    def local_address(self) -> tuple[str, int]:
        """The bound (host, port)."""
        if self._sock is None:
            raise ParameterError("session is not open")
        return self._sock.getsockname()

    @property
    def robot_address(self) -> tuple[str, int] | None:
        return self._robot_addr

    def close(self) -> None:
        """Close the socket (the robot then stops commanding and holds the arm)."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None
            self._poll = None

    def __enter__(self) -> FriSession:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stop(self) -> None:
        """Ask :meth:`run` to return after the current cycle (thread- and signal-safe)."""
        self._stop.set()

    # --- the cycle ----------------------------------------------------------------------

    def step(self, timeout_s: float | None = None) -> bool:
        """Wait up to ``timeout_s`` for monitoring data, answer it; True if a cycle ran."""
        if self._sock is None:
            self.open()
        poll_ms = -1 if timeout_s is None else max(0, int(timeout_s * 1000.0 + 0.999))
        if not self._poll.poll(poll_ms):
            return False
        t_recv = self._drain()
        if t_recv < 0:
            return False
        self._cycle(t_recv)
        return True

    def _drain(self) -> int:
        """Read every queued datagram; keep the newest valid one. Returns its receive time.

        Called after ``poll`` reported data; between datagrams ``poll(0)`` (about 1 us) asks
        whether more are queued, cheaper than a receive that fails with ``BlockingIOError``.
        """
        sock = self._sock
        poll = self._poll.poll
        stats = self.stats
        robot = self._robot_addr
        view = self._view
        t_recv = -1
        while True:
            try:
                n, addr = sock.recvfrom_into(self._buf)
            except (BlockingIOError, InterruptedError):
                return t_recv
            except OSError:  # e.g. ICMP port unreachable reported on a later receive
                stats.send_errors += 1
                return t_recv
            now = time.perf_counter_ns()
            stats.received += 1
            if addr != robot:
                stats.foreign += 1
            else:
                try:
                    self._decoder.decode(view[:n], self._scratch)
                except FriDecodeError as exc:
                    stats.rejected[exc.reason] += 1
                else:
                    newer = True
                    if t_recv >= 0:
                        stats.skipped_stale += 1
                        d = self._scratch.sequence_counter - self.state.monitoring.sequence_counter
                        newer = 0 < d & _U32 < 1 << 31  # answer the newest of a batch
                    if newer:
                        # the newest valid message becomes current; the old one the next scratch
                        self.state.monitoring, self._scratch = self._scratch, self.state.monitoring
                        t_recv = now
            if not poll(0):
                return t_recv

    def _cycle(self, t_recv: int) -> None:
        if self.end_reason is not None:
            return  # commanding ended: nothing is answered any more
        cfg = self.config
        stats = self.stats
        st = self.state
        m = st.monitoring
        seq = m.sequence_counter
        period = m.send_period_ms * 1e-3 if m.send_period_ms else cfg.default_send_period_s
        gap = self._need_resync
        if self._last_seq is None:
            delta = 1
            gap = True
        else:
            delta = (seq - self._last_seq) & _U32
            if delta == 0 or delta >= (1 << 32) - REORDER_WINDOW:
                stats.skipped_stale += 1  # duplicate or reordered: already answered
                return
        if not self._plausible(m, delta):
            stats.implausible += 1
            return
        check = self.measurement
        if self._last_seq is not None:
            raw = delta
            if raw > cfg.max_jump:
                delta = 1  # a confirmed restart or outage: robot time advances one period
                gap = True
                check.reset()  # the arm may be anywhere: start the plausibility afresh
            elif raw - 1 > cfg.max_missed:
                gap = True
                check.jumped()  # confirmed only by samples from the jump on
            if t_recv - self._last_accept_ns > cfg.gap_timeout_s * 1e9:
                gap = True
            if raw < 1 << 31:
                stats.missed += raw - 1
            if not gap:
                stats.period.record(t_recv - self._last_recv_ns)
        stats.accepted += 1
        self._last_seq = seq
        self._last_recv_ns = t_recv
        self._last_accept_ns = t_recv
        st.t += delta * period
        state = m.session_state
        st.session_state = state
        st.quality = m.quality
        st.sequence_counter = seq
        st.send_period_s = period
        rm = m.receive_multiplier if m.receive_multiplier and m.receive_multiplier > 0 else 1
        st.receive_multiplier = rm
        st.client_command_mode = m.client_command_mode
        st.overlay_type = m.overlay_type
        st.tracking_performance = m.tracking_performance
        stats.quality[m.quality] += 1
        stats.state[state] += 1
        if not self._measure(st, m):
            return  # commanding ended: too many implausible or unconfirmed samples

        client = self.client
        previous = self._prev_state
        commanding = state in _COMMANDING_STATES
        if state != previous:
            self._prev_state = state
            if commanding and previous not in _COMMANDING_STATES:
                gap = True
            try:
                client.on_state_change(SessionState(previous), SessionState(state), st)
            except Exception:
                stats.hook_errors += 1
        if gap:
            self._resync(st)
        if state == _IDLE:
            return
        self._rm_count += 1
        reply = self._rm_count >= rm
        if reply:
            self._rm_count = 0
        cmd = self._cmd
        command = self.command
        if commanding:
            mode = m.client_command_mode
            self._prefill(st, mode)
            if mode == cfg.command_mode:
                try:
                    if state == _ACTIVE:
                        client.command(st, command)
                    else:
                        client.wait_for_command(st, command)
                except Exception:
                    stats.hook_errors += 1
                    self._need_resync = True
                    self._prefill(st, mode)
            else:
                stats.mode_mismatch += 1
            if not reply:
                return  # the guard follows what is sent: it runs on reply cycles only
            dt = period * rm
            if mode == _TORQUE:
                self.guard.torque(command.joint_torque, dt, st.tau_J)
                self.guard.position_offset(command.joint_position, st.theta_m)
                cmd.joint_position = command.joint_position
                cmd.joint_torque = command.joint_torque
            else:
                self.guard.position_step(command.joint_position, dt)
                self._position_sent = True
                cmd.joint_position = command.joint_position
                cmd.joint_torque = None
            cmd.wrench = _ZERO_WRENCH if mode == _WRENCH else None
            try:
                client.sent(st, command)
            except Exception:
                stats.hook_errors += 1
        else:
            self._position_sent = False
            try:
                client.monitor(st, command)
            except Exception:
                stats.hook_errors += 1
            cmd.joint_torque = None
            cmd.wrench = None
            cmd.joint_position = m.commanded_joint_position if self._is_1x else None
        if not reply:
            return
        cmd.sequence_counter = self._seq
        cmd.reflected_sequence_counter = seq
        try:
            datagram = self._encoder.encode(cmd)
        except FriEncodeError:
            stats.encode_errors += 1
            return
        try:
            self._sock.sendto(datagram, self._robot_addr)
        except OSError:
            stats.send_errors += 1
            return
        latency = time.perf_counter_ns() - t_recv
        stats.latency.record(latency)
        stats.sent += 1
        self._t_sent = st.t
        if latency > period * 1e9:
            stats.late += 1
        self._seq = (self._seq + 1) & _U32

    def _measure(self, st: RobotState, m: MonitoringData) -> bool:
        """Take the message's measurements into ``st`` when plausible (else hold the last
        ones); False when commanding ends here (too many implausible samples in a row, or
        none confirmed for too long: ``end_reason`` says which)."""
        cfg = self.config
        stats = self.stats
        check = self.measurement
        measured = m.measured_torque
        ok = check.check(st.t, m.measured_joint_position, measured)
        st.measurement_held = not ok
        st.confirmed = check.plausible_run >= cfg.confirm
        if ok:
            st.theta_m[:] = m.measured_joint_position
            tau_J = st.tau_J
            if cfg.torque_sign == 1.0:
                tau_J[:] = measured
            else:
                for i in range(_N):
                    tau_J[i] = -measured[i]
        else:
            stats.measurement_held += 1
            if check.implausible_run > cfg.max_implausible_run:
                self.end_reason = implausible_reason(
                    check.implausible_run, check.worst_joint, self._unconfirmed
                )
                self._stop.set()
                return False
        if st.confirmed:
            self._unconfirmed = 0
        else:
            self._unconfirmed += 1
            if self._unconfirmed > cfg.max_unconfirmed_run:  # never confirmed: nothing to act on
                self.end_reason = implausible_reason(0, -1, self._unconfirmed)
                self._stop.set()
                return False
        st.ipo_joint_position = m.ipo_joint_position
        st.commanded_torque = m.commanded_torque
        st.external_torque = m.external_torque
        return True

    def _plausible(self, m: MonitoringData, delta: int) -> bool:
        """Whether the newest message may be acted on (see :class:`ClientConfig`).

        A suspicious counter jump or an entry into COMMANDING_ACTIVE that skipped
        COMMANDING_WAIT is accepted only when ``confirm`` consecutive messages (counters one
        apart) carry it; non-physical values never are.
        """
        cfg = self.config
        lim_q = cfg.max_abs_position
        lim_t = cfg.max_abs_torque
        for x in m.measured_joint_position:
            if x > lim_q or x < -lim_q:
                return False
        for x in m.measured_torque:
            if x > lim_t or x < -lim_t:
                return False
        ct = m.commanded_torque
        if ct is not None:
            for x in ct:
                if x > lim_t or x < -lim_t:
                    return False
        jump = self._last_seq is not None and delta > cfg.max_jump
        state = m.session_state
        skipped_wait = state == _ACTIVE and self._prev_state in _MONITORING_STATES
        closed_commanding = state == _IDLE and self._prev_state in _COMMANDING_STATES
        if not (jump or skipped_wait or closed_commanding):
            self._suspect_seq = None
            self._suspect_count = 0
            return True
        seq = m.sequence_counter
        if self._suspect_seq is not None and seq == (self._suspect_seq + 1) & _U32:
            self._suspect_count += 1
        else:
            self._suspect_count = 1
        self._suspect_seq = seq
        if self._suspect_count < cfg.confirm:
            return False
        self._suspect_seq = None
        self._suspect_count = 0
        return True

    def _prefill(self, st: RobotState, mode: int | None) -> None:
        """The safe default command of this cycle (hold), overwritten by the hooks."""
        command = self.command
        q = command.joint_position
        if mode == _TORQUE:
            q[:] = st.theta_m
            a = self.config.dither_rad
            if a > 0.0:
                d = a * math.sin(2.0 * math.pi * self.config.dither_hz * st.t)
                for i in range(_N):
                    q[i] += d
            tau = command.joint_torque
            for i in range(_N):
                tau[i] = 0.0
        elif self._position_sent:
            q[:] = self.guard.last_position  # the command the robot holds
        else:
            ipo = st.ipo_joint_position
            q[:] = ipo if ipo is not None else st.theta_m

    def _resync(self, st: RobotState) -> None:
        self.stats.resyncs += 1
        self._need_resync = False
        self._rm_count = 1 << 30  # answer the first message after a resync
        since = None if self._t_sent is None else st.t - self._t_sent
        self.guard.anchor_torque(st.commanded_torque, since, st.tau_J)
        if not self._position_sent:  # else the limiter goes on from the command the robot holds
            ipo = st.ipo_joint_position
            self.guard.anchor_position(ipo if ipo is not None else st.theta_m)
        try:
            self.client.resync(st)
        except Exception:
            self.stats.hook_errors += 1

    # --- the loop -----------------------------------------------------------------------

    def run(
        self,
        duration_s: float | None = None,
        max_cycles: int | None = None,
        handle_sigint: bool = True,
    ) -> SessionStats:
        """Run cycles until ``duration_s`` (wall clock), ``max_cycles`` or :meth:`stop`.

        Ctrl-C (SIGINT, when called from the main thread) ends the loop cleanly between
        cycles; the real-time options of the config apply for the loop only.
        """
        self.open()
        self._stop.clear()
        old_handler = None
        if handle_sigint and threading.current_thread() is threading.main_thread():
            old_handler = signal.signal(signal.SIGINT, lambda *_: self._stop.set())
        deadline = None if duration_s is None else time.monotonic() + duration_s
        poll = self.config.poll_timeout_s
        cycles = 0
        try:
            with realtime(self.config.realtime) as report:
                self.realtime_report = report
                while not self._stop.is_set():
                    if deadline is not None:
                        remaining = deadline - time.monotonic()
                        if remaining <= 0.0:
                            break
                        timeout = min(poll, remaining)
                    else:
                        timeout = poll
                    if self.step(timeout):
                        cycles += 1
                        if max_cycles is not None and cycles >= max_cycles:
                            break
                    elif self._last_accept_ns and (
                        time.perf_counter_ns() - self._last_accept_ns
                        > self.config.gap_timeout_s * 1e9
                    ):
                        self._need_resync = True
        except KeyboardInterrupt:
            pass
        finally:
            if old_handler is not None:
                signal.signal(signal.SIGINT, old_handler)
        return self.stats


_ZERO_WRENCH = [0.0] * 6
