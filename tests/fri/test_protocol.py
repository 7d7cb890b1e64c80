"""Byte-exact encodings and validation of the FRI protocol module.

The expected bytes are derived by hand from the wire rules (proto2 tags = field << 3 | wire
type, little-endian doubles, varints), not produced by protobuf, so that an encoder change that
still round-trips but changes the wire format is caught.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest

from lbrtrack.fri import (
    CommandData,
    CommandDecoder,
    FriDecodeError,
    FriEncodeError,
    FriVersion,
    MonitoringData,
    MonitoringDecoder,
    MonitoringEncoder,
    SessionState,
    decode_command,
    decode_monitoring,
    encode_command,
    encode_monitoring,
)
from lbrtrack.fri.protocol import frame, unframe
from lbrtrack.fri.schema import proto_file_name, render_proto

# Hand-derived pieces. Monitoring id 0x245142 as varint: c2 a2 91 01; command id 0x34001: 81 80 0d.
MON_ID = "08c2a29101"
CMD_ID = "0881800d"
D0 = "00" * 8  # 0.0
D05 = "000000000000e03f"  # 0.5
D1 = "000000000000f03f"  # 1.0
D_NEG2 = "00000000000000c0"  # -2.0


def joints_unpacked(double_hex: str) -> str:
    """Seven unpacked doubles: tag 0x09 + 8 bytes each (63 bytes)."""
    return ("09" + double_hex) * 7


def crc32_bitwise(data: bytes) -> int:
    """Reference reflected CRC-32 (poly 0xEDB88320), independent of zlib."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


def monitoring_ready(version: str, **extra: object) -> MonitoringData:
    data = MonitoringData(
        sequence_counter=7,
        reflected_sequence_counter=3,
        session_state=SessionState.MONITORING_READY,
        quality=2,
        send_period_ms=1,
        receive_multiplier=1,
        measured_joint_position=[0.5] * 7,
        measured_torque=[0.0] * 7,
    )
    for key, value in extra.items():
        setattr(data, key, value)
    return data


# header: 0a 09 | 08 c2a29101 10 07 18 03
MON_HEADER = "0a09" + MON_ID + "10071803"
# monitorData (field 3): 1a 8201 | 0a 3f <7 x 0.5> 12 3f <7 x 0.0>
MON_DATA = "1a8201" + "0a3f" + joints_unpacked(D05) + "123f" + joints_unpacked(D0)
# connectionInfo (field 4): 22 08 | 08 02 (MONITORING_READY) 10 02 (GOOD) 18 01 20 01
MON_CONN = "2208" + "08021002" + "18012001"
MON_READY_HEX = MON_HEADER + MON_DATA + MON_CONN


@pytest.mark.parametrize("version", ["1.11", "1.15", "2.5"])
def test_monitoring_bytes_bare_versions(version: str) -> None:
    assert encode_monitoring(monitoring_ready(version), version).hex() == MON_READY_HEX
    assert len(bytes.fromhex(MON_READY_HEX)) == 11 + 133 + 10


def test_monitoring_bytes_2_7_framed_with_crc() -> None:
    body = bytes.fromhex(MON_READY_HEX)
    expected = struct.pack("<I", len(body)) + body + struct.pack("<I", crc32_bitwise(body))
    assert encode_monitoring(monitoring_ready("2.7"), "2.7") == expected
    assert expected[:4].hex() == "9a000000"  # 154 bytes of message


def test_commanding_monitoring_bytes_ipo_and_packed_external_force() -> None:
    data = monitoring_ready(
        "2.7",
        session_state=SessionState.COMMANDING_ACTIVE,
        quality=3,
        ipo_joint_position=[1.0] * 7,
        client_command_mode=3,
        overlay_type=1,
        tracking_performance=1.0,
        external_force=[0.0, 0.0, -2.0, 0.0, 0.0, 0.0],
    )
    # monitorData gains field 6 externalForce: 32 32 | 0a 30 <6 packed doubles>
    mon_data = (
        "1ab601"
        + "0a3f"
        + joints_unpacked(D05)
        + "123f"
        + joints_unpacked(D0)
        + "3232"
        + "0a30"
        + D0 * 2
        + D_NEG2
        + D0 * 3
    )
    conn = "2208" + "08041003" + "18012001"
    # ipoData (field 5): 2a 4e | 0a 3f <7 x 1.0> 50 03 (TORQUE) 58 01 (JOINT) 61 <1.0>
    ipo = "2a4e" + "0a3f" + joints_unpacked(D1) + "5003" + "5801" + "61" + D1
    body = bytes.fromhex(MON_HEADER + mon_data + conn + ipo)
    expected = struct.pack("<I", len(body)) + body + struct.pack("<I", crc32_bitwise(body))
    assert encode_monitoring(data, "2.7") == expected
    decoded = decode_monitoring(expected, "2.7")
    assert decoded.external_force == [0.0, 0.0, -2.0, 0.0, 0.0, 0.0]
    assert decoded.ipo_joint_position == [1.0] * 7
    assert (decoded.client_command_mode, decoded.overlay_type) == (3, 1)


def test_fields_a_version_lacks_are_left_out() -> None:
    """commandedJointPosition is 1.x only; the timestamp (field 15) is absent in 2.7."""
    data = monitoring_ready(
        "x", commanded_joint_position=[0.5] * 7, timestamp_sec=1, timestamp_nanosec=2
    )
    # 1.x: monitorData adds field 3 (1a 3f ...) and field 15 timestamp: 7a 04 | 08 01 10 02
    v1 = encode_monitoring(data, "1.14").hex()
    mon_data = (
        "1ac901"
        + "0a3f"
        + joints_unpacked(D05)
        + "123f"
        + joints_unpacked(D0)
        + "1a3f"
        + joints_unpacked(D05)
        + "7a0408011002"
    )
    assert v1 == MON_HEADER + mon_data + MON_CONN
    # 2.5 keeps the timestamp but drops commandedJointPosition.
    v25 = encode_monitoring(data, "2.5").hex()
    assert v25 == MON_HEADER + "1a8801" + MON_DATA[6:] + "7a0408011002" + MON_CONN
    # 2.7 has neither.
    assert encode_monitoring(data, "2.7")[4:-4].hex() == MON_READY_HEX


def test_header_only_command_bytes() -> None:
    expected = "0a08" + CMD_ID + "1000" + "1801"
    assert encode_command(CommandData(0, 1), "2.5").hex() == expected


def test_torque_command_bytes_position_and_torque_unpacked() -> None:
    cmd = CommandData(
        sequence_counter=0,
        reflected_sequence_counter=1,
        joint_position=[0.0] * 7,
        joint_torque=[1.0] * 7,
    )
    body = (
        "0a08"
        + CMD_ID
        + "10001801"
        + "128201"
        + "0a3f"
        + joints_unpacked(D0)
        + "1a3f"
        + joints_unpacked(D1)
    )
    assert encode_command(cmd, "1.15").hex() == body
    raw = bytes.fromhex(body)
    framed = encode_command(cmd, "2.7")
    assert framed == struct.pack("<I", 143) + raw + struct.pack("<I", crc32_bitwise(raw))


def test_wrench_command_is_packed() -> None:
    cmd = CommandData(0, 0, joint_position=[0.0] * 7, wrench=[1.0, 0, 0, 0, 0, 0])
    expected = (
        "0a08"
        + CMD_ID
        + "10001800"
        + "1275"
        + "0a3f"
        + joints_unpacked(D0)
        + "1232"
        + "0a30"
        + D1
        + D0 * 5
    )
    assert encode_command(cmd, "2.5").hex() == expected


def test_decoders_accept_packed_joint_values() -> None:
    packed_jv = "0a38" + D05 * 7  # measuredJointPosition as one packed run (56 bytes)
    body = MON_HEADER + "1a7d" + "0a3a" + packed_jv + "123f" + joints_unpacked(D0) + MON_CONN
    decoded = decode_monitoring(bytes.fromhex(body), "1.15")
    assert decoded.measured_joint_position == [0.5] * 7
    assert decoded.measured_torque == [0.0] * 7


def test_round_trip_all_versions_and_counters() -> None:
    q = [0.1 * i - 0.3 for i in range(7)]
    for version in FriVersion:
        data = monitoring_ready(
            version.value, measured_joint_position=q, sequence_counter=2**32 - 1
        )
        out = decode_monitoring(encode_monitoring(data, version), version)
        assert out.measured_joint_position == q
        assert out.sequence_counter == 2**32 - 1
        assert out.session_state == SessionState.MONITORING_READY
        cmd = CommandData(5, 2**32 - 1, joint_position=q, joint_torque=[-1.5] * 7)
        back = decode_command(encode_command(cmd, version), version)
        assert (back.sequence_counter, back.reflected_sequence_counter) == (5, 2**32 - 1)
        assert back.joint_position == q and back.joint_torque == [-1.5] * 7


def test_hot_path_decoder_reuses_lists() -> None:
    dec = MonitoringDecoder("2.7")
    out = MonitoringData()
    dec.decode(encode_monitoring(monitoring_ready("2.7"), "2.7"), out)
    first = out.measured_joint_position
    dec.decode(
        encode_monitoring(monitoring_ready("2.7", measured_joint_position=[0.25] * 7), "2.7"),
        out,
    )
    assert out.measured_joint_position is first
    assert first == [0.25] * 7


def test_encoder_clears_fields_between_messages() -> None:
    enc = MonitoringEncoder("1.15")
    enc.encode(monitoring_ready("1.15", ipo_joint_position=[1.0] * 7, client_command_mode=1))
    assert enc.encode(monitoring_ready("1.15")).hex() == MON_READY_HEX


# --- rejection ------------------------------------------------------------------------------


def reason_of(datagram: bytes, version: str, side: str = "monitoring") -> str:
    decoder = MonitoringDecoder(version) if side == "monitoring" else CommandDecoder(version)
    with pytest.raises(FriDecodeError) as info:
        decoder.decode(datagram)
    return info.value.reason


def test_rejects_wrong_identifier() -> None:
    # A command datagram given to the monitoring decoder, and vice versa.
    cmd = bytes.fromhex("0a08" + CMD_ID + "10001801")
    mon = bytes.fromhex(MON_READY_HEX)
    assert reason_of(cmd, "1.15") == "identifier"
    assert reason_of(mon, "1.15", "command") == "identifier"


def test_rejects_missing_required_header_field() -> None:
    # header without reflectedSequenceCounter: 0a 07 | 08 c2a29101 10 07
    body = "0a07" + MON_ID + "1007" + MON_DATA + MON_CONN
    assert reason_of(bytes.fromhex(body), "1.15") == "required"
    # connectionInfo without quality
    body = MON_HEADER + MON_DATA + "2206" + "0802" + "18012001"
    assert reason_of(bytes.fromhex(body), "1.15") == "required"


def test_rejects_unknown_session_state_as_missing_required() -> None:
    body = MON_HEADER + MON_DATA + "2208" + "08091002" + "18012001"
    assert reason_of(bytes.fromhex(body), "2.5") == "required"


@pytest.mark.parametrize("count", [6, 8])
def test_rejects_joint_count_other_than_seven(count: int) -> None:
    jv = ("09" + D05) * count
    md = "0a" + f"{9 * count:02x}" + jv + "123f" + joints_unpacked(D0)
    body = MON_HEADER + "1a" + _varint(len(md) // 2) + md + MON_CONN
    assert reason_of(bytes.fromhex(body), "1.15") == "joint_count"


@pytest.mark.parametrize("bad", ["000000000000f87f", "000000000000f07f", "000000000000f0ff"])
def test_rejects_non_finite_joint_values(bad: str) -> None:
    jv = "09" + bad + ("09" + D05) * 6
    body = MON_HEADER + "1a8201" + "0a3f" + jv + "123f" + joints_unpacked(D0) + MON_CONN
    assert reason_of(bytes.fromhex(body), "1.15") == "non_finite"
    cmd = "0a08" + CMD_ID + "10001801" + "1241" + "1a3f" + jv
    assert reason_of(bytes.fromhex(cmd), "1.15", "command") == "non_finite"


def test_rejects_monitoring_without_measurements_or_commanding_ipo() -> None:
    assert reason_of(bytes.fromhex(MON_HEADER + MON_CONN), "1.15") == "missing"
    assert reason_of(bytes.fromhex(MON_HEADER + MON_DATA), "1.15") == "missing"
    commanding = MON_HEADER + MON_DATA + "2208" + "08041003" + "18012001"
    assert reason_of(bytes.fromhex(commanding), "1.15") == "missing"


def test_rejects_sizes_and_garbage() -> None:
    assert reason_of(b"", "1.15") == "size"
    assert reason_of(bytes(1501), "1.15") == "size"
    assert reason_of(b"\xff\xff\xff", "1.15") == "parse"
    # a wrench of five elements
    cmd = "0a08" + CMD_ID + "10001801" + "122a" + "1228" + "0a26" + D0 * 5 + "0000"
    assert reason_of(bytes.fromhex(cmd[:-4]), "2.5", "command") in {"parse", "structure"}


def test_rejects_bad_2_7_framing() -> None:
    good = encode_monitoring(monitoring_ready("2.7"), "2.7")
    assert decode_monitoring(good, "2.7").sequence_counter == 7
    wrong_crc = good[:-1] + bytes([good[-1] ^ 0x01])
    assert reason_of(wrong_crc, "2.7") == "crc"
    flipped = bytearray(good)
    flipped[20] ^= 0x40
    assert reason_of(bytes(flipped), "2.7") == "crc"
    assert reason_of(good[:-1], "2.7") == "frame"
    assert reason_of(good[:7], "2.7") == "frame"
    # an unframed message is not accepted by a 2.7 decoder, nor a framed one by a 2.5 decoder
    assert reason_of(good[4:-4], "2.7") in {"frame", "crc"}
    assert reason_of(good, "2.5") in {"parse", "required", "identifier", "missing"}


def test_unframe_returns_message_view() -> None:
    body = b"\x0a\x08" + bytes.fromhex(CMD_ID) + b"\x10\x00\x18\x01"
    assert bytes(unframe(frame(body))) == body


def test_encoder_refuses_what_a_decoder_would_reject() -> None:
    with pytest.raises(FriEncodeError, match="7 values"):
        encode_command(CommandData(0, 0, joint_position=[0.0] * 6), "2.5")
    with pytest.raises(FriEncodeError, match="non-finite"):
        encode_command(CommandData(0, 0, joint_torque=[0.0] * 6 + [math.nan]), "2.5")
    with pytest.raises(FriEncodeError):
        encode_command(CommandData(-1, 0), "2.5")
    with pytest.raises(FriEncodeError):
        encode_monitoring(monitoring_ready("2.5", session_state=9), "2.5")
    with pytest.raises(FriEncodeError, match="6 values"):
        encode_command(CommandData(0, 0, wrench=[0.0] * 5), "2.5")


def test_version_names() -> None:
    assert FriVersion.parse("1.16") is FriVersion.V1_14
    assert FriVersion.parse("3.0") is FriVersion.V2_7
    with pytest.raises(ValueError, match="not supported"):
        FriVersion.parse("1.5")


@pytest.mark.parametrize("version", list(FriVersion))
def test_checked_in_proto_files_match_the_schema_table(version: FriVersion) -> None:
    import lbrtrack.fri

    path = Path(lbrtrack.fri.__file__).parent / proto_file_name(version)
    assert path.read_text() == render_proto(version)


def _varint(n: int) -> str:
    out = []
    while True:
        byte = n & 0x7F
        n >>= 7
        out.append(byte | (0x80 if n else 0))
        if not n:
            return bytes(out).hex()
