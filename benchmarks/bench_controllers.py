"""Per-cycle cost of each controller's step (goal: <= 5 us median over 100 000 steps, CPython).

Each step is timed individually with ``time.perf_counter_ns`` around the call; the table gives the
median against the goal and against the median of an empty Python function call with the same
arguments measured in the same run (the timer's floor is included in both).
"""

from __future__ import annotations

import math
import statistics
import time

from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import CONTROLLER_NAMES, make_controller
from lbrtrack.core.reference import Reference
from lbrtrack.model import PAPER_A1
from lbrtrack.model.ripple import RippleModel
from lbrtrack.trajectories import AccelSquareWave

STEPS = 100_000
GOAL_US = 5.0


def _empty(state, t, theta_m, tau_J, ref):
    return 0.0


def _time(fn, state, refs, thetas, taus) -> float:
    clock = time.perf_counter_ns
    samples = [0] * STEPS
    for k in range(STEPS):
        ref = refs[k & 1023]
        t0 = clock()
        fn(state, k * 1e-3, thetas[k & 1023], taus[k & 1023], ref)
        samples[k] = clock() - t0
    return statistics.median(samples) / 1000.0


def main() -> None:
    traj = AccelSquareWave(1.0, 0.5, rise_time=0.02)
    refs = [traj.sample(k * 2e-3, Reference()) for k in range(1024)]
    thetas = [r.pos + 1e-4 * math.sin(k) for k, r in enumerate(refs)]
    taus = [5.0 * math.cos(k) for k in range(1024)]
    baseline = _time(_empty, None, refs, thetas, taus)
    head = ("step", "median [us]", "goal [us]", "vs goal", "vs empty call")
    print(f"{head[0]:22s} {head[1]:>12s} {head[2]:>10s} {head[3]:>8s} {head[4]:>14s}")
    ratio = baseline / GOAL_US
    print(f"{'empty function call':22s} {baseline:12.3f} {GOAL_US:10.1f} {ratio:8.2f} {1.0:14.2f}")
    for name in CONTROLLER_NAMES:
        delay = 1 if name == "model-based" else 0
        ctrl = make_controller(name, PAPER_A1, ControllerSettings(measurement_delay=delay))
        state = ctrl.new_state()
        med = _time(ctrl.step, state, refs, thetas, taus)
        label = f"{name}" + (" (delay 1)" if delay else "")
        print(
            f"{label:22s} {med:12.3f} {GOAL_US:10.1f} {med / GOAL_US:8.2f} {med / baseline:14.2f}"
        )
    ripple = RippleModel(
        period=2.0 * math.pi / 320.0,
        harmonics=(1, 2, 3),
        amplitude=(1.8, 0.1, 0.05),
        phase=(0.0, 0.5, 1.0),
    )
    for name, mode in (("pd", "feedforward"), ("fsf", "feedforward"), ("fsf", "spatial")):
        ctrl = make_controller(
            name, PAPER_A1, ControllerSettings(ripple=ripple, ripple_compensation=mode)
        )
        state = ctrl.new_state()
        med = _time(ctrl.step, state, refs, thetas, taus)
        label = f"{name} {mode} (3 h)"
        print(
            f"{label:22s} {med:12.3f} {GOAL_US:10.1f} {med / GOAL_US:8.2f} {med / baseline:14.2f}"
        )
    for name, ff in (("pd", "model"), ("fsf", "model-following")):
        ctrl = make_controller(
            name, PAPER_A1, ControllerSettings(feedforward=ff, measurement_delay=1)
        )
        state = ctrl.new_state()
        med = _time(ctrl.step, state, refs, thetas, taus)
        label = f"{name} {ff}"
        print(
            f"{label:22s} {med:12.3f} {GOAL_US:10.1f} {med / GOAL_US:8.2f} {med / baseline:14.2f}"
        )
    ref = Reference()
    clock = time.perf_counter_ns
    samples = [0] * STEPS
    for k in range(STEPS):
        t0 = clock()
        traj.sample(k * 1e-3, ref)
        samples[k] = clock() - t0
    med = statistics.median(samples) / 1000.0
    print(f"{'accel-square sample':22s} {med:12.3f} {'-':>10s} {'-':>8s} {med / baseline:14.2f}")


if __name__ == "__main__":
    main()
