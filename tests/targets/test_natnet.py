"""NatNet: the real natnet package receiving from a loopback NatNet sender.

The sender (lbrtrack.testing.natnet_sender) plays Motive: it answers NAT_CONNECT with
NAT_SERVERINFO and model-definition requests with NAT_MODELDEF, and streams NAT_FRAMEOFDATA
unicast to the client (or multicast on loopback). Everything between the socket and the sample
is natnet 0.3's own code (a test dependency through the ``dev`` extra).
"""

import importlib
import itertools
import time

import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.targets.conditioning import TargetConditioner
from lbrtrack.targets.sources.natnet_source import NatNetSource, version_supported
from lbrtrack.testing.natnet_sender import (
    BodyPose,
    NatNetSender,
    build_descriptions,
    build_frame,
)

VERSIONS = [(2, 9, 0, 0), (3, 1, 0, 0), (4, 0, 0, 0), (4, 1, 0, 0), (4, 2, 0, 0)]


@pytest.mark.parametrize("version", VERSIONS)
def test_natnet_parses_the_senders_packets(version):
    """The packet layer: natnet's own parser reads back exactly what the sender encoded."""
    from natnet import DataDescriptions, DataFrame, Version
    from natnet.packet_buffer import PacketBuffer

    pk = build_frame(
        version,
        41,
        12.5,
        [BodyPose(1, (0.25, 0.5, 0.75)), BodyPose(3, (1, 2, 3), valid=False)],
        (1000, 1500, 2000),
    )
    buf = PacketBuffer(pk)
    assert (buf.read_uint16(), buf.read_uint16()) == (7, len(pk) - 4)
    frame = DataFrame.read_from_buffer(buf, Version(*version))
    assert buf.pointer == len(pk)  # every byte consumed: the layouts agree
    assert frame.prefix.frame_number == 41
    assert frame.rigid_bodies[0].pos == (0.25, 0.5, 0.75)
    assert frame.suffix.timestamp == 12.5
    if version >= (3, 0, 0, 0):
        assert frame.suffix.stamp_transmit == 2000
    assert frame.rigid_bodies[1].tracking_valid is False
    dd = build_descriptions(version, {"hand": 1, "wand": 3})
    buf = PacketBuffer(dd)
    buf.read_uint16(), buf.read_uint16()
    desc = DataDescriptions.read_from_buffer(buf, Version(*version))
    assert buf.pointer == len(dd)
    assert [(d.name, d.id_num) for d in desc.rigid_bodies] == [("hand", 1), ("wand", 3)]


def stream(sender, source, n, start=0, dt=1 / 120, body=5, latency=0.004):
    got = []
    for i in range(start, start + n):
        pos = (0.5 + 0.001 * i, 0.1, 0.2)
        sender.send_frame(
            i, 100.0 + i * dt, [BodyPose(2, (9.0, 9.0, 9.0)), BodyPose(body, pos)], latency
        )
        s = source.read(0.05)
        while s is not None:
            got.append(s)
            s = source.read(0.0)
        time.sleep(0.002)
    last = start + n - 1
    while not got or got[-1].seq < last:  # a loaded machine may deliver the last frames late
        s = source.read(2.0)
        if s is None:
            break
        got.append(s)
    return got


@pytest.mark.parametrize("multicast", [False, True], ids=["unicast", "multicast"])
def test_rigid_body_by_name_over_loopback(multicast):
    group = ("239.255.42.99", 21511)
    sender = NatNetSender(
        bodies={"wand": 2, "hand": 5}, multicast=group if multicast else None
    ).start()
    source = NatNetSource(
        "127.0.0.1",
        "hand",
        local="127.0.0.1",  # the loopback interface joins the multicast group
        multicast=multicast,
        command_port=sender.command_address[1],
        data_port=group[1],
    )
    try:
        assert source.version == (4, 1, 0, 0)
        got = stream(sender, source, 60)
        assert source.status == "ok"
        assert source.body_id == 5 and source.server_bodies == {"wand": 2, "hand": 5}
        assert len(got) >= 50  # the first frames may precede the model definitions
        last = got[-1]
        assert last.seq == 59
        assert last.position == pytest.approx((0.559, 0.1, 0.2), abs=1e-6)
        assert last.t_capture == pytest.approx(100.0 + 59 / 120)
        # NatNet 3+ stamps: Motive's own 4 ms processing shows in t_send once the tick rate
        # (10 MHz here, not exposed by natnet) is measured against the frame timestamps
        assert last.t_send - last.t_capture == pytest.approx(0.004, abs=1e-6)
        assert all(b.t_receive > a.t_receive for a, b in itertools.pairwise(got))
    finally:
        source.close()
        sender.close()


def test_rigid_body_by_id_and_a_missing_name():
    sender = NatNetSender(version=(3, 1, 0, 0), bodies={"wand": 2, "hand": 5}).start()
    by_id = NatNetSource("127.0.0.1", "5", command_port=sender.command_address[1])
    try:
        got = stream(sender, by_id, 10)
        assert len(got) == 10 and got[0].x == pytest.approx(0.5)
    finally:
        by_id.close()
    missing = NatNetSource("127.0.0.1", "glove", command_port=sender.command_address[1])
    try:
        assert stream(sender, missing, 10) == []
        assert missing.status == "no rigid body named 'glove' (server has ['hand', 'wand'])"
    finally:
        missing.close()
        sender.close()


def test_a_version_older_than_2_is_refused_and_said():
    sender = NatNetSender(version=(1, 9, 0, 0)).start()
    source = NatNetSource("127.0.0.1", "hand", command_port=sender.command_address[1])
    try:
        assert source.status == "unknown NatNet version 1.9.0.0"
        assert source.read(0.05) is None
        cond = TargetConditioner()
        seg = cond.tick(1.0, source.status)
        assert seg[5] == "stale: unknown NatNet version 1.9.0.0"
    finally:
        source.close()
        sender.close()
    assert version_supported((4, 1)) and version_supported((2, 0, 0, 0))
    assert version_supported((5, 0)) and version_supported((4, 4, 0, 0))
    assert not version_supported((1, 9))


@pytest.mark.parametrize("version", [(4, 4, 0, 0), (5, 0, 0, 0)])
def test_a_newer_version_is_read_with_the_newest_layout(version):
    """Motive versions past the known layouts: frames that the 4.2 layout reads to the end."""
    sender = NatNetSender(version=version, bodies={"hand": 5}).start()
    source = NatNetSource("127.0.0.1", "hand", command_port=sender.command_address[1])
    try:
        assert source.version == version
        got = stream(sender, source, 20)
        assert got and got[-1].seq == 19 and source.status == "ok"
        assert got[-1].position == pytest.approx((0.519, 0.1, 0.2), abs=1e-6)
        assert source.malformed == 0
    finally:
        source.close()
        sender.close()


def test_no_server_is_said():
    source = NatNetSource("127.0.0.1", "hand", command_port=9, connect_timeout=0.2)
    assert source.status == "no NatNet server answered at 127.0.0.1:9"
    assert source.read(0.01) is None
    source.close()


def test_missing_package_says_how_to_install(monkeypatch):
    real = importlib.import_module

    def fake(name, *args):
        if name == "natnet":
            raise ImportError("No module named 'natnet'")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", fake)
    with pytest.raises(ParameterError, match=r"pip install 'lbrtrack\[natnet\]'"):
        NatNetSource("127.0.0.1", "hand")
