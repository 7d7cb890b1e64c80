"""Live view of a running session: the log's channels on a Foxglove WebSocket server.

:class:`LiveView` serves the channels of :mod:`lbrtrack.recording.channels` (the same topics
and schemas as an MCAP log, so the shipped Foxglove layout works live and on the file) with
``foxglove-sdk`` (the ``logs`` extra). It is fed from the log rows the session has already
drained from the loop, in the Python thread that watches the loop, at ``publish_hz`` (batches)
with every ``decimate``-th row (``1 kHz / decimate`` samples per second per channel); the
1 kHz thread never sees it. Open Foxglove, "Open connection", ``ws://HOST:PORT``.

Rows are chosen by their index in the log (row ``k`` is published when ``k % decimate == 0``)
and every pending row is published by :meth:`LiveView.flush` at the end, so what a subscriber
receives depends on the log only, never on when the polls happened.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.recording.channels import channel_layout, time_ns

__all__ = [
    "DEFAULT_VIEW_ADDRESS",
    "LiveView",
    "feed_view",
    "foxglove_layout_path",
    "parse_view_address",
]

#: Where ``--view`` serves by default (local only; give 0.0.0.0:PORT to serve the network).
DEFAULT_VIEW_ADDRESS = "127.0.0.1:8765"


def foxglove_layout_path() -> Path:
    """The Foxglove layout installed with the package (plots of the channels' fields)."""
    return Path(__file__).with_name("foxglove-layout.json")


def parse_view_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` -> ``(host, port)``; ParameterError naming what was expected."""
    host, _, port = text.rpartition(":")
    host = host or "127.0.0.1"
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535:
        raise ParameterError(f"--view-address {text!r}: expected HOST:PORT with PORT 0-65535")
    return host, number


def _finite(msg: dict) -> dict:
    """Non-finite numbers as None (strict JSON; the live rows are not validated yet)."""
    for k, v in msg.items():
        if isinstance(v, float) and not math.isfinite(v):
            msg[k] = None
    return msg


class LiveView:
    """A Foxglove WebSocket server publishing a session's log rows (module docstring).

    Parameters
    ----------
    names : sequence of str
        The log's column names (``t`` first), fixed for the run: the channels are advertised
        when the server starts.
    host, port : str, int
        Where to listen (port 0: any free port, see :attr:`port`).
    publish_hz : float
        Batches per second (> 0), 10-30 Hz is what a viewer needs.
    decimate : int
        Publish every ``decimate``-th row (>= 1).
    """

    def __init__(
        self,
        names: Sequence[str],
        *,
        host: str = "127.0.0.1",
        port: int = 8765,
        publish_hz: float = 20.0,
        decimate: int = 10,
        robot_model: str | None = "iiwa14",
    ) -> None:
        if not (isinstance(publish_hz, int | float) and 0.0 < publish_hz <= 1000.0):
            raise ParameterError(f"live view: publish_hz must be in (0, 1000] Hz, got {publish_hz}")
        if isinstance(decimate, bool) or not isinstance(decimate, int) or decimate < 1:
            raise ParameterError(f"live view: decimate must be an integer >= 1, got {decimate!r}")
        self.names = tuple(names)
        self.host, self._port = host, port
        self.period = 1.0 / publish_hz
        self.decimate = decimate
        self.published_rows = 0
        self._next_row = 0
        self._due = 0.0
        self._server: Any = None
        self._channels: list[tuple[Any, Any]] = []
        self._extra: dict[str, Any] = {}
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._latch_due = 0.0
        self._subscribed: dict[str, int] = {}
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self.robot_model = robot_model
        self._ros: dict[str, tuple[Any, Any]] = {}
        self._robot: Any = None

    # --- server -----------------------------------------------------------------------
    def start(self) -> LiveView:
        """Start the server and advertise the channels; ParameterError when it cannot."""
        from lbrtrack.core.extras import Extra, require_extra

        foxglove = require_extra("foxglove", Extra.LOGS, "--view")
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name="lbrtrack",
                host=self.host,
                port=self._port,
                context=self._context,
                server_listener=_Listener(self),
            )
        except Exception as exc:  # the SDK reports bind failures as its own RuntimeError
            raise ParameterError(
                f"live view: cannot serve on {self.host}:{self._port} ({exc})"
            ) from None
        for ch in channel_layout(self.names):
            channel = foxglove.Channel(
                ch.topic,
                schema=foxglove.Schema(
                    name=ch.schema_name,
                    encoding="jsonschema",
                    data=json.dumps(ch.schema).encode(),
                ),
                message_encoding="json",
                context=self._context,
            )
            self._channels.append((ch, channel))
        for topic in ("/controller", "/statistics"):
            self._extra[topic] = foxglove.Channel(
                topic, message_encoding="json", context=self._context
            )
        self._start_ros(foxglove)
        return self

    def _start_ros(self, foxglove: Any) -> None:
        """The ROS 2 channels of :mod:`lbrtrack.recording.ros` (the 3D panel live): joint
        states and TF per published row, the robot description and the flange latched."""
        if self.robot_model is None or "theta_m" not in self.names:
            return
        try:
            from mcap_ros2._dynamic import serialize_dynamic
        except ImportError:  # the JSON channels alone
            return
        from lbrtrack.model.robot import load_robot_model
        from lbrtrack.recording.ros import msgdef, static_messages

        self._robot = load_robot_model(self.robot_model)
        self._urdf = self._robot.urdf_text()
        topics = {
            "/joint_states": "sensor_msgs/msg/JointState",
            "/joint_states/commanded": "sensor_msgs/msg/JointState",
            "/joint_states/target": "sensor_msgs/msg/JointState",
            "/tf": "tf2_msgs/msg/TFMessage",
            "/target/marker": "visualization_msgs/msg/Marker",
            "/tf_static": "tf2_msgs/msg/TFMessage",
            "/robot_description": "std_msgs/msg/String",
        }
        for topic, datatype in topics.items():
            text = msgdef(datatype)
            channel = foxglove.Channel(
                topic,
                schema=foxglove.Schema(name=datatype, encoding="ros2msg", data=text.encode()),
                message_encoding="cdr",
                context=self._context,
            )
            self._ros[topic] = (channel, serialize_dynamic(datatype, text)[datatype])
        for m in static_messages(self._robot, self._urdf, 0):
            channel, encode = self._ros.pop(m.topic)
            self._extra[m.topic] = channel
            self._latched[m.topic] = (encode(m.message), 0)
            channel.log(self._latched[m.topic][0], log_time=0)

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._server.port) if self._server is not None else self._port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def subscribed(self) -> bool:
        """Whether some client subscribes to every row channel."""
        with self._lock:
            return bool(self._channels) and all(
                ch.topic in self._subscribed for ch, _ in self._channels
            )

    def wait_subscribed(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s until :meth:`subscribed`; whether it is."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while not all(ch.topic in self._subscribed for ch, _ in self._channels):
                left = deadline - time.monotonic()
                if left <= 0.0 or not self._changed.wait(left):
                    break
        return self.subscribed()

    def wait_viewer(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s until some client subscribes to any row channel (a Foxglove
        layout subscribes to the channels it shows); whether one did."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while not any(ch.topic in self._subscribed for ch, _ in self._channels):
                left = deadline - time.monotonic()
                if left <= 0.0 or not self._changed.wait(left):
                    break
            return any(ch.topic in self._subscribed for ch, _ in self._channels)

    def _on_subscription(self, topic: str, on: bool) -> None:
        with self._changed:
            count = self._subscribed.get(topic, 0) + (1 if on else -1)
            if count > 0:
                self._subscribed[topic] = count
            else:
                self._subscribed.pop(topic, None)
            self._changed.notify_all()

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._server is not None:
            for _, channel in self._channels:
                channel.close()
            for channel, _ in self._ros.values():
                channel.close()
            for channel in self._extra.values():
                channel.close()
            self._server.stop()
            self._server = None

    def __enter__(self) -> LiveView:
        return self.start() if self._server is None else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- feeding ----------------------------------------------------------------------
    def describe(self, topic: str, message: Mapping[str, Any], t: float = 0.0) -> None:
        """Publish one JSON message on ``/controller`` or ``/statistics`` at robot time ``t``;
        it is published again every second while the view is polled (late subscribers)."""
        from lbrtrack.recording.mcap_log import _jsonable

        channel = self._extra.get(topic)
        if channel is not None:
            data = json.dumps(_jsonable(message), allow_nan=False).encode()
            self._latched[topic] = (data, time_ns(t))
            channel.log(data, log_time=time_ns(t))

    def poll(self, log: Any, now: float | None = None, drain: Any = None) -> int:
        """Publish the rows of ``log`` (``log.rows(start)``) added since the last publication,
        if a batch is due (every ``1 / publish_hz`` s of ``now``, default the monotonic clock;
        ``drain()`` is called first, the native loop's ring drain); returns the rows published."""
        now = time.monotonic() if now is None else now
        if now < self._due:
            return 0
        self._due = now + self.period
        if now >= self._latch_due:
            self._latch_due = now + 1.0
            for topic, (data, t_ns) in self._latched.items():
                self._extra[topic].log(data, log_time=t_ns)
        if drain is not None:
            drain()
        return self.flush(log)

    def flush(self, log: Any) -> int:
        """Publish every row of ``log`` not published yet (decimated); returns how many."""
        if self._server is None:
            return 0
        start = self._next_row
        rows = log.rows(start)
        if len(rows) == 0:
            return 0
        self._next_row = start + len(rows)
        first = -start % self.decimate
        picked = rows[first :: self.decimate]
        if len(picked) == 0:
            return 0
        columns = {name: picked[:, j] for j, name in enumerate(self.names)}
        lists = {k: v.tolist() for k, v in columns.items()}
        for i, t in enumerate(lists["t"]):
            log_time = time_ns(t)
            for ch, channel in self._channels:
                channel.log(json.dumps(_finite(ch.build(lists, i))).encode(), log_time=log_time)
        if self._ros:
            self._publish_ros(columns, lists["t"])
        self.published_rows += len(picked)
        return len(picked)

    def _publish_ros(self, columns: Mapping[str, np.ndarray], t: list[float]) -> None:
        from lbrtrack.recording.ros import ros_messages

        times = np.array([time_ns(x) for x in t], dtype=np.int64)
        # TF and the marker once a batch (20 Hz: the 3D panel), the joint states every row
        every = max(1, len(times))
        for m in ros_messages(
            columns, self._robot, self._urdf, times, tf_every=every, whole_run=False
        ):
            found = self._ros.get(m.topic)
            if found is not None:
                channel, encode = found
                channel.log(
                    m.data if m.data is not None else encode(m.message), log_time=m.log_time
                )


class _Listener:
    """The server's subscription callbacks, forwarded to the view (from the SDK's thread)."""

    def __init__(self, view: LiveView) -> None:
        self._view = view

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self._view._on_subscription(channel.topic, True)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self._view._on_subscription(channel.topic, False)


def rows_of(columns: Mapping[str, np.ndarray], names: Sequence[str]) -> np.ndarray:
    """Columns as a row-major array in ``names`` order (tests and offline replays)."""
    return np.column_stack([np.asarray(columns[n], dtype=float) for n in names])


@contextlib.contextmanager
def feed_view(view: LiveView | None, log: Any) -> Iterator[None]:
    """Publish ``log``'s rows on ``view`` from a thread of its own while the block runs (at the
    view's rate; the rows the loop's watcher has drained), then the rest; nothing for None.
    For sessions whose loop has no view hook of its own (``track --arm``)."""
    if view is None:
        yield
        return
    stop = threading.Event()

    def loop() -> None:
        while not stop.wait(view.period):
            with contextlib.suppress(Exception):  # a view never stops the session
                view.poll(log)

    thread = threading.Thread(target=loop, name="lbrtrack-view", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(1.0)
        with contextlib.suppress(Exception):
            view.flush(log)
