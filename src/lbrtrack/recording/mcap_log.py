"""The session log as an MCAP file: JSON-schema channels Foxglove opens and plots directly.

Encoding: every channel is ``message_encoding = "json"`` with a ``jsonschema`` schema
(:mod:`lbrtrack.recording.channels`), one message per log row and channel, log time = the
row's robot time ``t`` in ns; chunks are zstd-compressed. Beside the rows:

- metadata record ``lbrtrack.log``: the CSV log's ``# key = value`` metadata, unchanged;
- metadata record ``lbrtrack.columns``: ``names``, the log's column names in order (JSON list);
- channel ``/controller`` (one message at the first row): the controller description
  (name, gains, design, friction) when the writer was given one;
- channel ``/statistics`` (one message at the last row): session statistics when given;
- channel ``/target/stream`` (``track``): one message per target sample received, at the robot
  time of its receipt (:func:`lbrtrack.recording.channels.target_stream_messages`), when given.

:func:`read_mcap` reads the columns back from the typed channels (every value a JSON number,
exact: Python writes the shortest repr that round-trips a float64), so CSV -> MCAP -> CSV
keeps every numeric column and the metadata. A malformed, truncated or foreign file raises
:class:`~lbrtrack.errors.LogError` naming the file and what was wrong.

``mcap`` (the ``logs`` extra) is imported inside the functions that need it.
"""

from __future__ import annotations

import io
import json
import os
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.errors import LogError
from lbrtrack.recording.channels import (
    TARGET_STREAM_SCHEMA,
    TARGET_STREAM_TOPIC,
    channel_layout,
    time_ns,
)

__all__ = [
    "COLUMNS_RECORD",
    "CONTROLLER_TOPIC",
    "METADATA_RECORD",
    "ROS_DISTRO",
    "STATISTICS_TOPIC",
    "TIME_ORIGIN_KEY",
    "McapExtras",
    "read_mcap",
    "read_mcap_extras",
    "time_origin_ns",
    "write_mcap",
]

METADATA_RECORD = "lbrtrack.log"
COLUMNS_RECORD = "lbrtrack.columns"
CONTROLLER_TOPIC = "/controller"
STATISTICS_TOPIC = "/statistics"
_FREE_SCHEMA = {"type": "object"}
#: The 8 bytes an MCAP file starts and ends with.
MAGIC = b"\x89MCAP0\r\n"

#: What an MCAP log holds beyond the columns (either may be None).
McapExtras = dict[str, Any]


def _mcap() -> Any:
    from lbrtrack.core.extras import Extra, require_extra

    require_extra("mcap.stream_reader", Extra.LOGS, "an MCAP log")
    require_extra("mcap.writer", Extra.LOGS, "an MCAP log")
    import mcap

    return mcap


def _jsonable(obj: Any) -> Any:
    """``obj`` with numpy values as Python numbers and non-finite floats as None (strict JSON)."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if hasattr(obj, "as_dict"):
        return _jsonable(obj.as_dict())
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    return str(obj)


def write_mcap(
    path: str | Path,
    columns: Mapping[str, np.ndarray],
    metadata: Mapping[str, str],
    *,
    controller: Mapping[str, Any] | None = None,
    statistics: Mapping[str, Any] | None = None,
    target_stream: Sequence[Mapping[str, Any]] | None = None,
) -> None:
    """Write validated log ``columns`` (``t`` first) and ``metadata`` to ``path`` as MCAP.

    Called by :func:`lbrtrack.recording.write_log` for a ``.mcap`` path, after the run (never
    from the 1 kHz loop). ``controller`` and ``statistics`` are JSON-able mappings written on
    their own channels, ``target_stream`` the ``/target/stream`` messages (each with ``t``, the
    robot time it is logged at). Written to a temporary file and renamed into place.
    """
    mcap = _mcap()
    from mcap.writer import CompressionType, Writer

    path = Path(path)
    names = list(columns)
    n = len(columns["t"])
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            writer = _Tracked(Writer(f, compression=CompressionType.ZSTD))
            writer.start(profile="ros2", library=f"lbrtrack (mcap {mcap.__version__})")
            try:
                origin = time_origin_ns(metadata)
            except LogError as exc:
                raise LogError(f"{path}: {exc}") from None
            writer.add_metadata(METADATA_RECORD, {str(k): str(v) for k, v in metadata.items()})
            writer.add_metadata(COLUMNS_RECORD, {"names": json.dumps(names)})
            layout = channel_layout(names)
            ids = []
            for ch in layout:
                sid = writer.register_schema(
                    ch.schema_name, "jsonschema", json.dumps(ch.schema).encode()
                )
                ids.append(writer.register_channel(ch.topic, "json", sid))
            t = columns["t"]
            first = origin + time_ns(float(t[0]))
            last = origin + time_ns(float(t[n - 1]))
            extra = {}
            for topic, name, value in (
                (CONTROLLER_TOPIC, "lbrtrack.ControllerDescription", controller),
                (STATISTICS_TOPIC, "lbrtrack.Statistics", statistics),
            ):
                if value is not None:
                    sid = writer.register_schema(
                        name, "jsonschema", json.dumps(_FREE_SCHEMA).encode()
                    )
                    cid = writer.register_channel(topic, "json", sid)
                    extra[topic] = (cid, json.dumps(_jsonable(value), allow_nan=False).encode())
            if CONTROLLER_TOPIC in extra:
                cid, data = extra[CONTROLLER_TOPIC]
                writer.add_message(cid, first, data, first)
            encoded = [ch.encode_all(columns) for ch in layout]
            log_times = np.array([origin + time_ns(ti) for ti in t.tolist()], dtype=np.int64)
            for i, log_time in enumerate(log_times.tolist()):
                for cid, messages in zip(ids, encoded, strict=True):
                    writer.add_message(cid, log_time, messages[i], log_time, sequence=i)
            _write_ros(writer, columns, metadata, log_times)
            if target_stream is not None:
                sid = writer.register_schema(
                    "lbrtrack.TargetSample",
                    "jsonschema",
                    json.dumps(TARGET_STREAM_SCHEMA).encode(),
                )
                cid = writer.register_channel(TARGET_STREAM_TOPIC, "json", sid)
                for i, msg in enumerate(target_stream):
                    at = origin + time_ns(float(msg["t"]))
                    data = json.dumps(_jsonable(msg), allow_nan=False).encode()
                    writer.add_message(cid, at, data, at, sequence=i)
                from lbrtrack.recording.ros import hand_messages

                frame = metadata.get("base_from_tracker")
                for m in hand_messages(target_stream, frame, origin):
                    writer.add_ros(m.topic, m.datatype, m.log_time, m.message, m.data)
            if STATISTICS_TOPIC in extra:
                cid, data = extra[STATISTICS_TOPIC]
                writer.add_message(cid, last, data, last)
            writer.add_bag_metadata(path.name)
            writer.finish()
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise LogError(f"{path}: cannot write log ({exc.strerror or exc})") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


#: The ROS 2 distribution whose message definitions the ROS channels carry.
ROS_DISTRO = "humble"
#: Metadata key of the UTC date and time at robot time t = 0 (ISO 8601, ``Z``).
TIME_ORIGIN_KEY = "time_origin_utc"


def time_origin_ns(metadata: Mapping[str, str]) -> int:
    """The log-time origin of a log (ns since the Unix epoch): ``metadata["time_origin_utc"]``
    (the UTC at robot time 0, :func:`lbrtrack.recording.provenance.time_origin`), or 0 for a
    log without one (log time = robot time, as files written before it)."""
    import datetime

    text = metadata.get(TIME_ORIGIN_KEY)
    if not text:
        return 0
    try:
        when = datetime.datetime.fromisoformat(str(text).replace("Z", "+00:00"))
    except ValueError:
        raise LogError(
            f"metadata {TIME_ORIGIN_KEY} = {text!r}: expected an ISO 8601 UTC date and time"
        ) from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=datetime.UTC)
    delta = when - datetime.datetime(1970, 1, 1, tzinfo=datetime.UTC)
    return (delta.days * 86400 + delta.seconds) * 1_000_000_000 + delta.microseconds * 1000


class _Tracked:
    """An ``mcap`` writer that remembers each channel's topic, type and message count (for
    the rosbag2 metadata record) and serializes ROS 2 messages on ``cdr`` channels."""

    def __init__(self, writer: Any) -> None:
        self._w = writer
        self._schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, tuple[str, str, str]] = {}
        self.counts: dict[int, int] = {}
        self.qos: dict[int, str] = {}
        self.times: list[int] = []
        self._ros: dict[str, tuple[int, Any]] = {}

    def start(self, **kwargs: Any) -> None:
        self._w.start(**kwargs)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._w.add_metadata(name, data)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = self._w.register_schema(name, encoding, data)
        self._schemas[sid] = (name, encoding)
        return sid

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: Any = None
    ) -> int:
        if metadata is None and message_encoding == "cdr":
            from lbrtrack.recording.ros import qos_profiles

            latched = topic in ("/tf_static", "/robot_description", "/flange/path")
            metadata = {"offered_qos_profiles": qos_profiles(latched)}
        cid = self._w.register_channel(topic, message_encoding, schema_id, metadata or {})
        if metadata:
            self.qos[cid] = metadata.get("offered_qos_profiles", "")
        self.channels[cid] = (topic, self._schemas[schema_id][0], message_encoding)
        self.counts[cid] = 0
        return cid

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        self._w.add_message(channel_id, log_time, data, publish_time, sequence=sequence)
        self.counts[channel_id] += 1
        self.times = (
            [min(self.times[0], log_time), max(self.times[1], log_time)]
            if self.times
            else [log_time, log_time]
        )

    def add_ros(
        self, topic: str, datatype: str, log_time: int, message: Any, data: bytes | None = None
    ) -> None:
        """Serialize ``message`` (nested dicts) as ``datatype`` (CDR) on ``topic`` (or write
        ``data``, its CDR bytes)."""
        found = self._ros.get(topic)
        if found is None:
            from mcap_ros2._dynamic import serialize_dynamic

            from lbrtrack.recording.ros import msgdef

            text = msgdef(datatype)
            sid = self.register_schema(datatype, "ros2msg", text.encode())
            encoder = serialize_dynamic(datatype, text)[datatype]
            found = (self.register_channel(topic, "cdr", sid), encoder)
            self._ros[topic] = found
        cid, encoder = found
        payload = data if data is not None else encoder(message)
        self.add_message(cid, log_time, payload, log_time, sequence=self.counts[cid])

    def add_bag_metadata(self, name: str) -> None:
        """The ``rosbag2`` metadata record of the file ``name``: ``ROS_DISTRO`` (what rosbag2's
        MCAP storage reads for ``ros2 bag info``; the definitions written are Humble's) and
        ``serialized_metadata`` (the bag's ``metadata.yaml``, version 8, as rosbags writes it;
        JSON, which is YAML). Topics, types, counts and times ``ros2 bag info`` reads from the
        channels, schemas and statistics."""
        start = self.times[0] if self.times else 0
        end = self.times[-1] if self.times else 0
        count = sum(self.counts.values())
        topics = [
            {
                "topic_metadata": {
                    "name": topic,
                    "type": datatype,
                    "serialization_format": encoding,
                    "offered_qos_profiles": self.qos.get(cid, ""),
                    "type_description_hash": "",
                },
                "message_count": self.counts[cid],
            }
            for cid, (topic, datatype, encoding) in self.channels.items()
        ]
        span = {
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": end - start},
            "message_count": count,
        }
        info = {
            "version": 8,
            "storage_identifier": "mcap",
            "relative_file_paths": [name],
            **span,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "files": [{"path": name, **span}],
            "custom_data": {},
            "ros_distro": ROS_DISTRO,
        }
        record = {"ROS_DISTRO": ROS_DISTRO, "serialized_metadata": json.dumps(info)}
        self._w.add_metadata("rosbag2", record)

    def finish(self) -> None:
        self._w.finish()


def _write_ros(
    writer: _Tracked,
    columns: Mapping[str, np.ndarray],
    metadata: Mapping[str, str],
    log_times: np.ndarray,
) -> None:
    """The ROS 2 channels of a log (:mod:`lbrtrack.recording.ros`) for the metadata's
    ``robot_model`` (default the iiwa 14); ``mcap-ros2-support`` serializes them."""
    from lbrtrack.core.extras import Extra, require_extra

    require_extra("mcap_ros2._dynamic", Extra.LOGS, "an MCAP log's ROS 2 channels")
    from lbrtrack.model.robot import DEFAULT_ROBOT_MODEL, ROBOT_MODEL_NAMES, load_robot_model
    from lbrtrack.recording.ros import ros_messages

    name = metadata.get("robot_model", DEFAULT_ROBOT_MODEL)
    robot = load_robot_model(name if name in ROBOT_MODEL_NAMES else DEFAULT_ROBOT_MODEL)
    for m in ros_messages(columns, robot, robot.urdf_text(), log_times):
        writer.add_ros(m.topic, m.datatype, m.log_time, m.message, m.data)


def _records(path: Path) -> list[Any]:
    """Every record of the file in order; LogError naming the file on anything malformed."""
    _mcap()
    from mcap.exceptions import EndOfFile, InvalidMagic, McapError
    from mcap.stream_reader import StreamReader

    try:
        data = path.read_bytes()
    except OSError as exc:
        raise LogError(f"{path}: cannot read log ({exc.strerror})") from exc
    if not data.startswith(MAGIC) and not MAGIC.startswith(data):
        raise LogError(f"{path}: not an MCAP file (does not start with the MCAP magic bytes)")
    finished = len(data) >= 2 * len(MAGIC) and data.endswith(MAGIC)
    records: list[Any] = []
    try:
        for rec in StreamReader(io.BytesIO(data), validate_crcs=True).records:
            records.append(rec)
    except InvalidMagic:
        raise LogError(f"{path}: not an MCAP file (no MCAP magic bytes)") from None
    except (EndOfFile, struct.error):
        if not finished and _partial(records):
            return records  # a log written in blocks: its complete chunks
        if not finished:
            raise LogError(
                f"{path}: truncated MCAP file ({len(data)} bytes, no closing magic bytes: the"
                " writer did not finish)"
            ) from None
        raise LogError(
            f"{path}: truncated MCAP file (ends inside a record or before the footer,"
            f" {len(data)} bytes)"
        ) from None
    except McapError as exc:
        raise LogError(f"{path}: malformed MCAP file ({exc})") from None
    except Exception as exc:  # the decoder's own struct/zstd/lz4/UTF-8 errors on bad bytes
        raise LogError(f"{path}: malformed MCAP file ({type(exc).__name__}: {exc})") from None
    if not finished and not _partial(records):
        raise LogError(
            f"{path}: truncated MCAP file ({len(data)} bytes, no closing magic bytes: the"
            " writer did not finish)"
        )
    return records


def _partial(records: list[Any]) -> bool:
    """Whether ``records`` carry the metadata of a log written in blocks during a run
    (:mod:`lbrtrack.recording.blocks`), whose end is wherever the run stopped."""
    from mcap.records import Metadata

    from lbrtrack.recording.partial import PARTIAL_KEY

    return any(
        isinstance(r, Metadata) and r.name == METADATA_RECORD and PARTIAL_KEY in r.metadata
        for r in records
    )


def _parse(path: Path) -> tuple[list[str], dict[str, str], dict[str, list[dict]], McapExtras]:
    from mcap.records import Channel, Message, Metadata

    records = _records(path)
    metadata: dict[str, str] | None = None
    names: list[str] | None = None
    topics: dict[int, str] = {}
    ros: set[int] = set()
    messages: dict[str, list[dict]] = {}
    for rec in records:
        if isinstance(rec, Metadata):
            if rec.name == METADATA_RECORD:
                metadata = dict(rec.metadata)
            elif rec.name == COLUMNS_RECORD:
                try:
                    names = json.loads(rec.metadata["names"])
                except (KeyError, ValueError):
                    names = None
                if not (isinstance(names, list) and all(isinstance(x, str) for x in names)):
                    raise LogError(
                        f"{path}: metadata '{COLUMNS_RECORD}' must hold 'names', a JSON list"
                        " of column names"
                    )
        elif isinstance(rec, Channel):
            topics[rec.id] = rec.topic
            if rec.message_encoding != "json":  # the ROS 2 channels: not read back
                ros.add(rec.id)
        elif isinstance(rec, Message):
            topic = topics.get(rec.channel_id)
            if topic is None:
                raise LogError(f"{path}: message on undeclared channel id {rec.channel_id}")
            if rec.channel_id in ros:
                continue
            try:
                msg = json.loads(rec.data)
            except (ValueError, UnicodeDecodeError):
                raise LogError(
                    f"{path}: topic {topic}, message {len(messages.get(topic, []))}: not JSON"
                ) from None
            if not isinstance(msg, dict):
                raise LogError(f"{path}: topic {topic}: expected JSON objects, got {msg!r:.40}")
            messages.setdefault(topic, []).append(msg)
    if names is None or metadata is None:
        missing = COLUMNS_RECORD if names is None else METADATA_RECORD
        raise LogError(
            f"{path}: not an lbrtrack log (no '{missing}' metadata record); expected a file"
            " written by lbrtrack"
        )
    extras: McapExtras = {}
    for key, topic in (("controller", CONTROLLER_TOPIC), ("statistics", STATISTICS_TOPIC)):
        found = messages.get(topic)
        extras[key] = found[0] if found else None
    if TARGET_STREAM_TOPIC in messages:
        extras["target_stream"] = messages[TARGET_STREAM_TOPIC]
    return names, metadata, messages, extras


def _columns(path: Path, names: list[str], messages: dict[str, list[dict]]) -> dict:
    layout = channel_layout(names)
    columns: dict[str, np.ndarray] = {}
    n = None
    for ch in layout:
        if not ch.columns:
            continue
        rows = messages.get(ch.topic, [])
        if n is None:
            n = len(rows)
        elif len(rows) != n:
            raise LogError(
                f"{path}: topic {ch.topic} has {len(rows)} messages, {layout[0].topic} has {n}"
            )
        for name in ("t", *ch.columns):
            key, index = ch.path(name)
            where = key if index is None else f"{key}[{index}]"
            values = np.empty(len(rows))
            for i, msg in enumerate(rows):
                v = msg.get(key)
                if index is not None:
                    v = v[index] if isinstance(v, list) and len(v) > index else None
                if isinstance(v, bool) or not isinstance(v, int | float):
                    raise LogError(
                        f"{path}: topic {ch.topic}, message {i}: field '{where}' must be a"
                        f" number, got {v!r}"
                    )
                values[i] = v
            if name == "t" and "t" in columns:
                if not np.array_equal(values, columns["t"]):
                    raise LogError(f"{path}: topic {ch.topic}: times differ from the first topic")
                continue
            columns[name] = values
    missing = [c for c in names if c not in columns]
    if missing:
        raise LogError(f"{path}: column(s) {missing} named in '{COLUMNS_RECORD}' have no channel")
    return {name: columns[name] for name in names}


def read_mcap(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The columns (in the written order) and metadata of an MCAP log (not yet validated as a
    :class:`~lbrtrack.recording.Log`: :func:`lbrtrack.recording.read_log` does that)."""
    path = Path(path)
    names, metadata, messages, _ = _parse(path)
    return _columns(path, names, messages), metadata


def read_mcap_extras(path: str | Path) -> McapExtras:
    """The ``controller`` and ``statistics`` messages of an MCAP log (None where absent), and
    ``target_stream``, the ``/target/stream`` messages, when the log has that channel."""
    return _parse(Path(path))[3]
