"""Two-process real-time run: the emulator at 1 kHz against a client in another process.

Goal: at 1 kHz for 10 minutes, at most 0.01 % of cycles answered late (later than the
send period) and p99 response time under 0.2 ms, measured by the emulator. The floor is the
minimal echo client (``python -m lbrtrack.testing.echo``: receive, reply at once with a fixed,
consistent zero-torque command carrying the right counters), measured in the same run; the
project's client is ``--session`` (the full :class:`lbrtrack.fri.client.FriSession` with a
zero-torque controller).

    python benchmarks/bench_emulator.py [--duration 600] [--period-ms 1] [--version 1.15]

Prints a table (medians are not meaningful for one long run; the figures are the run's own
quantiles) and the response-time distribution of each client.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time

from lbrtrack.emulator import ArmConfig, Emulator, EmulatorConfig, default_joint_configs
from lbrtrack.fri.rt import RealtimeOptions

EDGES_S = (0.0, 50e-6, 100e-6, 200e-6, 500e-6, 1e-3, 2e-3, 5e-3)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_one(
    kind: str, duration_s: float, period_ms: int, version: str, ideal: bool, spin_s: float
) -> dict[str, object]:
    """One emulator run (this process) against one client process; the emulator's figures."""
    client_port, robot_port = _free_port(), _free_port()
    child = subprocess.Popen(
        [sys.executable, "-m", "lbrtrack.testing.echo", f"--{kind}", "--robot",
         f"127.0.0.1:{robot_port}", "--port", str(client_port), "--bind", "127.0.0.1",
         "--version", version, "--duration", str(duration_s + 3.0)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(1.0)  # let the client bind
    cfg = EmulatorConfig(
        port=robot_port,
        bind_host="127.0.0.1",
        client_port=client_port,
        fri_version=version,
        send_period_ms=period_ms,
        duration_s=duration_s,
        arm=ArmConfig(joints=default_joint_configs(ideal=ideal)),
        realtime=RealtimeOptions(hold_gc=True),
        rearm=True,
        spin_s=spin_s,  # after a safety stop the robot program queues the motion again
    )
    emu = Emulator(cfg)
    emu.run()
    out, err = child.communicate(timeout=duration_s + 30.0)
    st = emu.stats
    period = cfg.period_s
    hist = st.response
    late = hist.count_above(period) + st.lost_cycles
    return {
        "client": kind,
        "cycles": st.cycles,
        "answered": hist.count,
        "late_or_missing": late,
        "late_fraction": late / st.cycles if st.cycles else 0.0,
        "p50_s": hist.quantile(0.5),
        "p99_s": hist.quantile(0.99),
        "p999_s": hist.quantile(0.999),
        "max_s": hist.max_s,
        "distribution": hist.distribution(EDGES_S),
        "states": {k: v for k, v in st.as_dict()["state_cycles"].items() if v},
        "rejected": st.rejected,
        "safety_stops": st.safety_stops,
        "overruns": emu.clock.overruns,
        "client_report": json.loads(out) if out.strip().startswith("{") else err[-500:],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="s per client (600)")
    parser.add_argument("--period-ms", type=int, default=1)
    parser.add_argument("--version", default="1.15")
    parser.add_argument("--clients", default="echo,session")
    parser.add_argument("--ideal", action="store_true", help="joints without non-idealities")
    parser.add_argument(
        "--spin-us", type=float, default=0.0, help="emulator busy-waits this long before deadlines"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [
        run_one(k, args.duration, args.period_ms, args.version, args.ideal, args.spin_us * 1e-6)
        for k in args.clients.split(",")
    ]
    if args.json:
        print(json.dumps(rows, indent=2, default=str))
        return 0
    floor = next((r for r in rows if r["client"] == "echo"), None)
    print(
        f"Two processes, {args.period_ms} ms send period, FRI {args.version}, "
        f"{args.duration:g} s per client (goal: 600 s), emulator spin {args.spin_us:g} us,"
        f" {'ideal' if args.ideal else 'non-ideal'} joints"
    )
    print("goal: late <= 0.01 %, p99 < 200 us")
    print(
        f"{'client':8} {'cycles':>8} {'late/miss':>9} {'late %':>8} {'p50 us':>7} {'p99 us':>7}"
        f" {'p99.9 us':>8} {'max us':>8} {'p99/floor':>9}"
    )
    for r in rows:
        ratio = r["p99_s"] / floor["p99_s"] if floor and floor["p99_s"] else float("nan")
        ok = r["late_fraction"] <= 1e-4 and r["p99_s"] < 200e-6
        print(
            f"{r['client']:8} {r['cycles']:8d} {r['late_or_missing']:9d} "
            f"{r['late_fraction'] * 100:8.4f} {r['p50_s'] * 1e6:7.0f} {r['p99_s'] * 1e6:7.0f} "
            f"{r['p999_s'] * 1e6:8.0f} {r['max_s'] * 1e6:8.0f} {ratio:9.2f}  "
            f"{'meets' if ok else 'MISSES'} goal"
        )
    for r in rows:
        print(f"{r['client']}: states {r['states']}, rejected {r['rejected']}, safety stops "
              f"{r['safety_stops']}, emulator overruns {r['overruns']}")  # fmt: skip
        for lo, hi, n in r["distribution"]:
            hi_text = "inf" if hi == float("inf") else f"{hi * 1e6:.0f}"
            print(f"  {lo * 1e6:5.0f} .. {hi_text:>5} us: {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
