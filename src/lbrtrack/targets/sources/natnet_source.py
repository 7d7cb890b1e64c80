"""OptiTrack NatNet rigid bodies as a target source, parsed by the PyPI ``natnet`` package.

``natnet`` (>= 0.3, the optional extra ``lbrtrack[natnet]``) is imported only when a
:class:`NatNetSource` is created; without it the error says how to install it. Its packet
parsers (``DataFrame``, ``DataDescriptions``, ``ServerInfo``) read the layouts of NatNet 2.0 to
4.x; the sockets and the receive thread are
:class:`~lbrtrack.targets.sources.natnet_receiver.NatNetReceiver`'s, which checks every
datagram, counts and skips the malformed ones and never lets its thread die.

What this source adds:

- **Version check**: the server's NatNet protocol version must be at least ``MIN_VERSION``
  (2.0). NatNet 3.0 to 4.x (Motive 2.x and 3.x) are the layouts natnet parses; a newer version
  is read with the newest known layout (4.2) and each of its frames is accepted only when it is
  consumed to its end (``natnet_receiver``). An older version is not parsed at all: the source
  stays silent and its status says ``"unknown NatNet version X"``, so the watchdog holds the
  arm.
- **Body selection** by id (``"3"``) or by name (``"hand"``, resolved through the model
  definitions, re-requested every second until found).
- **Timestamps**: ``t_capture`` is Motive's frame timestamp (s). From NatNet 3.0 the frame
  carries high-resolution mid-exposure and transmit stamps in ticks of a clock whose rate the
  package does not expose; the source measures it as ticks per second of frame timestamp, and
  sets ``t_send = t_capture + (transmit - mid-exposure) / rate``, so the latency estimator sees
  Motive's own processing time.
- **Malformed packets** (truncated, garbled, of the wrong layout) are counted
  (``malformed``) and skipped; while no frame has parsed, ``status`` says why the last one was
  refused.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from lbrtrack.errors import ParameterError
from lbrtrack.targets.sample import TargetSample

__all__ = [
    "MIN_VERSION",
    "NatNetSource",
    "import_natnet",
    "version_supported",
]


#: The oldest NatNet protocol version the source parses.
MIN_VERSION = (2, 0)


def import_natnet() -> Any:
    """Import the ``natnet`` package or raise a :class:`ParameterError` saying how to get it."""
    from lbrtrack.core.extras import Extra, require_extra

    return require_extra("natnet", Extra.NATNET, "the NatNet source")


def version_supported(components: tuple[int, ...]) -> bool:
    """True when a NatNet protocol version (major, minor, ...) is ``MIN_VERSION`` or newer."""
    key = tuple(components[:2]) + (0,) * max(0, 2 - len(components))
    return key >= MIN_VERSION


class _TickRate:
    """Ticks per second of the high-resolution clock, from stamps against frame timestamps."""

    def __init__(self, min_span: float = 0.25):
        self.min_span = min_span
        self.ref: tuple[float, int] | None = None
        self.rate: float | None = None

    def update(self, timestamp: float, ticks: int) -> float | None:
        if ticks <= 0:
            return self.rate
        if self.ref is None or ticks < self.ref[1] or timestamp < self.ref[0]:
            self.ref = (timestamp, ticks)
            self.rate = None
            return None
        span = timestamp - self.ref[0]
        if span >= self.min_span:
            self.rate = (ticks - self.ref[1]) / span
        return self.rate


class NatNetSource:
    """Rigid-body positions from an OptiTrack/Motive NatNet server (see the module doc).

    Args:
        server: the server's address.
        body: rigid-body id (digits) or name.
        local: this machine's address on the tracker network: the unicast command socket binds
            it and multicast joins the group on it ("0.0.0.0": the system chooses).
        multicast: use Motive's multicast mode (else unicast).
        multicast_address, command_port, data_port: NatNet network settings (Motive defaults).
        connect_timeout: how long to wait for the server's reply, s.
        clock: local monotonic clock for ``t_receive``.
    """

    def __init__(
        self,
        server: str,
        body: str | int,
        local: str = "0.0.0.0",
        multicast: bool = False,
        multicast_address: str = "239.255.42.99",
        command_port: int = 1510,
        data_port: int = 1511,
        connect_timeout: float = 3.0,
        clock: Callable[[], float] = time.monotonic,
    ):
        import_natnet()
        from lbrtrack.targets.sources.natnet_receiver import NatNetReceiver

        self.clock = clock
        self.body_name: str | None = None
        self.body_id: int | None = None
        text = str(body).strip()
        if text.isdigit():
            self.body_id = int(text)
        elif text:
            self.body_name = text
        else:
            raise ParameterError("NatNet source: --body must be a rigid-body name or id")
        self._queue: deque[TargetSample] = deque(maxlen=256)
        self._cond = threading.Condition()
        self._rate = _TickRate()
        self._last_modeldef = -1e9
        self.frames = 0
        self.frames_without_body = 0
        self.server_bodies: dict[str, int] = {}
        self._status = "connecting"
        self.version: tuple[int, ...] | None = None
        self._client: NatNetReceiver | None = None
        try:
            receiver = NatNetReceiver(
                server,
                self._on_frame,
                self._on_descriptions,
                local=local,
                multicast=multicast,
                multicast_address=multicast_address,
                command_port=command_port,
                data_port=data_port,
            )
        except OSError as exc:
            self._status = f"NatNet network error: {exc}".splitlines()[0]
            return
        self.receiver = receiver
        try:
            self.version = receiver.connect(timeout=connect_timeout)
        except TimeoutError:
            self._status = f"no NatNet server answered at {server}:{command_port}"
            receiver.close()
            return
        if not version_supported(self.version):
            text_version = ".".join(str(c) for c in self.version)
            self._status = f"unknown NatNet version {text_version}"
            receiver.close()
            return
        self._client = receiver
        self._status = "waiting for frames"
        receiver.start()
        if self.body_id is None:
            self._request_modeldef()

    @property
    def malformed(self) -> int:
        """Datagrams refused as malformed (truncated, garbled, wrong layout) so far."""
        receiver = getattr(self, "receiver", None)
        return 0 if receiver is None else receiver.malformed

    # -- callbacks on the receive thread --------------------------------------------
    def _on_descriptions(self, descriptions: Any) -> None:
        bodies = {d.name: d.id_num for d in descriptions.rigid_bodies if d.name is not None}
        self.server_bodies.update(bodies)
        if self.body_name is not None and self.body_name in bodies:
            self.body_id = bodies[self.body_name]

    def _on_frame(self, frame: Any) -> None:
        t_receive = self.clock()
        self.frames += 1
        if self.body_id is None:
            return
        body = None
        for rb in frame.rigid_bodies or ():
            if rb.id_num == self.body_id:
                body = rb
                break
        if body is None:
            self.frames_without_body += 1
            return
        suffix = frame.suffix
        t_capture = float(suffix.timestamp)
        t_send = None
        if suffix.stamp_camera_mid_exposure and suffix.stamp_transmit:
            rate = self._rate.update(t_capture, suffix.stamp_camera_mid_exposure)
            if rate:
                t_send = (
                    t_capture + (suffix.stamp_transmit - suffix.stamp_camera_mid_exposure) / rate
                )
        x, y, z = body.pos
        valid = True if body.tracking_valid is None else bool(body.tracking_valid)
        sample = TargetSample(
            frame.prefix.frame_number, t_capture, t_send, t_receive, x, y, z, valid
        )
        with self._cond:
            self._queue.append(sample)
            self._cond.notify()

    # -- the TargetSource interface -------------------------------------------------------
    def _request_modeldef(self) -> None:
        self._last_modeldef = self.clock()
        if self._client is not None:
            self._client.request_modeldef()

    def _health(self) -> None:
        """Re-request the rigid-body names until the body is found (cheap; from ``read``)."""
        if self._client is None:
            return
        if self.body_id is None and self.clock() - self._last_modeldef > 1.0:
            self._request_modeldef()

    @property
    def status(self) -> str:
        """``"ok"`` while the body streams, else why not (connection, version, body name)."""
        if self._client is None:
            return self._status
        if self.body_id is None:
            if self.server_bodies:
                names = sorted(self.server_bodies)
                return f"no rigid body named {self.body_name!r} (server has {names})"
            return f"waiting for the description of rigid body {self.body_name!r}"
        if not self._client.alive:
            return "NatNet receive thread stopped"
        if not self.frames and self._client.malformed:
            return f"malformed NatNet packets ({self._client.malformed}): {self._client.last_error}"
        if self.frames and self.frames_without_body == self.frames:
            return f"rigid body {self.body_id} not in the NatNet frames"
        return "ok" if self.frames else self._status

    def read(self, timeout: float) -> TargetSample | None:
        """The next sample of the selected body, waiting up to ``timeout`` s."""
        self._health()
        with self._cond:
            if not self._queue and timeout > 0.0:
                self._cond.wait(timeout)
            return self._queue.popleft() if self._queue else None

    def close(self) -> None:
        """Stop the receive thread and close the sockets (idempotent)."""
        if self._client is not None:
            self._client.close()
            self._client = None
            self._status = "closed"
