"""The live view: a WebSocket client on 127.0.0.1 receives a lockstep run's rows, decimated.

The rows a subscriber gets depend on the log only (every ``decimate``-th row, by index, plus
the final flush), so the test compares them value for value with the session's log.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import websockets.sync.client as ws_client

from lbrtrack import native as native_core
from lbrtrack.errors import ParameterError
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live import LinkSettings, run_tracking_session
from lbrtrack.live.client import LOG_EXTRA
from lbrtrack.recording import REQUIRED_COLUMNS
from lbrtrack.recording.view import LiveView, parse_view_address
from lbrtrack.trajectories import MinimumJerk

NAMES = REQUIRED_COLUMNS + LOG_EXTRA
#: Generous receive timeout (s): only a failure waits for it.
RECV_TIMEOUT_S = 20.0


#: The ROS 2 channels the view serves beside the JSON ones (lbrtrack.recording.ros).
ROS_TOPICS = {
    "/joint_states", "/joint_states/commanded", "/joint_states/target", "/tf", "/tf_static",
    "/robot_description", "/target/marker",
}  # fmt: skip
ENCODINGS: dict[str, tuple[str, str]] = {}


def _subscribe_all(ws) -> dict[int, str]:
    """Read serverInfo + advertise, subscribe to every channel; subscription id -> topic."""
    topics: dict[int, str] = {}
    info = json.loads(ws.recv(timeout=RECV_TIMEOUT_S))
    assert info["op"] == "serverInfo" and info["name"] == "lbrtrack"
    while len(topics) < 8 + len(ROS_TOPICS):
        msg = json.loads(ws.recv(timeout=RECV_TIMEOUT_S))
        assert msg["op"] == "advertise"
        for ch in msg["channels"]:
            ros = ch["topic"] in ROS_TOPICS
            assert ch["encoding"] == ("cdr" if ros else "json")
            ENCODINGS[ch["topic"]] = (ch["schemaName"], ch.get("schema", ""))
            topics[ch["id"]] = ch["topic"]
    subs = [{"id": i, "channelId": cid} for i, cid in enumerate(topics)]
    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    return {i: topics[cid] for i, cid in enumerate(topics)}


@pytest.mark.parametrize("native", [None, False], ids=["native-loop", "python-loop"])
def test_a_websocket_client_receives_the_runs_rows(native: bool | None) -> None:
    """Native loop: fed by the Python thread watching it; Python loop: by a view thread."""
    move = MinimumJerk(0.0, 0.3, 0.6, start=0.1)
    with LiveView(NAMES, port=0, decimate=25) as view:
        assert view.port > 0
        with ws_client.connect(view.url, subprotocols=["foxglove.sdk.v1"]) as ws:
            assert ws.subprotocol == "foxglove.sdk.v1"
            by_sub = _subscribe_all(ws)
            assert set(by_sub.values()) == {
                "/joint/state", "/joint/command", "/target", "/session", "/link/error",
                "/arm/state", "/controller", "/statistics", *ROS_TOPICS,
            }  # fmt: skip
            assert view.wait_subscribed(RECV_TIMEOUT_S)
            result = run_tracking_session(
                "fsf",
                move,
                link=LinkSettings(gap_timeout_s=30.0, harness=EMULATED),
                handle_sigint=False,
                view=view,
                native=native,
            )
            n = len(result.log)
            expected = len(range(0, n, 25))
            assert view.published_rows == expected
            got: dict[str, list[tuple[int, dict]]] = {}
            while len(got.get("/joint/state", [])) < expected or "/statistics" not in got:
                data = ws.recv(timeout=RECV_TIMEOUT_S)
                assert isinstance(data, bytes) and data[0] == 1  # messageData
                sub, log_time = struct.unpack_from("<IQ", data, 1)
                topic = by_sub[sub]
                payload = data[13:] if topic in ROS_TOPICS else json.loads(data[13:])
                got.setdefault(topic, []).append((log_time, payload))
    log = result.log
    python_loop = native is False or bool(native_core.why_not())
    assert log.metadata["loop"] == ("python" if python_loop else "native")
    rows = np.arange(0, n, 25)
    state = got["/joint/state"]
    assert [m["t"] for _, m in state] == log.t[rows].tolist()
    assert [m["theta_m"] for _, m in state] == log.theta_m[rows].tolist()
    assert [m["tau_J"] for _, m in state] == log.tau_J[rows].tolist()
    assert [lt for lt, _ in state] == [round(t * 1e9) for t in log.t[rows]]
    command = [m for _, m in got["/joint/command"]]
    assert [m["tau_d"] for m in command] == log.tau_d[rows].tolist()
    error = [m["est"] for _, m in got["/link/error"]]
    des, est = log.column("theta_l_des")[rows], log.column("theta_l_est")[rows]
    assert error == (des - est).tolist()
    # the controller description names the gains that ran; the statistics count the cycles
    controller = got["/controller"][0][1]
    assert controller["controller"] == "fsf"
    assert controller["gains"] == result.as_dict()["gains"]
    stats = got["/statistics"][-1][1]
    assert stats["client"]["accepted"] == result.client_stats["accepted"]
    arm = [m for _, m in got["/arm/state"]]
    assert [m["tau_J"][3] for m in arm] == log.column("tau_J_A4")[rows].tolist()
    assert [m["tau_d"][0] for m in arm] == log.tau_d[rows].tolist()
    assert [m["tau_d"][6] for m in arm] == log.column("tau_d_A7")[rows].tolist()
    sessions = [m for _, m in got["/session"]]
    assert sessions[-1]["state_name"] == "COMMANDING_ACTIVE"
    # the ROS 2 channels: joint states per published row, the arm description latched
    from mcap_ros2._dynamic import generate_dynamic

    name, text = ENCODINGS["/joint_states"]
    decode = generate_dynamic(name, text)[name]
    states = [decode(b) for _, b in got["/joint_states"]][: len(rows)]
    assert [s.position[0] for s in states] == log.theta_m[rows].tolist()
    assert [s.position[3] for s in states] == log.column("theta_m_A4")[rows].tolist()
    assert list(states[0].name) == [f"A{j}" for j in range(1, 8)]
    name, text = ENCODINGS["/robot_description"]
    urdf = generate_dynamic(name, text)[name](got["/robot_description"][0][1]).data
    assert urdf.startswith("<robot") and "<visual>" in urdf
    assert 1 <= len(got["/tf"]) <= len(rows)  # once a batch
    name, text = ENCODINGS["/tf"]
    tf = generate_dynamic(name, text)[name](got["/tf"][-1][1])
    assert [x.child_frame_id for x in tf.transforms] == [f"link_{j}" for j in range(1, 8)]


def test_view_arguments_are_checked() -> None:
    assert parse_view_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_view_address("8766") == ("127.0.0.1", 8766)
    with pytest.raises(ParameterError, match="expected HOST:PORT"):
        parse_view_address("localhost:http")
    with pytest.raises(ParameterError, match="decimate"):
        LiveView(NAMES, decimate=0)
    with pytest.raises(ParameterError, match="publish_hz"):
        LiveView(NAMES, publish_hz=0.0)
    with LiveView(NAMES, port=0) as first, pytest.raises(ParameterError, match="cannot serve"):
        LiveView(NAMES, port=first.port).start()


def test_an_emulated_run_with_view_is_paced_and_can_wait_for_a_viewer(capsys) -> None:
    """``--view`` on an emulated run: robot time follows the wall clock (a lower bound only:
    a loaded machine is slower, never faster); ``--view-wait`` waits for a subscriber first."""
    import time

    from lbrtrack.cli.main import main

    argv = ["run", "--emulate", "--trajectory", "minimum-jerk", "--duration", "0.5", "--view"]
    start = time.monotonic()
    code = main([*argv, "--view-address", "127.0.0.1:0", "--view-wait", "0.3", "--json"])
    elapsed = time.monotonic() - start
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert "waiting up to 0.3 s for a viewer" in captured.err and "no viewer" in captured.err
    assert summary["active_s"] >= 0.5
    assert summary["wall_s"] >= 0.95 * summary["active_s"]  # paced: not lockstep speed
    assert elapsed >= 0.3 + 0.5


def test_track_arm_feeds_the_view_with_its_log_rows() -> None:
    from lbrtrack.live.arm_session import ArmTargetSettings, run_arm_session
    from lbrtrack.live.settings import RunSettings, TargetSettings

    with LiveView(NAMES, port=0, decimate=10) as view:
        settings = RunSettings(
            "fsf",
            TargetSettings(source="synthetic3d:0"),
            link=LinkSettings(harness=EMULATED),
            duration=0.3,
            view=view,
        )
        result = run_arm_session(settings, ArmTargetSettings(lockstep=True))
    assert len(result.log) > 300
    assert view.published_rows == -(-len(result.log) // 10)  # every 10th row, by index
