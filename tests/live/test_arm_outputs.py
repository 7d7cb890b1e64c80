"""``track --arm`` has what an A1 session has: the live view streams its rows, the status
line runs beside the loop, the received hand samples are written as the target stream beside
the log, and the log carries the controller and statistics extras (both loops, lockstep)."""

from __future__ import annotations

import pytest

pytest.importorskip("pinocchio")

from lbrtrack import native as native_core
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live.arm_session import ArmTargetSettings, run_arm_session
from lbrtrack.live.client import LOG_EXTRA
from lbrtrack.live.link import LinkSettings
from lbrtrack.live.settings import RunSettings, TargetSettings
from lbrtrack.recording import REQUIRED_COLUMNS, read_log
from lbrtrack.recording.view import LiveView


@pytest.mark.parametrize("native", [None, False], ids=["native-loop", "python-loop"])
def test_the_arm_session_streams_the_view_and_writes_the_target_stream(native, tmp_path) -> None:
    if native is None and native_core._core is None:
        pytest.skip("the native core is not built (no C++ compiler at install)")
    calls: list[float] = []

    def status(client, session) -> None:
        calls.append(client.t)

    log_path = tmp_path / "arm.csv"
    with LiveView(REQUIRED_COLUMNS + LOG_EXTRA, port=0, decimate=25) as view:
        settings = RunSettings(
            "fsf",
            TargetSettings(source="synthetic3d:1"),
            link=LinkSettings(harness=EMULATED),
            duration=1.0,
            native=native,
            handle_sigint=False,
            view=view,
            status_period=0.05,
            log_path=log_path,
        )
        result = run_arm_session(settings, ArmTargetSettings(lockstep=True), status=status)
        n = len(result.log)
        # every 25th row by index is published (the final flush included)
        assert view.published_rows == len(range(0, n, 25))
    s = result.as_dict()
    assert s["ended"] == "done" and s["loop"] == ("python" if native is False else "native")
    assert calls, "the status line never ran"
    # the target stream: the hand samples the conditioner received, beside the log
    stream = tmp_path / "arm.targets.csv"
    assert s["target_stream"] == str(stream) and result.stream_path == stream
    received = result.target["received"]
    assert received > 100  # 120 Hz over the run
    assert len(result.target_stream) == received
    lines = [ln for ln in stream.read_text().splitlines() if ln and not ln.startswith("#")]
    assert len(lines) == received + 1  # a header and one row a sample
    # the log as written, with the arm's metadata
    log = read_log(log_path)
    assert log.metadata["source"] == "lbrtrack track --arm"
    assert log.metadata["ended"] == "done" and "truth_alignment" in log.metadata
    assert len(log) == n
