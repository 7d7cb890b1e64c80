"""Identification through friction and ripple: model choice, accuracy and speed of the refinement.

The bench joints of :mod:`lbrtrack.testing.greybox_bench` (the paper's A1 with the emulator's
defaults, a heavier joint with strong friction, a lighter one with weak friction, a joint
whose friction has no Stribeck term on either side: link Coulomb 3 N m on a viscous 14 N m
s/rad link, and one whose ripple period is 0.126 rad of motor travel, 6.4x A1's) are simulated
for 40 s at 1 kHz (periodic chirp, weak position loop, the simulator's sensor noise, delay and
quantisation) and identified with :func:`lbrtrack.identification.pipeline.identify_logs`.

Goals: each side's chosen friction model is the true one; Jc, Jl, K within 3 %, bc within
10 %, the link's viscous bl within 25 %, Coulomb levels within 20 % (an absolute 0.1 N m
where the truth is zero), ripple amplitude within 10 % and period within 2 %; a 40 s log
identified in under 30 s. Baseline, measured in the same run on the same logs: the refinement
before model selection (``benchmarks/baseline_greybox.py``: Coulomb + Stribeck with fixed
velocities on both sides, the ripple period from a regression scan refined over +-4 %), started
from the same frequency-domain fit; ``ratio`` is the error against the baseline's.

Run: ``python benchmarks/bench_greybox.py [--repeats 5] [--joints 0 3 4]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
import warnings
from pathlib import Path

from lbrtrack.identification.pipeline import IdentificationOptions, identify_logs
from lbrtrack.identification.spectra import LowCoherenceWarning
from lbrtrack.testing.greybox_bench import BENCH_JOINTS, bench_log

sys.path.insert(0, str(Path(__file__).resolve().parent))
import baseline_greybox  # the bench's frozen baseline, beside this file

GOALS = {"Jc": 3.0, "Jl": 3.0, "K": 3.0, "bc": 10.0, "bl": 25.0}
RIPPLE_GOALS = {"ripple_amplitude": 10.0, "ripple_period": 2.0}
BASELINE_MODEL = "viscous+coulomb+stribeck (vs fixed)"


def _err(value: float, truth: float) -> float:
    return 100.0 * abs(value / truth - 1.0)


def _coulomb(value: float, truth: float) -> tuple[float, str, float]:
    """(error, unit, goal): percent of the truth, or N m where the truth is zero."""
    if truth > 0.0:
        return _err(value, truth), "%", 20.0
    return abs(value - truth), "N m", 0.1


def fmt(v: object) -> str:
    return f"{v:.3g}" if isinstance(v, float) and math.isfinite(v) else str(v)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="chirp periods of 8 s (5: 40 s)")
    parser.add_argument(
        "--joints", type=int, nargs="+", default=list(range(len(BENCH_JOINTS))), help="indices"
    )
    args = parser.parse_args()
    rows = []
    times, base_times = [], []
    met = total = 0
    for index in args.joints:
        joint = BENCH_JOINTS[index]
        log = bench_log(joint, repeats=args.repeats)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LowCoherenceWarning)
            t0 = time.perf_counter()
            linear = identify_logs(log, options=IdentificationOptions(greybox=False))
            base = baseline_greybox.fit_greybox(log, linear.fit.params, linear.fit.delay)
            t1 = time.perf_counter()
            result = identify_logs(log)
            t2 = time.perf_counter()
        base_times.append(t1 - t0)
        times.append(t2 - t1)
        truth = joint.truth()
        gb = result.greybox
        e, b = gb.estimates, base.estimates
        for side, true_model, chosen in zip(
            ("motor", "link"), joint.models(), (gb.motor_model, gb.link_model), strict=True
        ):
            ok = chosen is true_model
            met, total = met + ok, total + 1
            rows.append(
                (
                    joint.name,
                    f"{side} friction model",
                    true_model.value,
                    chosen.value + ("" if ok else "  MISSED"),
                    BASELINE_MODEL,
                    "",
                )
            )
        for key, goal in GOALS.items():
            got, ref = _err(e[key].value, truth[key]), _err(b[key].value, truth[key])
            met, total = met + (got <= goal), total + 1
            rows.append((joint.name, f"{key} error %", f"<= {goal:g}", got, ref, got / ref))
        for key in ("motor_coulomb", "link_coulomb"):
            got, unit, goal = _coulomb(e[key].value, truth[key])
            ref, _, _ = _coulomb(b[key].value, truth[key])
            met, total = met + (got <= goal), total + 1
            rows.append((joint.name, f"{key} error {unit}", f"<= {goal:g}", got, ref, got / ref))
        for key, goal in RIPPLE_GOALS.items():
            got, ref = _err(e[key].value, truth[key]), _err(b[key].value, truth[key])
            met, total = met + (got <= goal), total + 1
            rows.append((joint.name, f"{key} error %", f"<= {goal:g}", got, ref, got / ref))
        if gb.selection is not None and gb.selection.runner_up is not None:
            r = gb.selection.runner_up
            rows.append(
                (
                    joint.name,
                    "runner-up (BIC margin)",
                    "-",
                    f"{r.motor.value}/{r.link.value} {r.bic - gb.selection.chosen.bic:+.0f}"
                    + ("" if r.supported else " (unsupported)"),
                    "",
                    "",
                )
            )
    print(f"{'joint':42} {'figure':24} {'goal':>24} {'measured':>28} {'baseline':>10} {'ratio':>7}")
    for name, figure, goal, got, ref, ratio in rows:
        print(f"{name:42} {figure:24} {goal:>24} {fmt(got):>28} {fmt(ref):>10} {fmt(ratio):>7}")
    median = statistics.median(times)
    base = statistics.median(base_times)
    print(f"\ngoals met: {met}/{total}")
    print(
        f"identify a {args.repeats * 8} s log: median {median:.1f} s (worst {max(times):.1f} s),"
        f" goal < 30 s; baseline (linear fit + old refinement) {base:.1f} s"
        f" (ratio {median / base:.2f})"
    )


if __name__ == "__main__":
    main()
