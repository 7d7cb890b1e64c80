"""Shared lockstep harness: a source and a conditioner driven by a simulated clock."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lbrtrack.targets.conditioning import TargetConditioner
from lbrtrack.targets.sample import TargetSample


def run_lockstep(
    samples_by: Callable[[float], list[TargetSample]],
    cond: TargetConditioner,
    t_end: float,
    source_status: Callable[[float], str] = lambda t: "ok",
    loop_period: float = 0.001,
) -> dict[str, np.ndarray]:
    """Tick the conditioner every ``tick_period`` and read it like the 1 kHz loop would.

    Returns loop-rate arrays ``t, theta, omega, alpha, jerk`` and a list ``status``.
    """
    tick = cond.config.tick_period
    n_loop = round(tick / loop_period)
    rows = []
    status = []
    k = 0
    while k * tick < t_end:
        t = k * tick
        for s in samples_by(t):
            cond.add_sample(s)
        cond.tick(t, source_status(t))
        for i in range(n_loop):
            tl = t + i * loop_period
            th, om, al, je, st = cond.output.read(tl)
            rows.append((tl, th, om, al, je))
            status.append(st)
        k += 1
    a = np.array(rows)
    return {
        "t": a[:, 0],
        "theta": a[:, 1],
        "omega": a[:, 2],
        "alpha": a[:, 3],
        "jerk": a[:, 4],
        "status": status,
    }
