"""Vicon / Qualisys / other systems through the ``motioncapture`` package (libmotioncapture).

The package's own ``mock`` system streams fixed rigid bodies every 10 ms; Qualisys is tried
against a loopback address where no QTM runs (the connection is refused at once).
"""

from __future__ import annotations

import importlib
import math
import time

import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.targets.sources.factory import open_source
from lbrtrack.targets.sources.mocap_source import MotionCaptureSource

pytest.importorskip("motioncapture")


def _samples(source, n, timeout=10.0):
    got = []
    deadline = time.monotonic() + timeout  # a guard: ends as soon as n samples are in
    while len(got) < n and time.monotonic() < deadline:
        s = source.read(0.05)
        if s is not None:
            got.append(s)
    return got


def test_mock_system_streams_the_named_body():
    source = MotionCaptureSource(
        "mock", "hand", {"rigid_bodies": "wand(1,1,1,1,0,0,0);hand(0.1,0.2,0.3,1,0,0,0)"}
    )
    try:
        got = _samples(source, 5)
        assert len(got) == 5 and source.status == "ok"
        assert got[-1].position == pytest.approx((0.1, 0.2, 0.3), abs=1e-6)
        assert [s.seq for s in got] == sorted({s.seq for s in got})  # increasing, no repeats
        assert all(s.valid and s.t_send is None and s.t_capture == s.t_receive for s in got)
        assert source.bodies_seen == {"wand", "hand"}
    finally:
        source.close()


def test_a_non_finite_position_is_passed_on_as_not_valid():
    source = MotionCaptureSource("mock", "hand", {"rigid_bodies": "hand(nan,0,0,1,0,0,0)"})
    try:
        got = _samples(source, 2)
        assert got and not got[0].valid and math.isnan(got[0].x)
    finally:
        source.close()


def test_factory_opens_mocap_and_says_when_the_body_is_missing():
    source = open_source("mocap:mock", body="hand")
    try:
        deadline = time.monotonic() + 10.0  # a guard
        while source.frames < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert source.read(0.0) is None
        assert source.status == "no rigid body named 'hand' (the mock stream has [])"
    finally:
        source.close()


def test_an_unreachable_qualisys_is_counted_and_retried():
    source = MotionCaptureSource("qualisys", "hand", {"hostname": "127.0.0.1"}, retry_s=0.05)
    try:
        deadline = time.monotonic() + 20.0  # a guard: ends after the second attempt
        while source.errors < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert source.errors >= 2 and source._thread.is_alive()
        assert source.status.startswith("qualisys error: ")
        assert "127.0.0.1" in source.status
    finally:
        source.close()


@pytest.mark.parametrize(
    ("spec", "body", "message"),
    [
        ("vicon:", "hand", "expected vicon:HOST"),
        ("qualisys:", "hand", "expected qualisys:HOST"),
        ("mocap:", "hand", r"expected mocap:TYPE\[:HOST\]"),
        ("vicon:10.0.0.5", None, "needs --body NAME"),
    ],
)
def test_bad_specs(spec, body, message):
    with pytest.raises(ParameterError, match=message):
        open_source(spec, body=body)


def test_missing_package_says_how_to_install(monkeypatch):
    real = importlib.import_module

    def fake(name, *args):
        if name == "motioncapture":
            raise ImportError("No module named 'motioncapture'")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", fake)
    with pytest.raises(ParameterError, match=r"pip install 'lbrtrack\[mocap\]'"):
        MotionCaptureSource("vicon", "hand", {"hostname": "10.0.0.5"})
