"""The generic UDP target datagram (version 1): encoding, loopback reception, bad input."""

import math
import struct
import time
import zlib

import pytest

from lbrtrack.targets.conditioning import TargetConditioner
from lbrtrack.targets.sources.udp_source import (
    SIZE,
    DatagramError,
    TargetDatagram,
    UdpTargetSender,
    UdpTargetSource,
    decode_datagram,
    encode_datagram,
)


@pytest.fixture
def link():
    source = UdpTargetSource(0, "127.0.0.1")
    sender = UdpTargetSender("127.0.0.1", source.address[1], body=3)
    yield source, sender
    sender.close()
    source.close()


def test_datagram_layout_is_the_documented_one():
    d = TargetDatagram(7, 1234.5, 1234.506, 0.1, -0.2, 0.3, valid=True, body=3)
    data = encode_datagram(d)
    assert len(data) == SIZE == 56
    assert data[:4] == b"LBRT" and data[4] == 1 and data[5] == 0x01
    assert struct.unpack_from("<HI5d", data, 6) == (3, 7, 1234.5, 1234.506, 0.1, -0.2, 0.3)
    assert struct.unpack_from("<I", data, 52)[0] == zlib.crc32(data[:52])
    assert decode_datagram(data) == d


def test_unknown_send_time_travels_as_nan():
    d = TargetDatagram(1, 5.0, None, 0.0, 0.0, 0.0, valid=False)
    back = decode_datagram(encode_datagram(d))
    assert back.t_send is None and back.valid is False


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda b: b[:40], "length 40 bytes, expected 56"),
        (lambda b: b + b"\0", "length 57"),
        (lambda b: b"XXXX" + b[4:], "bad magic"),
        (lambda b: b[:4] + b"\x02" + b[5:], "unknown datagram version 2"),
        (lambda b: b[:30] + bytes([b[30] ^ 0xFF]) + b[31:], "crc mismatch"),
    ],
)
def test_bad_datagrams_are_named(mutate, match):
    good = encode_datagram(TargetDatagram(1, 2.0, 2.001, 0.5, 0.5, 0.5))
    with pytest.raises(DatagramError, match=match):
        decode_datagram(mutate(good))


def test_loopback_round_trip(link):
    source, sender = link
    before = time.monotonic()
    sender.send(100.0, 0.8, 0.1, 0.3, t_send=100.002)
    s = source.read(1.0)
    assert s is not None
    assert (s.seq, s.t_capture, s.t_send, s.x, s.y, s.z, s.valid) == (
        0,
        100.0,
        100.002,
        0.8,
        0.1,
        0.3,
        True,
    )
    assert before <= s.t_receive <= time.monotonic()
    assert source.status == "ok"


def test_bad_datagrams_are_dropped_counted_and_reported(link):
    source, sender = link
    sender.send_raw(b"hello")
    sender.send_raw(encode_datagram(TargetDatagram(0, 1.0, None, 0, 0, 0))[:-1] + b"\0")
    assert source.read(0.2) is None
    assert source.bad == 2
    assert source.status == "bad datagram: crc mismatch"
    sender.send(2.0, 1.0, 0.0, 0.0)
    s = source.read(1.0)
    assert s is not None and s.x == 1.0 and source.status == "ok"


def test_body_filter_skips_other_bodies():
    source = UdpTargetSource(0, "127.0.0.1", body=2)
    other = UdpTargetSender("127.0.0.1", source.address[1], body=1)
    mine = UdpTargetSender("127.0.0.1", source.address[1], body=2)
    try:
        other.send(1.0, 9.0, 9.0, 9.0)
        mine.send(1.0, 0.5, 0.0, 0.0)
        s = source.read(1.0)
        assert s is not None and s.x == 0.5 and source.other_body == 1
    finally:
        for c in (other, mine, source):
            c.close()


def test_nan_position_reaches_the_conditioner_which_rejects_it(link):
    source, sender = link
    sender.send(3.0, math.nan, 0.0, 0.0)
    s = source.read(1.0)
    assert s is not None and not s.finite
    assert TargetConditioner().add_sample(s) == "nan rejected"


def test_read_returns_none_after_the_timeout(link):
    source, _ = link
    t0 = time.monotonic()
    assert source.read(0.05) is None
    assert 0.04 < time.monotonic() - t0 < 0.5
    assert source.read(0.0) is None


def test_a_source_bound_to_one_sender_drops_and_counts_the_others():
    mine = UdpTargetSender("127.0.0.1", 9, local=("127.0.0.1", 0))
    source = UdpTargetSource(0, "127.0.0.1", allowed_sender=f"127.0.0.1:{mine.local[1]}")
    mine.target = ("127.0.0.1", source.address[1])
    intruder = UdpTargetSender("127.0.0.1", source.address[1])
    try:
        intruder.send(1.0, 9.0, 9.0, 9.0)
        assert source.read(0.2) is None
        assert source.foreign == 1 and source.received == 0
        assert "not the allowed sender 127.0.0.1:" in source.status
        mine.send(2.0, 0.5, 0.0, 0.0)
        s = source.read(1.0)
        assert s is not None and s.x == 0.5 and source.status == "ok"
        assert source.foreign == 1
    finally:
        for c in (intruder, mine, source):
            c.close()


@pytest.mark.parametrize(
    ("spec", "match"),
    [("127.0.0.1:x", "port 'x' is not a number"), (":5", "expected HOST or HOST:PORT")],
)
def test_a_bad_allowed_sender_is_refused(spec, match):
    from lbrtrack.errors import ParameterError

    with pytest.raises(ParameterError, match=match):
        UdpTargetSource(0, "127.0.0.1", allowed_sender=spec)
