"""Target conditioning: loop-side read cost, conditioner cost, prediction.

1. ``LatestTarget.read`` / ``.sample`` as the 1 kHz loop calls them (goal: <= 2 us median,
   CPython), against an empty call returning the same 5-tuple, measured in the same run.
2. ``TargetConditioner.add_sample`` + ``tick`` per tracker frame (outside the loop; goal:
   <= 100 us, i.e. < 3 % of a core at 240 Hz frames and 250 Hz ticks).
3. Tip error (m, tip radius 0.8 m) of the conditioned target against the voluntary hand
   motion (synthetic hand, seed 0, 20 s, 120 Hz, 0.1 mm noise, 0.3 mm tremor) at several
   tracker latencies, with latency compensation by prediction against without it.
4. The conditioned hand (12 ms latency of which 4 ms is unobservable network transit) driving
   the controllers on the simulated joint (``lbrtrack.experiments.run_tracking``): tip error
   against the conditioned target (the goal for the best controller: max < 10 mm,
   RMS < 3 mm) and against the hand itself.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from lbrtrack.core.reference import Reference
from lbrtrack.targets.conditioning import ConditioningConfig, TargetConditioner
from lbrtrack.targets.handoff import LatestTarget
from lbrtrack.targets.mapping import A1PointingMapping
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

N = 100_000
RADIUS = 0.8


def _median_ns(fn, arg2=None) -> float:
    clock = time.perf_counter_ns
    samples = [0] * N
    if arg2 is None:
        for k in range(N):
            t = 10.0 + k * 1e-6
            t0 = clock()
            fn(t)
            samples[k] = clock() - t0
    else:
        for k in range(N):
            t = 10.0 + k * 1e-6
            t0 = clock()
            fn(t, arg2)
            samples[k] = clock() - t0
    return statistics.median(samples)


def read_cost() -> None:
    lt = LatestTarget()
    lt.publish((10.0, 0.3, 0.5, -2.0, 40.0, "ok"))
    ref = Reference()

    def empty(t):
        return (t, 0.0, 0.0, 0.0, "ok")

    base = _median_ns(empty)
    rows = [("read(t)", _median_ns(lt.read)), ("sample(t, ref)", _median_ns(lt.sample, ref))]
    print("| loop-side call | median us | goal us | x empty call |")
    print("|---|---|---|---|")
    for name, ns in rows:
        print(f"| {name} | {ns / 1000:.2f} | 2.0 | {ns / base:.1f} |")
    print(f"| (empty call returning the tuple) | {base / 1000:.2f} | | 1.0 |")


def conditioner_cost() -> None:
    hand = SyntheticHand(SyntheticHandConfig(seed=0, duration=20.0))
    src = PathSource(hand, rate_hz=240.0, latency=0.01, processing=0.01).start(0.0)
    cond = TargetConditioner(A1PointingMapping(tip_radius=RADIUS), ConditioningConfig())
    samples = src.pending(25.0)
    clock = time.perf_counter_ns
    per = []
    for s in samples:
        t0 = clock()
        cond.add_sample(s)
        cond.tick(s.t_receive)
        per.append(clock() - t0)
    med = statistics.median(per) / 1000
    print()
    print("| conditioner, per frame | median us | goal us | CPU share at 240 Hz |")
    print("|---|---|---|---|")
    print(f"| add_sample + tick | {med:.1f} | 100 | {med * 240 * 2 / 1e4:.2f} % |")


def prediction() -> None:
    hand = SyntheticHand(SyntheticHandConfig(seed=0, duration=20.0))
    tt = np.arange(0.0, 20.0, 0.004)
    truth = hand.cylindrical(tt)[:, 0]
    keep = tt > 2.0
    print()
    print("| latency ms | predicted RMS mm | max mm | unpredicted RMS mm | max mm | RMS ratio |")
    print("|---|---|---|---|---|---|")
    for latency in (0.010, 0.020, 0.040):
        res = []
        for predict in (True, False):
            src = PathSource(
                hand, rate_hz=120.0, latency=latency, processing=latency, noise=1e-4, seed=1
            ).start(0.0)
            cond = TargetConditioner(
                A1PointingMapping(tip_radius=RADIUS), ConditioningConfig(predict=predict)
            )
            out = np.empty(tt.size)
            for i, t in enumerate(tt.tolist()):
                for s in src.pending(t):
                    cond.add_sample(s)
                out[i] = cond.tick(t)[1]
            e = RADIUS * (out - truth)[keep]
            res.append((1e3 * np.sqrt(np.mean(e**2)), 1e3 * np.max(np.abs(e))))
        (rp, mp), (ru, mu) = res
        print(
            f"| {latency * 1e3:.0f} | {rp:.2f} | {mp:.2f} | {ru:.2f} | {mu:.2f} | {ru / rp:.1f} |"
        )


def tracking() -> None:
    from lbrtrack.experiments.runner import run_tracking
    from lbrtrack.simulation import JointSimConfig
    from lbrtrack.targets.lockstep import condition_lockstep

    duration = 12.0
    hand = SyntheticHand(SyntheticHandConfig(seed=0, duration=duration))
    src = PathSource(hand, latency=0.012, processing=0.008, noise=1e-4, seed=1).start(0.0)
    theta0 = float(hand.cylindrical(np.array([0.0]))[0, 0])
    cond = TargetConditioner(
        A1PointingMapping(tip_radius=RADIUS), ConditioningConfig(), theta0=theta0
    )
    run = condition_lockstep(src.pending, cond, duration + 0.6)
    result = run_tracking(["pd", "fsf", "position-mode"], run.as_trajectory(), JointSimConfig())
    print()
    print("| controller | vs target RMS mm | max mm | goal (best) | vs hand RMS mm | max mm |")
    print("|---|---|---|---|---|---|")
    for r in result.runs:
        keep = r.t > 1.0
        e_t = RADIUS * (r.theta_l_des - r.theta_l_true)[keep]
        e_h = RADIUS * (hand.cylindrical(r.t)[:, 0] - r.theta_l_true)[keep]
        print(
            f"| {r.name} | {1e3 * np.sqrt(np.mean(e_t**2)):.2f} | {1e3 * np.max(np.abs(e_t)):.2f}"
            f" | 3 / 10 | {1e3 * np.sqrt(np.mean(e_h**2)):.2f} | {1e3 * np.max(np.abs(e_h)):.2f} |"
        )


def main() -> None:
    read_cost()
    conditioner_cost()
    prediction()
    tracking()


if __name__ == "__main__":
    main()
