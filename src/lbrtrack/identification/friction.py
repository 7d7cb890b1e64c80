"""Link friction from torque steps (paper Sec. III, Fig. 4): steady-state velocities and a curve.

In a torque step the free link settles at the velocity where friction balances the transmitted
torque; with eq. 2 at constant velocity, ``f(omega) = tau_J``. The log's settled part of each
constant-command run gives one point ``(omega, f)``: a parabola fitted to ``theta_m`` gives the
velocity ``omega`` at the window's middle (rad/s) and the acceleration ``alpha``; the friction
is the mean measured torque less the inertial part still in it, ``f = mean(tau_J) - Jl alpha``
(N m; pass the identified ``Jl``, else the slow tail of the settling biases ``f`` by a few
percent). A run whose velocity stays below ``stuck_velocity`` counts as stuck.

The fitted curve (:class:`lbrtrack.model.friction.LinkFriction`, the simulator's and a common
model)

    f(omega) = s(omega) (Fc + (Fs - Fc) exp(-(|omega|/vs)^2)) + bv omega,  s = tanh(omega/eps)

has ``Fc`` (Coulomb) and ``bv`` (viscous) from the moving points by linear least squares, with
a constant sensor offset fitted alongside and left out of the curve. Under torque control the
Stribeck region is not reachable in steady state (its negative slope is unstable), so the
static friction ``Fs`` is bracketed by the stuck and moving runs (midpoint taken, ``Fc`` when no
run stuck) and ``vs`` keeps its default; ``eps`` smooths the sign for feedforward use.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.errors import LogError
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.paramfile import read_param_file
from lbrtrack.recording import Log

__all__ = [
    "FrictionFit",
    "SteadyPoint",
    "constant_runs",
    "fit_friction",
    "load_friction",
    "steady_state_points",
]


def load_friction(path: str | Path) -> LinkFriction | None:
    """The ``[friction]`` table of a parameter file, or None when it has none.

    Parameters
    ----------
    path : str or Path
        The parameter file (read by :func:`lbrtrack.model.paramfile.read_param_file`).

    Returns
    -------
    LinkFriction or None
    """
    return read_param_file(path).friction


@dataclass(frozen=True)
class SteadyPoint:
    """One settled constant-torque run: command, velocity (rad/s), friction torque (N m, the
    measured ``tau_J`` less the inertial part), stuck flag, sample range used."""

    tau_d: float
    omega: float
    tau_J: float
    stuck: bool
    start: int
    stop: int


@dataclass(frozen=True)
class FrictionFit:
    """The fitted :class:`~lbrtrack.model.friction.LinkFriction`, the points, the offset and
    the RMS residual (N m)."""

    curve: LinkFriction
    points: list[SteadyPoint]
    torque_offset: float
    rms_residual: float

    def as_dict(self) -> dict[str, Any]:
        return {
            **self.curve.as_dict(),
            "torque_offset": self.torque_offset,
            "rms_residual": self.rms_residual,
            "points": [
                {"tau_d": p.tau_d, "omega": p.omega, "tau_J": p.tau_J, "stuck": p.stuck}
                for p in self.points
            ],
        }


def constant_runs(log: Log, min_duration: float = 0.5) -> list[tuple[int, int, float]]:
    """``(start, stop, tau_d)`` of the runs of exactly constant, nonzero ``tau_d``."""
    tau = log.tau_d
    edges = np.flatnonzero(np.diff(tau) != 0.0) + 1
    bounds = np.concatenate([[0], edges, [len(tau)]])
    min_len = round(min_duration / log.dt)
    return [
        (int(a), int(b), float(tau[a]))
        for a, b in itertools.pairwise(bounds)
        if b - a >= min_len and tau[a] != 0.0
    ]


def steady_state_points(
    log: Log,
    link_inertia: float = 0.0,
    settle: float = 0.5,
    stuck_velocity: float = 0.01,
    min_duration: float = 0.5,
) -> list[SteadyPoint]:
    """One :class:`SteadyPoint` per constant-torque run, skipping its first ``settle`` part.

    ``link_inertia`` (kg m^2) removes the residual inertial torque (module docstring).
    """
    if not 0.0 <= settle < 1.0:
        raise LogError(f"settle must be a fraction in [0, 1), got {settle!r}")
    runs = constant_runs(log, min_duration)
    if not runs:
        raise LogError(
            f"{log.source}: no constant nonzero 'tau_d' run of at least {min_duration} s;"
            " expected a torque-step log (lbrtrack excite steps)"
        )
    points = []
    t = log.t
    for a, b, level in runs:
        s = a + int(settle * (b - a))
        if b - s < 3:
            continue
        tm = t[s:b] - 0.5 * (t[s] + t[b - 1])
        c2, c1, _ = np.polyfit(tm, log.theta_m[s:b], 2)
        slope = float(c1)
        points.append(
            SteadyPoint(
                tau_d=level,
                omega=slope,
                tau_J=float(np.mean(log.tau_J[s:b])) - link_inertia * 2.0 * float(c2),
                stuck=abs(slope) < stuck_velocity,
                start=s,
                stop=b,
            )
        )
    return points


def fit_friction(
    points: list[SteadyPoint], stribeck_velocity: float = 0.02, smoothing_velocity: float = 0.005
) -> FrictionFit:
    """Fit Coulomb, viscous and offset to the moving points; bracket static (module docs)."""
    moving = [p for p in points if not p.stuck]
    if len(moving) < 3 or len({p.omega > 0 for p in moving}) < 2:
        raise LogError(
            f"friction fit needs >= 3 moving steady states in both directions, got"
            f" {len(moving)} ({sum(p.stuck for p in points)} stuck); use larger torque steps"
        )
    w = np.array([p.omega for p in moving])
    tau = np.array([p.tau_J for p in moving])
    A = np.column_stack([np.sign(w), w, np.ones_like(w)])
    (fc, bv, offset), *_ = np.linalg.lstsq(A, tau, rcond=None)
    fc, bv = max(float(fc), 0.0), max(float(bv), 0.0)
    stuck_levels = [abs(p.tau_J - offset) for p in points if p.stuck]
    moving_levels = [abs(p.tau_J - offset) for p in moving]
    static: float = fc
    if stuck_levels:
        static = max(fc, 0.5 * (max(stuck_levels) + min(moving_levels)))
    static = float(static)
    curve = LinkFriction(
        coulomb=fc,
        viscous=bv,
        static=static,
        stribeck_velocity=stribeck_velocity,
        smoothing=smoothing_velocity,
    )
    residual = tau - offset - np.array([curve.evaluate(float(v)) for v in w])
    return FrictionFit(
        curve=curve,
        points=points,
        torque_offset=float(offset),
        rms_residual=float(np.sqrt(np.mean(residual**2))),
    )
