"""FRI protocol and client costs; decoder fuzzing.

    python benchmarks/bench_fri.py            # encode/decode and client-cycle costs (~20 s)
    python benchmarks/bench_fri.py --fuzz     # + 100 000 fuzzed datagrams per decoder and version

Figures (medians of repeated blocks):
- encode/decode per message with the project's codecs (validation included) against the bare
  protobuf call on the same message (``SerializeToString`` / ``ParseFromString`` +
  ``IsInitialized``), on the C backend;
- one client cycle in one process over loopback UDP (robot socket sends, ``FriSession.step``
  decodes, runs a zero-torque controller, guards, encodes and replies), response latency
  measured by the session from datagram received to reply sent, against the echo floor (receive,
  reply with fixed bytes) in the same run. Goal: p99 response < 0.2 ms (the
  two-process 10-minute run is measured by the emulator; see docs/fri.md).
"""

from __future__ import annotations

import argparse
import socket
import statistics
import sys
import time

from google.protobuf.internal import api_implementation

from lbrtrack.fri.client import ClientConfig, ControllerClient, FriSession
from lbrtrack.fri.protocol import (
    CommandData,
    CommandDecoder,
    CommandEncoder,
    MonitoringData,
    MonitoringDecoder,
    MonitoringEncoder,
)
from lbrtrack.fri.schema import (
    ClientCommandMode,
    ConnectionQuality,
    FriVersion,
    OverlayType,
    SessionState,
    message_classes,
)
from lbrtrack.fri.stats import Histogram
from lbrtrack.testing.echo import ZeroTorque
from lbrtrack.testing.fuzz import fuzz_decoders

Q = [0.1, -0.2, 0.3, -1.2, 0.5, 0.6, -0.7]


def monitoring() -> MonitoringData:
    return MonitoringData(
        sequence_counter=1,
        session_state=SessionState.COMMANDING_ACTIVE,
        quality=ConnectionQuality.EXCELLENT,
        send_period_ms=1,
        receive_multiplier=1,
        number_of_joints=7,
        drive_state=[2] * 7,
        measured_joint_position=list(Q),
        measured_torque=[1.0] * 7,
        commanded_joint_position=list(Q),
        commanded_torque=[0.0] * 7,
        external_torque=[0.0] * 7,
        ipo_joint_position=list(Q),
        client_command_mode=ClientCommandMode.TORQUE,
        overlay_type=OverlayType.JOINT,
        tracking_performance=1.0,
    )


def per_call_us(fn, n: int = 2000, repeats: int = 7) -> float:
    """Median over ``repeats`` blocks of ``n`` calls, microseconds per call."""
    blocks = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        blocks.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(blocks)


def codec_rows(version: FriVersion) -> list[tuple[str, str, float, float]]:
    classes = message_classes(version)
    data = monitoring()
    menc = MonitoringEncoder(version)
    mon_bytes = menc.encode(data)
    mdec = MonitoringDecoder(version)
    out = MonitoringData()
    cmd = CommandData(1, 1, joint_position=list(Q), joint_torque=[0.5] * 7)
    cenc = CommandEncoder(version)
    cmd_bytes = cenc.encode(cmd)
    cdec = CommandDecoder(version)
    cout = CommandData()
    bare_mon = classes.monitoring()
    body = mon_bytes[4:-4] if version.framed else mon_bytes
    bare_mon.ParseFromString(body)
    bare_cmd = classes.command()
    cbody = cmd_bytes[4:-4] if version.framed else cmd_bytes
    bare_cmd.ParseFromString(cbody)

    def bare_parse_mon() -> None:
        bare_mon.ParseFromString(body)
        bare_mon.IsInitialized()

    def bare_parse_cmd() -> None:
        bare_cmd.ParseFromString(cbody)
        bare_cmd.IsInitialized()

    v = version.value
    return [
        (f"{v} encode monitoring ({len(mon_bytes)} B)", "-", per_call_us(lambda: menc.encode(data)),
         per_call_us(bare_mon.SerializeToString)),
        (f"{v} decode monitoring", "-", per_call_us(lambda: mdec.decode(mon_bytes, out)),
         per_call_us(bare_parse_mon)),
        (f"{v} encode command ({len(cmd_bytes)} B)", "-", per_call_us(lambda: cenc.encode(cmd)),
         per_call_us(bare_cmd.SerializeToString)),
        (f"{v} decode command", "-", per_call_us(lambda: cdec.decode(cmd_bytes, cout)),
         per_call_us(bare_parse_cmd)),
    ]  # fmt: skip


def client_cycle(version: FriVersion, cycles: int) -> tuple[Histogram, Histogram, dict]:
    """Session and echo latency histograms over loopback, alternating in one process."""
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    cfg = ClientConfig(
        robot_host="127.0.0.1",
        robot_port=robot.getsockname()[1],
        port=0,
        bind_host="127.0.0.1",
        version=version,
    )
    session = FriSession(cfg, ControllerClient(ZeroTorque())).open()
    enc = MonitoringEncoder(version)
    data = monitoring()
    try:
        for i in range(cycles):
            data.sequence_counter = i
            robot.sendto(enc.encode(data), session.local_address)
            session.step(1.0)
            robot.recvfrom(2048)
        # echo floor over the same kind of socket pair
        echo = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        echo.bind(("127.0.0.1", 0))
        reply = CommandEncoder(version).encode(CommandData(0, 0))
        floor = Histogram(bin_ns=5_000)
        buf = bytearray(2048)
        for i in range(cycles):
            data.sequence_counter = i
            robot.sendto(enc.encode(data), echo.getsockname())
            _, addr = echo.recvfrom_into(buf)
            t0 = time.perf_counter_ns()
            echo.sendto(reply, addr)
            floor.record(time.perf_counter_ns() - t0)
            robot.recvfrom(2048)
        echo.close()
    finally:
        session.close()
        robot.close()
    return session.stats.latency, floor, session.stats.summary()


def print_table(rows: list[tuple[str, str, object, object]], header: tuple[str, ...]) -> None:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    for r in [header, *rows]:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fuzz", action="store_true", help="fuzz 100 000 datagrams per decoder")
    parser.add_argument("--fuzz-n", type=int, default=100_000)
    parser.add_argument("--cycles", type=int, default=20_000)
    args = parser.parse_args(argv)
    print(f"protobuf backend: {api_implementation.Type()}")
    print()
    rows = []
    for version in (FriVersion.V1_14, FriVersion.V2_7):
        for name, goal, ours, bare in codec_rows(version):
            rows.append((name, goal, f"{ours:.2f}", f"{bare:.2f}", f"{ours / bare:.1f}"))
    print_table(rows, ("codec (per message)", "goal", "us", "bare protobuf us", "ratio"))
    print()
    rows = []
    for version in (FriVersion.V1_14, FriVersion.V2_7):
        lat, floor, summary = client_cycle(version, args.cycles)
        for label, p in (("p50", 50), ("p99", 99), ("p99.9", 99.9)):
            ours = lat.percentile(p) * 1e6
            base = floor.percentile(p) * 1e6
            goal = "< 200" if label == "p99" else "-"
            rows.append(
                (f"{version.value} client response {label}", goal, f"{ours:.0f}", f"{base:.0f}",
                 f"{ours / base:.1f}")
            )  # fmt: skip
        rows.append(
            (f"{version.value} late / rejected / sent", "0", f"{summary['late']} / "
             f"{summary['rejected_total']} / {summary['sent']}", "-", "-")
        )  # fmt: skip
    print_table(
        rows, ("client cycle, loopback, 1 process", "goal us", "us", "echo floor us", "ratio")
    )
    if args.fuzz:
        print()
        rows = []
        ok = True
        for version in FriVersion:
            t0 = time.perf_counter()
            results = fuzz_decoders(version, args.fuzz_n, seed=2026)
            elapsed = time.perf_counter() - t0
            for name, r in results.items():
                ok &= not r.escaped and r.invalid_accepted == 0
                ok &= r.accepted + r.rejected_total == r.datagrams
                top = ", ".join(f"{k} {v}" for k, v in r.rejected.most_common(4))
                rows.append(
                    (f"{version.value} {name}", r.datagrams, r.accepted, r.rejected_total,
                     len(r.escaped), r.invalid_accepted, f"{elapsed:.1f}", top)
                )  # fmt: skip
        print_table(
            rows,
            ("fuzz decoder", "datagrams", "accepted", "rejected", "escaped", "bad accepted",
             "s (both)", "top reasons"),
        )  # fmt: skip
        print(
            "fuzz:", "PASS (no escape, every bad datagram rejected and counted)" if ok else "FAIL"
        )
        return 0 if ok else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
