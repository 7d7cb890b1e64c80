"""The NatNet receive path: sockets, one receive thread that never dies, packet checks.

The packet layouts are parsed by the PyPI ``natnet`` package (``DataFrame``,
``DataDescriptions``, ``ServerInfo`` read from a ``PacketBuffer``); the sockets and the thread
are this module's, because natnet's own ``NatNetClient`` runs its receive loop without a guard
(a truncated or garbled datagram raises out of it and the thread ends) and prints warnings on
stdout.

:class:`NatNetReceiver`:

- **connect**: sends ``NAT_CONNECT`` to the server's command port and waits for
  ``NAT_SERVERINFO``, which gives the protocol version the frames are parsed with;
- **one thread** waits on the command socket (unicast frames and model definitions arrive there;
  a keep-alive goes out every ``keepalive_s``) and, in multicast mode, on the data socket;
- **every datagram is checked** before a handler sees it: the header's payload size must equal
  the datagram's (a truncated or padded datagram is refused), the payload must parse, and from
  NatNet 4.1 on, where every data set is preceded by its byte size, the rigid-body data set's
  size must be its count times the 38 bytes of a rigid body; a frame of a protocol version newer
  than :data:`NEWEST_KNOWN_VERSION` is parsed with the newest known layout and accepted only if
  it is consumed to its end (at most a 4-byte end-of-data tag left);
- a refused datagram is **counted and skipped** (``malformed``, ``last_error``); an exception in
  a handler is counted (``handler_errors``); a socket error is counted and the loop goes on. The
  thread ends only with :meth:`close`.
"""

from __future__ import annotations

import contextlib
import select
import socket
import struct
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = [
    "END_TAG_BYTES",
    "NAT_CONNECT",
    "NAT_FRAMEOFDATA",
    "NAT_KEEPALIVE",
    "NAT_MODELDEF",
    "NAT_REQUEST_MODELDEF",
    "NAT_SERVERINFO",
    "NEWEST_KNOWN_VERSION",
    "RIGID_BODY_BYTES",
    "MalformedPacketError",
    "NatNetReceiver",
    "check_rigid_body_set",
    "request_packet",
    "split_packet",
]


NAT_CONNECT = 0
NAT_SERVERINFO = 1
NAT_REQUEST_MODELDEF = 4
NAT_MODELDEF = 5
NAT_FRAMEOFDATA = 7
NAT_KEEPALIVE = 10

#: The newest protocol version whose frame layout is known (NatNet 4.1 added the data-set byte
#: sizes, 4.2 the rigid-body description's orientation; later 4.x keep the 4.2 frame layout).
NEWEST_KNOWN_VERSION = (4, 2)
#: Bytes of one rigid body in a frame from NatNet 3.0 on: id, position, quaternion, mean marker
#: error (float), tracking flags (uint16).
RIGID_BODY_BYTES = 4 + 12 + 16 + 4 + 2
#: Bytes an unknown-version frame may leave unread (an end-of-data tag).
END_TAG_BYTES = 4
_HEADER = struct.Struct("<HH")
_U32 = struct.Struct("<I")


class MalformedPacketError(ValueError):
    """A datagram that is not a well-formed NatNet packet of the server's version."""


def _natnet() -> Any:
    from lbrtrack.core.extras import Extra, require_extra

    return require_extra("natnet", Extra.NATNET, "the NatNet receiver")


def request_packet(message_id: int, text: str = "") -> bytes:
    """A client request: ``[u16 id][u16 size][text NUL]`` (``NAT_CONNECT`` carries "Ping")."""
    payload = text.encode("utf-8") + b"\0"
    return _HEADER.pack(message_id, len(payload)) + payload


def split_packet(data: bytes) -> tuple[int, memoryview]:
    """``(message id, payload)`` of a datagram whose header size matches its length."""
    if len(data) < _HEADER.size:
        raise MalformedPacketError(f"{len(data)}-byte datagram, shorter than the 4-byte header")
    message_id, size = _HEADER.unpack_from(data)
    if size != len(data) - _HEADER.size:
        raise MalformedPacketError(
            f"message {message_id}: header says {size} payload bytes, datagram has"
            f" {len(data) - _HEADER.size}"
        )
    return message_id, memoryview(data)[_HEADER.size :]


def check_rigid_body_set(payload: memoryview, version: tuple[int, ...]) -> None:
    """From NatNet 4.1: the rigid-body data set's byte size is ``count x RIGID_BODY_BYTES``.

    Walks frame number, marker sets and unlabeled markers by their sizes to reach it.
    """
    if tuple(version[:2]) < (4, 1):
        return
    pos = 4  # frame number
    try:
        for _ in range(2):  # marker sets, unlabeled markers: [count][size][size bytes]
            _count, size = struct.unpack_from("<II", payload, pos)
            pos += 8 + size
        count, size = struct.unpack_from("<II", payload, pos)
    except struct.error as exc:
        raise MalformedPacketError(f"frame ends inside its data-set headers ({exc})") from None
    if pos + 8 + size > len(payload):
        raise MalformedPacketError(f"rigid-body data set of {size} bytes runs past the frame's end")
    if size != count * RIGID_BODY_BYTES:
        raise MalformedPacketError(
            f"rigid-body data set: {count} bodies in {size} bytes, expected"
            f" {count * RIGID_BODY_BYTES}"
        )


class NatNetReceiver:
    """A NatNet client's sockets and receive thread (see the module doc).

    Args:
        server: the NatNet server's (Motive's) address.
        on_frame: called with each parsed ``natnet.DataFrame`` (on the receive thread).
        on_descriptions: called with each parsed ``natnet.DataDescriptions``.
        local: this machine's address on the tracker network ("0.0.0.0": any).
        multicast: frames arrive on ``multicast_address:data_port`` (else unicast).
        command_port, data_port, multicast_address: Motive's network settings.
        keepalive_s: period of the unicast keep-alive, s.
        clock: monotonic clock, s.
    """

    def __init__(
        self,
        server: str,
        on_frame: Callable[[Any], None],
        on_descriptions: Callable[[Any], None],
        *,
        local: str = "0.0.0.0",
        multicast: bool = False,
        multicast_address: str = "239.255.42.99",
        command_port: int = 1510,
        data_port: int = 1511,
        keepalive_s: float = 0.5,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.natnet = _natnet()
        self.server = (server, command_port)
        self.on_frame = on_frame
        self.on_descriptions = on_descriptions
        self.multicast = multicast
        self.keepalive_s = keepalive_s
        self.clock = clock
        self.version: tuple[int, ...] | None = None
        self.application: str | None = None
        self.packets = 0
        self.frames = 0
        self.descriptions = 0
        self.malformed = 0
        self.ignored = 0
        self.handler_errors = 0
        self.socket_errors = 0
        self.last_error: str | None = None
        self._version_key: tuple[int, ...] | None = None
        self._version: Any = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sockets: list[socket.socket] = []
        self.command = self._socket(local if not multicast else "0.0.0.0", 0)
        self.data: socket.socket | None = None
        if multicast:
            self.data = self._socket(multicast_address, data_port)
            group = socket.inet_aton(multicast_address) + socket.inet_aton(local)
            self.data.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, group)

    def _socket(self, host: str, port: int) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError:
            sock.close()
            self.close()
            raise
        sock.setblocking(False)
        self._sockets.append(sock)
        return sock

    # -- requests --------------------------------------------------------------------------
    def send(self, message_id: int, text: str = "") -> None:
        """Send a request to the server's command port (errors counted, never raised)."""
        try:
            self.command.sendto(request_packet(message_id, text), self.server)
        except OSError as exc:
            self.socket_errors += 1
            self.last_error = f"send: {exc}"

    def request_modeldef(self) -> None:
        """Ask for the model definitions (rigid-body names and ids)."""
        self.send(NAT_REQUEST_MODELDEF)

    def connect(self, timeout: float) -> tuple[int, ...]:
        """Send ``NAT_CONNECT`` (every 0.5 s) until ``NAT_SERVERINFO`` arrives; its protocol
        version. Raises ``TimeoutError`` after ``timeout`` s without an answer."""
        deadline = self.clock() + timeout
        next_ping = self.clock()
        while self.version is None:
            now = self.clock()
            if now >= deadline:
                raise TimeoutError(
                    f"no NatNet server answered at {self.server[0]}:{self.server[1]}"
                )
            if now >= next_ping:
                self.send(NAT_CONNECT, "Ping")
                next_ping = now + 0.5
            self._receive_once(min(0.05, max(deadline - now, 0.0)))
        return self.version

    # -- the receive thread ----------------------------------------------------------------
    def start(self) -> None:
        """Start the receive thread (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="natnet-receive", daemon=True)
            self._thread.start()

    @property
    def alive(self) -> bool:
        """True while the receive thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        next_keepalive = self.clock()
        while not self._stop.is_set():
            try:
                if not self.multicast and self.clock() >= next_keepalive:
                    self.send(NAT_KEEPALIVE)
                    next_keepalive = self.clock() + self.keepalive_s
                self._receive_once(0.05)
            except Exception as exc:  # the thread must outlive anything one cycle does
                self.handler_errors += 1
                self.last_error = f"receive loop: {type(exc).__name__}: {exc}"

    def _receive_once(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for datagrams; handle every one that is there."""
        socks = [s for s in (self.command, self.data) if s is not None]
        try:
            ready, _, _ = select.select(socks, [], [], timeout)
        except (OSError, ValueError):  # a socket closed under us: close() is running
            self._stop.wait(timeout)
            return
        for sock in ready:
            while True:
                try:
                    data = sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError as exc:  # e.g. ICMP port unreachable on a unicast socket
                    self.socket_errors += 1
                    self.last_error = f"receive: {exc}"
                    break
                self.handle(data)

    def handle(self, data: bytes) -> None:
        """Check and dispatch one datagram; a bad one is counted and skipped."""
        self.packets += 1
        try:
            message_id, payload = split_packet(data)
            parsed = self._parse(message_id, data, payload)
        except Exception as exc:
            self.malformed += 1
            self.last_error = f"{type(exc).__name__}: {exc}".splitlines()[0]
            return
        if parsed is None:
            return
        handler, value = parsed
        try:
            handler(value)
        except Exception as exc:
            self.handler_errors += 1
            self.last_error = f"handler: {type(exc).__name__}: {exc}".splitlines()[0]

    def _parse(
        self, message_id: int, data: bytes, payload: memoryview
    ) -> tuple[Callable, Any] | None:
        nn = self.natnet
        buffer = nn.PacketBuffer(data)
        buffer.pointer = _HEADER.size  # the payload, read in place
        if message_id == NAT_SERVERINFO:
            info = nn.ServerInfo.read_from_buffer(buffer, None)
            self.application = info.application_name
            self.version = tuple(info.nat_net_protocol_version.components)
            return None
        if self.version is None or message_id not in (NAT_FRAMEOFDATA, NAT_MODELDEF):
            self.ignored += 1
            return None
        if self._version_key != self.version:
            self._version_key, self._version = self.version, nn.Version(*self.version)
        version = self._version
        if message_id == NAT_FRAMEOFDATA:
            check_rigid_body_set(payload, self.version)
            frame = nn.DataFrame.read_from_buffer(buffer, version)
            self._check_consumed(buffer, len(data))
            self.frames += 1
            return self.on_frame, frame
        descriptions = nn.DataDescriptions.read_from_buffer(buffer, version)
        self.descriptions += 1
        return self.on_descriptions, descriptions

    def _check_consumed(self, buffer: Any, size: int) -> None:
        """A frame of a version newer than the known layouts must be read to its end."""
        if tuple(self.version[:2]) <= NEWEST_KNOWN_VERSION:  # type: ignore[index]
            return
        left = size - buffer.pointer
        if not 0 <= left <= END_TAG_BYTES:
            raise MalformedPacketError(
                f"NatNet {'.'.join(map(str, self.version))} frame: {left} bytes left after the"
                f" {'.'.join(map(str, NEWEST_KNOWN_VERSION))} layout"
            )

    def close(self) -> None:
        """Stop the thread and close the sockets (idempotent)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        for sock in self._sockets:
            with contextlib.suppress(OSError):
                sock.close()
        self._sockets.clear()
