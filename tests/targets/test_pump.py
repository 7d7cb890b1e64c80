"""The real-time pump: UDP source -> conditioner thread -> hand-off read by a fast loop."""

import math
import threading
import time

import pytest

from lbrtrack.targets.conditioning import ConditioningConfig, TargetConditioner, TargetPump
from lbrtrack.targets.mapping import A1PointingMapping
from lbrtrack.targets.sources.udp_source import UdpTargetSender, UdpTargetSource


def test_pump_tracks_a_udp_hand_then_holds_when_it_stops():
    source = UdpTargetSource(0, "127.0.0.1")
    sender = UdpTargetSender("127.0.0.1", source.address[1])
    cond = TargetConditioner(A1PointingMapping(tip_radius=0.8), ConditioningConfig(), theta0=0.3)
    pump = TargetPump(source, cond).start()
    rate = 0.2  # rad/s
    duration = 1.2

    def hand():
        t0 = time.time()
        while (t := time.time() - t0) < duration:
            a = 0.3 + rate * t
            # captured 5 ms before sending, in the sender's wall clock
            sender.send(t0 + t - 0.005, 0.9 * math.cos(a), 0.9 * math.sin(a), 0.3, t_send=t0 + t)
            time.sleep(1 / 120)

    thread = threading.Thread(target=hand)
    start = time.monotonic()
    thread.start()
    try:
        statuses = set()
        while thread.is_alive():
            statuses.add(cond.output.read(time.monotonic())[4])
            time.sleep(0.001)
        thread.join()
        end = time.monotonic()
        theta = cond.output.read(end)[0]
        expected = 0.3 + rate * (end - start)
        assert theta == pytest.approx(expected, abs=0.02)
        assert "ok" in statuses
        latency = cond.stats()["latency"]
        assert 0.005 <= latency["median"] < 0.03
        time.sleep(0.4)
        theta_held, omega_held, alpha_held, _, status = cond.output.read(time.monotonic())
        assert status.startswith("stale: no sample for")
        assert omega_held == 0.0 and alpha_held == 0.0
        assert abs(theta_held - theta) < 0.05  # braked from 0.2 rad/s, no runaway
        assert pump.error is None
    finally:
        pump.stop()
        sender.close()
