"""open_source: command-line source specs and their errors."""

import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.targets.sources.factory import open_source
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.udp_source import UdpTargetSource
from lbrtrack.testing.natnet_sender import NatNetSender


def test_udp_synthetic_and_csv_specs(tmp_path):
    udp = open_source("udp:127.0.0.1:0", body="2")
    try:
        assert isinstance(udp, UdpTargetSource) and udp.body == 2
        assert udp.address[0] == "127.0.0.1"
    finally:
        udp.close()
    synthetic = open_source("synthetic:7", duration=3.0, latency=0.02)
    assert isinstance(synthetic, PathSource)
    first = synthetic.start(0.0).pending(0.03)
    assert [s.seq for s in first] == [0, 1]
    assert first[0].t_send - first[0].t_capture == pytest.approx(0.004)
    path = tmp_path / "hand.csv"
    path.write_text("t,x,y,z\n0,1,0,0\n0.5,0,1,0\n")
    replay = open_source(f"csv:{path}")
    assert len(replay.start(0.0).pending(1.0)) == 2


def test_natnet_spec_connects_to_the_given_port():
    sender = NatNetSender(bodies={"hand": 1}).start()
    try:
        source = open_source(f"natnet:127.0.0.1:{sender.command_address[1]}", body="hand")
        try:
            assert source.version == (4, 1, 0, 0)
        finally:
            source.close()
    finally:
        sender.close()


@pytest.mark.parametrize(
    ("spec", "body", "match"),
    [
        ("optitrack:1.2.3.4", None, "unknown kind 'optitrack'"),
        ("natnet:", "hand", r"expected natnet:SERVER\[:PORT\]"),
        ("natnet:1.2.3.4", None, "needs --body"),
        ("udp:", None, "expected udp:PORT"),
        ("udp:70000", None, "out of range"),
        ("udp:abc", None, "'abc' is not a number"),
        ("udp:0", "hand", "a UDP body id is a number"),
        ("csv:", None, "expected csv:FILE"),
        ("synthetic:x", None, "'x' is not an integer"),
    ],
)
def test_bad_specs_say_what_was_expected(spec, body, match):
    with pytest.raises(ParameterError, match=match):
        open_source(spec, body=body)


def test_allow_binds_a_udp_source_and_is_refused_elsewhere():
    udp = open_source("udp:127.0.0.1:0", allowed_sender="127.0.0.1")
    try:
        assert udp.allowed is not None and udp.allowed.admits(("127.0.0.1", 5000))
        assert not udp.allowed.admits(("10.0.0.9", 5000))
    finally:
        udp.close()
    with pytest.raises(ParameterError, match="--allow applies to a udp: source"):
        open_source("synthetic:1", allowed_sender="127.0.0.1")
