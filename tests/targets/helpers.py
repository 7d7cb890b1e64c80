"""Shared lockstep harness: the package's condition_lockstep, as a dict of arrays."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lbrtrack.targets.conditioning import TargetConditioner
from lbrtrack.targets.lockstep import condition_lockstep
from lbrtrack.targets.sample import TargetSample


def run_lockstep(
    samples_by: Callable[[float], list[TargetSample]],
    cond: TargetConditioner,
    t_end: float,
    source_status: Callable[[float], str] | None = None,
    loop_period: float = 0.001,
) -> dict[str, np.ndarray | list[str]]:
    """Loop-rate ``t, theta, omega, alpha, jerk`` arrays and the ``status`` list."""
    r = condition_lockstep(samples_by, cond, t_end, source_status, loop_period)
    return {
        "t": r.t,
        "theta": r.theta,
        "omega": r.omega,
        "alpha": r.alpha,
        "jerk": r.jerk,
        "status": r.status,
    }
