"""``lbrtrack emulate --lockstep`` as the command line configures it ends within 5 s of its
client's last reply (the default silence limit, 2 s, and one reply timeout, 0.5 s), says so,
and counts only the cycles it ran: not the hours its cycle limit would allow."""

from __future__ import annotations

import socket
import time

from lbrtrack.cli.emulate import build_config
from lbrtrack.cli.main import build_parser
from lbrtrack.emulator import Emulator
from lbrtrack.fri.protocol import CommandData, CommandEncoder, MonitoringDecoder


def test_the_command_lines_lockstep_emulator_ends_soon_after_its_client():
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    client.settimeout(5.0)
    port = client.getsockname()[1]
    argv = ["emulate", "--lockstep", "--max-cycles", "5000", "--port", "0", "--bind",
            "127.0.0.1", "--client", f"127.0.0.1:{port}", "--monitor-only"]  # fmt: skip
    cfg = build_config(build_parser(["emulate"]).parse_args(argv))
    assert cfg.lockstep_silence_s == 2.0 and cfg.lockstep_timeout_s == 0.5
    emu = Emulator(cfg).start()
    dec, enc = MonitoringDecoder(cfg.fri_version), CommandEncoder(cfg.fri_version)
    try:
        for seq in range(300):  # the client answers 300 messages, then is gone
            data, addr = client.recvfrom(2048)
            m = dec.decode(data)
            client.sendto(enc.encode(CommandData(seq, m.sequence_counter)), addr)
        gone = time.monotonic()
        assert emu.wait(30.0)
        took = time.monotonic() - gone
    finally:
        emu.stop()
        client.close()
    # without the limit: 4700 cycles x 0.5 s = 39 minutes; with it about 2.5 s
    assert took < 5.0
    assert emu.end_reason.startswith("client silent for")
    assert 300 <= emu.stats.cycles < 320
