"""Injection probes on both client paths, in lockstep (lbrtrack.testing.injection).

    python benchmarks/bench_injection.py            # the probes and 16 800 fuzzed datagrams
    python benchmarks/bench_injection.py --runs 2   # fewer fuzz runs (2 800 datagrams each)

The emulated arm (A1 the paper's joint, every non-ideality) follows the 0.2 rad / 0.25 Hz
sinusoid with FSF for 3 s; the Python client and the native core see the same datagrams (the
replies must agree byte for byte). The baseline is the unforged run measured in the same
invocation. Goals: the torque applied on any joint at most 10 % of its guard limit above the
unforged peak (the ratio column: rise over that allowance, goal <= 1), the run either within
5 mrad of the unforged error or ended with the reason.
"""

from __future__ import annotations

import argparse
import time

from lbrtrack.fri.guard import GuardLimits
from lbrtrack.testing.injection import Injection, ProbeResult, run_probe


def _row(name: str, r: ProbeResult, base: ProbeResult) -> str:
    lim = GuardLimits().max_torque
    rise = max(a - b for a, b in zip(r.peak_torque, base.peak_torque, strict=True))
    ratio = max(
        (a - b) / (0.1 * m) for a, b, m in zip(r.peak_torque, base.peak_torque, lim, strict=True)
    )
    ended = "continued" if r.ended is None else "ended: " + r.ended
    return (
        f"| {name} | {r.injected} | {r.peak_torque[0]:.2f} | {rise:+.2f} | {ratio:.2f} "
        f"| {r.max_error * 1e3:.2f} | {(r.max_error - base.max_error) * 1e3:+.2f} "
        f"| {r.mismatches} | {ended} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=6, help="fuzz runs (2 800 datagrams each)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    base = run_probe(None)
    print(
        "| probe | injected | A1 peak N m | rise N m (any joint) | rise / 10 % limit (goal <= 1)"
        " | max error mrad | vs unforged mrad (goal <= 5) | reply mismatches | outcome |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    print(_row("unforged (baseline)", base, base))
    probes = [
        ("position +0.3 rad, counter +4", Injection("position", 0.3)),
        *[
            (f"commandedTorque {v:g} N m, counter +4", Injection("commanded", v))
            for v in (150, 300, 999)
        ],
        ("A1 off 0.3 rad x 5", Injection("offset", 0.3, repeat=5)),
        ("A1 off 0.3 rad x 20", Injection("offset", 0.3, repeat=20)),
    ]
    for name, inj in probes:
        print(_row(name, run_probe(inj), base))
    # the forged commandedTorque at later phases of the sinusoid (A1 moving at 0.22-0.31
    # rad/s), against an unforged 4 s run: the re-anchor after the counter jump
    base4 = run_probe(None, duration_s=4.0)
    print(_row("unforged, 4 s (baseline of the rows below)", base4, base4))
    for at in (2.0, 2.5, 3.5, 3.9):
        r = run_probe(Injection("commanded", 150.0, at_s=at), duration_s=4.0)
        print(_row(f"commandedTorque 150 N m, counter +4, at {at:g} s", r, base4))
    total = 0
    for seed in range(1, args.runs + 1):
        r = run_probe(Injection("fuzz", at_s=0.2, rate=1.0, seed=seed))
        total += r.injected
        print(_row(f"fuzz seed {seed}", r, base))
    print(f"\n{total} fuzzed datagrams in {args.runs} runs; {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
