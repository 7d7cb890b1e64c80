"""``track --log x.mcap``: the received target samples on ``/target/stream``; and the shipped
Foxglove layout against the channels a real session's MCAP file has."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")
from mcap.reader import make_reader

from lbrtrack.cli.main import main
from lbrtrack.recording import read_log, write_log
from lbrtrack.recording.channels import TARGET_STREAM_TOPIC, target_stream_messages, time_ns
from lbrtrack.recording.mcap_log import read_mcap_extras, time_origin_ns
from lbrtrack.recording.view import foxglove_layout_path
from tests.recording.layout_refs import layout_references


def _sample(t_receive, x=0.5, t_send=1.0, valid=True, result="ok"):
    return {"seq": 0, "t_capture": 0.9, "t_send": t_send, "t_receive": t_receive,
            "x": x, "y": -0.1, "z": 0.3, "valid": valid, "result": result}  # fmt: skip


def test_samples_are_placed_at_the_robot_time_of_their_receipt():
    t_local = np.array([100.0, 100.001, 100.002, 100.003])
    t = np.array([5.0, 5.001, 5.002, 5.003])
    msgs = target_stream_messages(
        [_sample(100.0025, x=math.nan, t_send=None, valid=False, result="nan"), _sample(100.0015),
         _sample(99.0), _sample(101.0)],
        t_local, t,
    )  # fmt: skip
    assert [m["t"] for m in msgs] == pytest.approx([5.0, 5.0015, 5.0025, 5.003])  # held outside
    late = msgs[2]
    assert late["x"] is None and "t_send" not in late and late["valid"] == 0.0
    assert late["result"] == "nan" and late["t_receive"] == 100.0025
    assert msgs[1] == {"t": pytest.approx(5.0015), "t_capture": 0.9, "t_send": 1.0,
                       "t_receive": 100.0015, "x": 0.5, "y": -0.1, "z": 0.3, "valid": 1.0,
                       "result": "ok"}  # fmt: skip
    with pytest.raises(ValueError, match="t_local"):
        target_stream_messages([], t_local[::-1], t)


def _log_columns(n=50):
    t = 1.0 + np.arange(n) * 1e-3
    cols = {"t": t, "tau_d": np.zeros(n), "theta_m": np.zeros(n), "tau_J": np.zeros(n)}
    cols["t_local"] = 200.0 + np.arange(n) * 1e-3
    cols["target"] = np.zeros(n)
    return cols


def test_the_channel_is_written_read_back_and_kept_by_convert(tmp_path: Path):
    cols = _log_columns()
    stream = target_stream_messages([_sample(200.0101), _sample(200.0302, x=math.nan)],
                                    cols["t_local"], cols["t"])  # fmt: skip
    path = tmp_path / "a.mcap"
    write_log(path, cols, {"source": "test"}, target_stream=stream)
    with path.open("rb") as f:
        reader = make_reader(f)
        found = [
            (ch.topic, schema.name, msg.log_time, json.loads(msg.data))
            for schema, ch, msg in reader.iter_messages(topics=[TARGET_STREAM_TOPIC])
        ]
    assert [(topic, name) for topic, name, _, _ in found] == [
        (TARGET_STREAM_TOPIC, "lbrtrack.TargetSample")
    ] * 2
    origin = time_origin_ns(read_log(path).metadata)
    assert origin > 0  # UTC at robot time 0
    assert [at - origin for _, _, at, _ in found] == [time_ns(1.0101), time_ns(1.0302)]
    assert found[1][3]["x"] is None
    assert read_mcap_extras(path)["target_stream"] == [m for *_, m in found]
    log = read_log(path)  # the rows are unchanged by the extra channel
    assert np.array_equal(log.t, cols["t"]) and list(log.columns) == list(cols)
    assert main(["convert", str(path), str(tmp_path / "b.mcap")]) == 0
    assert read_mcap_extras(tmp_path / "b.mcap")["target_stream"] == [m for *_, m in found]
    # a CSV log has no place for it (track writes the stream beside it): the rows alone
    write_log(tmp_path / "a.csv", cols, {"source": "test"}, target_stream=stream)
    assert list(read_log(tmp_path / "a.csv").columns) == list(cols)
    write_log(tmp_path / "none.mcap", cols, {"source": "test"})
    assert "target_stream" not in read_mcap_extras(tmp_path / "none.mcap")


@pytest.fixture(scope="module")
def track_mcap(tmp_path_factory) -> Path:
    """A real ``track --emulate --log x.mcap`` session (hand on the robot clock, 1 s)."""
    out = tmp_path_factory.mktemp("track") / "x.mcap"
    argv = ["track", "--emulate", "--lockstep-targets", "--duration", "1", "--log", str(out)]
    assert main([*argv, "--json"]) == 0
    return out


def test_track_writes_every_received_sample_on_the_channel(track_mcap: Path, capsys):
    capsys.readouterr()
    stream = read_mcap_extras(track_mcap)["target_stream"]
    csv = track_mcap.with_name("x.targets.csv")
    rows = [line.split(",") for line in csv.read_text().splitlines() if line[:1].isdigit()]
    assert len(stream) == len(rows) > 50  # 120 Hz over the run
    for msg, row in zip(stream, rows, strict=True):  # the CSV keeps 6 decimals
        assert msg["x"] == pytest.approx(float(row[1]), abs=1e-6)
        assert msg["t_receive"] == pytest.approx(float(row[6]), abs=1e-6)
        assert msg["result"] == row[7]
    log = read_log(track_mcap)
    t = [m["t"] for m in stream]
    assert np.all(np.diff(t) >= 0.0) and log.t[0] <= t[0] and t[-1] <= log.t[-1]


def test_the_shipped_layout_plots_only_channels_a_session_file_has(track_mcap: Path):
    layout = json.loads(foxglove_layout_path().read_text(encoding="utf-8"))  # valid JSON
    assert layout["version"] == 1 and layout["content"]["type"] in ("split", "panel")
    fields: dict[str, set[str]] = {}
    with track_mcap.open("rb") as f:
        reader = make_reader(f)
        for _, channel, message in reader.iter_messages():
            if channel.message_encoding == "json":  # the ROS 2 channels: test_ros
                fields.setdefault(channel.topic, set()).update(json.loads(message.data))
    refs = layout_references(layout, ("value", "topicPath", "topic", "path"))
    assert len(refs) >= 15
    for ref in refs:
        topic, _, field = ref.partition(".")
        assert topic in fields, f"{ref}: no channel {topic} in a track session's MCAP file"
        name, _, index = field.partition("[")
        if name:
            assert name in fields[topic], f"{ref}: {topic} messages have no field {name!r}"
        if index:
            assert 0 <= int(index.rstrip("]")) < 7, ref


def test_track_draws_the_hand_in_the_base_frame(track_mcap: Path):
    from mcap_ros2.decoder import DecoderFactory

    log = read_log(track_mcap)
    frame = json.loads(log.metadata["base_from_tracker"])
    assert frame == {"rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                     "translation": [0.0, 0.0, 0.0]}  # the default mapping  # fmt: skip
    stream = read_mcap_extras(track_mcap)["target_stream"]
    finite = [m for m in stream if None not in (m["x"], m["y"], m["z"])]
    with track_mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        hands = list(reader.iter_decoded_messages(topics=["/hand/marker"]))
    assert len(hands) == len(finite) > 50
    origin = time_origin_ns(log.metadata)
    for (_, _, message, marker), sample in zip(hands, finite, strict=True):
        p = marker.pose.position
        assert (p.x, p.y, p.z) == (sample["x"], sample["y"], sample["z"])  # identity frame
        assert message.log_time == origin + time_ns(sample["t"])
        assert marker.header.frame_id == "link_0" and marker.ns == "hand"
