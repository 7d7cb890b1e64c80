"""Identification accuracy and speed against the identification goals (medians and worst cases).

Joints 10-30 % away from the paper's A1 (random signs, fixed seed) are simulated with
``lbrtrack.simulation`` for 40 s at 1 kHz (the default periodic chirp, weak position loop):

- sensors only (quantised encoder, torque noise and offset, one sample of delay):
  Jc, Jl, K within 2 %, bc within 5 %, bl within 15 %; Jl* within 5 % from a clamped log;
- the paper's non-idealities (ripple, motor stiction/deadzone, link Coulomb friction, slew
  filter, sensors): Jc, Jl, K within 10 %.

Baseline for accuracy: the error of the starting point (the paper preset) on the same joints.
Speed: a 40 s CSV log read, estimated and fitted in under 3 s; baseline: reading the CSV alone.

Run: ``python benchmarks/bench_identification.py [--joints N]``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from lbrtrack.identification.excitation import (
    ChirpSpec,
    SimulatorConnection,
    WeakPositionLoop,
    run_experiment,
)
from lbrtrack.identification.fit import fit_fixed, fit_free
from lbrtrack.identification.spectra import estimate_responses
from lbrtrack.model import PAPER_A1, JointParams
from lbrtrack.recording import make_log, read_log, write_log
from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities

BAND = (0.5, 50.0)
NAMES = ("Jc", "bc", "Jl", "bl", "K")


def random_joint(rng: np.random.Generator, k: int) -> JointParams:
    factors = {
        n: 1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.10, 0.30)
        for n in (*NAMES, "Jl_fixed", "Ke")
    }
    return replace(PAPER_A1.scaled(**factors), name=f"joint{k}")


def record(params: JointParams, nonideal: NonIdealities, env: str, seed: int):
    cfg = JointSimConfig(params=params, nonideal=nonideal, environment=env)
    sim = JointSimulator(cfg, seed=seed)
    sim.reset()
    chirp = ChirpSpec(repeats=5)
    loop = WeakPositionLoop() if env == "free" else None
    res = run_experiment(SimulatorConnection(sim), chirp.signal(cfg.dt), loop=loop)
    meta = {"environment": env, "excitation_period": f"{chirp.duration:g}"}
    return make_log(res.columns, metadata=meta, source=f"{params.name}-{env}.csv"), res.completed


def rel(a: float, b: float) -> float:
    return abs(a / b - 1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--joints", type=int, default=6)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(2026)
    joints = [random_joint(rng, k) for k in range(args.joints)]
    sensors = NonIdealities.paper().only("sensors")
    errors: dict[str, list[float]] = {n: [] for n in (*NAMES, "Jl_fixed")}
    start_err: dict[str, list[float]] = {n: [] for n in (*NAMES, "Jl_fixed")}
    paper_err: dict[str, list[float]] = {n: [] for n in ("Jc", "Jl", "K")}
    times = {"read": [], "estimate": [], "fit": [], "total": []}
    covered = {"sensors": [], "paper": []}
    incomplete = 0
    with tempfile.TemporaryDirectory() as tmp:
        for k, true in enumerate(joints):
            log, ok = record(true, sensors, "free", seed=k)
            incomplete += not ok
            path = Path(tmp) / "free.csv"
            write_log(path, log)
            t0 = time.perf_counter()
            log = read_log(path)
            t1 = time.perf_counter()
            free = estimate_responses(log, BAND)
            t2 = time.perf_counter()
            fit = fit_free(free)
            t3 = time.perf_counter()
            for key, value in zip(
                ("read", "estimate", "fit", "total"),
                (t1 - t0, t2 - t1, t3 - t2, t3 - t0),
                strict=True,
            ):
                times[key].append(value)
            fixed_log, ok = record(true, sensors, "fixed", seed=k)
            incomplete += not ok
            clamped = fit_fixed(estimate_responses(fixed_log, BAND), fit.params, ke=true.Ke)
            for n in NAMES:
                errors[n].append(rel(getattr(fit.params, n), getattr(true, n)))
                est = fit.estimates[n]
                covered["sensors"].append(est.low <= getattr(true, n) <= est.high)
                start_err[n].append(rel(getattr(PAPER_A1, n), getattr(true, n)))
            errors["Jl_fixed"].append(rel(clamped.params.Jl_fixed, true.Jl_fixed))
            start_err["Jl_fixed"].append(rel(PAPER_A1.Jl_fixed, true.Jl_fixed))
            noisy, ok = record(true, NonIdealities.paper(), "free", seed=k)
            incomplete += not ok
            rough = fit_free(estimate_responses(noisy, BAND, min_coherence=0.5))
            for n in paper_err:
                paper_err[n].append(rel(getattr(rough.params, n), getattr(true, n)))
                est = rough.estimates[n]
                covered["paper"].append(est.low <= getattr(true, n) <= est.high)
    goals = {"Jc": 0.02, "bc": 0.05, "Jl": 0.02, "bl": 0.15, "K": 0.02, "Jl_fixed": 0.05}
    print(f"Identification, {args.joints} joints 10-30 % off the paper, 40 s logs at 1 kHz")
    print(f"{'figure':34} {'median':>8} {'worst':>8} {'goal':>8} {'start':>8} {'ratio':>7}")

    def row(label, values, goal, baseline):
        med, worst = statistics.median(values), max(values)
        base = statistics.median(baseline)
        status = "ok" if worst < goal else "MISS"
        print(
            f"{label:34} {100 * med:7.2f}% {100 * worst:7.2f}% {100 * goal:7.1f}%"
            f" {100 * base:7.1f}% {med / base:7.3f}  {status}"
        )

    for n, goal in goals.items():
        row(f"{n} error, sensors only", errors[n], goal, start_err[n])
    for n in paper_err:
        row(f"{n} error, ripple + friction", paper_err[n], 0.10, start_err[n])
    print("(start = error of the paper preset the fit starts from; ratio = median / start)")
    for case, hits in covered.items():
        print(
            f"95 % intervals containing the truth, {case}: {sum(hits)}/{len(hits)}"
            f" ({100 * sum(hits) / len(hits):.0f} %)"
        )
    print()
    print(f"{'time (40 s log)':34} {'median':>8} {'worst':>8} {'goal':>8} {'read':>8} {'ratio':>7}")
    base = statistics.median(times["read"])
    for key in ("estimate", "fit", "total"):
        med, worst = statistics.median(times[key]), max(times[key])
        goal = f"{3.0:7.2f}s" if key == "total" else " " * 8
        status = ("ok" if worst < 3.0 else "MISS") if key == "total" else ""
        print(f"{key:34} {med:7.3f}s {worst:7.3f}s {goal} {base:7.3f}s {med / base:7.2f}  {status}")
    print("(read = reading the CSV log alone, the baseline; ratio = median / read)")
    if incomplete:
        print(f"warning: {incomplete} experiment(s) stopped by a safety bound")


if __name__ == "__main__":
    main()
