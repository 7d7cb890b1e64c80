"""Speed of the joint simulator against its goals, CPython, this machine.

Figures (median of REPEATS runs of SECONDS simulated seconds each, 1 kHz steps):

- one joint, every non-ideality on, sub-stepped at the default 2 kHz and at 4 kHz: real-time
  factor (goal >= 300x);
- the seven-joint arm, same: real-time factor (goal >= 30x);
- one joint, non-idealities off: time per sample against ``scipy.signal.lsim`` on the same
  linear model (Table I plant, state space) and input, measured in the same run (goal >= 1x);
- one joint in position mode, for reference (no goal).

Times are this process's CPU time (``time.process_time``), so that the other work sharing the
two cores does not inflate them; under full contention wall time is correspondingly longer.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
import scipy.signal as ss

from lbrtrack.model import PAPER_A1, plant_state_space
from lbrtrack.simulation import (
    ArmSimulator,
    JointSimConfig,
    JointSimulator,
    NonIdealities,
    default_arm_configs,
)

SECONDS = 5.0
REPEATS = 5
DT = 1e-3


def _median(fn) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(REPEATS):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def main() -> None:
    n = round(SECONDS / DT)
    u = [8.0 * math.sin(2 * math.pi * 0.7 * k * DT) + 2.0 for k in range(n)]

    # simulators are built (expm, compilation) outside the timed runs and reset inside them
    def joint_run(cfg: JointSimConfig):  # type: ignore[no-untyped-def]
        sim = JointSimulator(cfg)

        def run() -> None:
            sim.reset()
            step = sim.step
            for v in u:
                step(v)

        return run

    arm = ArmSimulator(default_arm_configs())
    cmds = [[v * (1.0 - 0.1 * i) for i in range(7)] for v in u]

    def arm_run() -> None:
        arm.reset()
        step = arm.step
        for c in cmds:
            step(c)

    pos_sim = JointSimulator(JointSimConfig())
    pos_cmd = [0.3 * math.sin(2 * math.pi * 0.5 * k * DT) for k in range(n)]

    def position_run() -> None:
        pos_sim.reset()
        step = pos_sim.step_position
        for c in pos_cmd:
            step(c)

    sys_ss = plant_state_space(PAPER_A1)
    C = sys_ss.C[[0, 2], :]
    D = sys_ss.D[[0, 2], :]
    t = np.arange(n) * DT
    ua = np.asarray(u)

    def lsim_run() -> None:
        ss.lsim((sys_ss.A, sys_ss.B, C, D), ua, t)

    full = _median(joint_run(JointSimConfig()))
    full4 = _median(joint_run(JointSimConfig(substep_rate=4000.0)))
    off = _median(joint_run(JointSimConfig(nonideal=NonIdealities.off())))
    arm = _median(arm_run)
    lsim = _median(lsim_run)
    pos = _median(position_run)

    rows = [
        ("one joint, all non-idealities, 2 kHz", SECONDS / full, 300.0, "x real time"),
        ("one joint, all non-idealities, 4 kHz", SECONDS / full4, 300.0, "x real time"),
        ("7-joint arm, all non-idealities, 2 kHz", SECONDS / arm, 30.0, "x real time"),
        ("one joint, non-idealities off vs lsim", lsim / off, 1.0, "x lsim speed"),
        ("one joint, position mode (no goal)", SECONDS / pos, float("nan"), "x real time"),
    ]
    print(f"simulated {SECONDS:g} s at 1 kHz, median of {REPEATS} runs")
    print(f"{'figure':42s} {'measured':>10s} {'goal':>8s} {'ratio':>7s}  unit")
    for name, value, goal, unit in rows:
        ratio = value / goal if goal == goal else float("nan")
        print(f"{name:42s} {value:10.1f} {goal:8.1f} {ratio:7.2f}  {unit}")
    print(
        f"per sample: full {full / n * 1e6:.2f} us, off {off / n * 1e6:.2f} us, "
        f"lsim {lsim / n * 1e6:.2f} us, arm {arm / n * 1e6:.2f} us, position {pos / n * 1e6:.2f} us"
    )


if __name__ == "__main__":
    main()
