"""The paper's experiments run on the simulator (Figs. 3, 4, 6, 9, 10; Sec. V reference).

Each function is pure with respect to its inputs (it builds its own :class:`JointSimulator`
from the configuration and seed) and returns a frozen result of numpy arrays in SI units, sampled
at the configuration's ``dt``. Plotting lives in :mod:`lbrtrack.simulation.figures`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.simulation.config import JointSimConfig
from lbrtrack.simulation.joint import JointSimulator


@dataclass(frozen=True)
class Trace:
    """Sampled signals of one run: time (s) and named columns (SI units)."""

    t: np.ndarray
    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def as_table(self) -> tuple[list[str], np.ndarray]:
        """Header and an ``(n, 1 + columns)`` array, time first (for CSV)."""
        names = ["t", *self.columns]
        return names, np.column_stack([self.t, *self.columns.values()])


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ParameterError(f"experiment: '{name}' must be a positive number, got {value!r}")
    return value


def run_torque(
    config: JointSimConfig, tau_d: np.ndarray, seed: int = 0, theta0: float = 0.0
) -> Trace:
    """Apply the torque command sequence ``tau_d`` (N m per sample); record sensed and true."""
    sim = JointSimulator(config, seed=seed)
    sim.reset(theta0)
    n = len(tau_d)
    cols = {k: np.empty(n) for k in ("tau_d", "tau_d_applied", "theta_m", "tau_J")}
    cols |= {k: np.empty(n) for k in ("true_theta_m", "true_theta_l", "true_omega_l", "true_tau_J")}
    a, b, c, d = cols["tau_d_applied"], cols["theta_m"], cols["tau_J"], cols["true_theta_m"]
    e, f, g = cols["true_theta_l"], cols["true_omega_l"], cols["true_tau_J"]
    cols["tau_d"][:] = tau_d
    step = sim.step
    for k, u in enumerate(np.asarray(tau_d, dtype=float).tolist()):
        step(u)
        a[k] = sim.tau_d_applied
        b[k] = sim.theta_m
        c[k] = sim.tau_J
        d[k] = sim._tm
        e[k] = sim._tl
        f[k] = sim._wl
        g[k] = sim.true_tau_J
    t = (np.arange(n) + 1) * config.dt
    return Trace(t=t, columns=cols)


# ---------------------------------------------------------------------- Fig. 4
@dataclass(frozen=True)
class FrictionCurve:
    """Steady-state link velocity (rad/s) against the held torque command and sensed torque."""

    tau_d: np.ndarray
    velocity: np.ndarray
    tau_J: np.ndarray


def friction_curve(
    config: JointSimConfig,
    torques: np.ndarray,
    settle: float = 3.0,
    average: float = 1.0,
    seed: int = 0,
) -> FrictionCurve:
    """Fig. 4: hold each torque, average velocity and sensed torque once steady.

    The velocity is the sensed motor position's slope over the last ``average`` seconds (FRI has
    no velocity), the torque the mean sensed ``tau_J`` over the same window.
    """
    settle = _check_positive("settle", settle)
    average = _check_positive("average", average)
    n_settle = round(settle / config.dt)
    n_avg = max(2, round(average / config.dt))
    vel, tau = [], []
    torques = np.asarray(torques, dtype=float)
    for i, u in enumerate(torques.tolist()):
        sim = JointSimulator(config, seed=seed + i)
        step = sim.step
        for _ in range(n_settle):
            step(u)
        th0 = sim.theta_m
        acc = 0.0
        for _ in range(n_avg):
            step(u)
            acc += sim.tau_J
        vel.append((sim.theta_m - th0) / (n_avg * config.dt))
        tau.append(acc / n_avg)
    return FrictionCurve(tau_d=torques, velocity=np.array(vel), tau_J=np.array(tau))


# ---------------------------------------------------------------------- Fig. 9
def ripple_ramp(
    config: JointSimConfig,
    rate: float = 3.0,
    ramp_time: float = 3.5,
    total: float = 6.0,
    seed: int = 0,
) -> Trace:
    """Fig. 9: ramp ``tau_d`` at ``rate`` N m/s for ``ramp_time`` s, then zero until ``total``."""
    rate = _check_positive("rate", rate)
    n = round(_check_positive("total", total) / config.dt)
    t = (np.arange(n)) * config.dt
    tau_d = np.where(t < ramp_time, rate * t, 0.0)
    return run_torque(config, tau_d, seed=seed)


# ---------------------------------------------------------------------- Fig. 10
def torque_ramp(config: JointSimConfig, rate: float, duration: float = 3.0, seed: int = 0) -> Trace:
    """Fig. 10: ramp ``tau_d`` from zero at ``rate`` N m/s for ``duration`` s."""
    rate = _check_positive("rate", rate)
    n = round(_check_positive("duration", duration) / config.dt)
    tau_d = rate * np.arange(n) * config.dt
    return run_torque(config, tau_d, seed=seed)


def breakaway_error(trace: Trace, threshold: float = 0.5) -> float:
    """Command error ``tau_d - tau_J`` (N m) when the true joint torque first leaves zero.

    ``threshold`` (N m) is the joint torque counted as "left zero" (the paper reads ~2 N m).
    """
    moved = np.nonzero(np.abs(trace["true_tau_J"]) > threshold)[0]
    if moved.size == 0:
        raise ParameterError("breakaway_error: the joint torque never left zero in this run")
    k = int(moved[0])
    return float(trace["tau_d_applied"][k] - trace["true_tau_J"][k] + threshold)


# ---------------------------------------------------------------------- Sec. V / Figs. 3, 6
@dataclass(frozen=True)
class SquareWave:
    """The paper-like acceleration square wave (Sec. V, Fig. 8) as a sampled trajectory.

    Acceleration ``+a`` for ``T``, ``-a`` for ``2T``, ``+a`` for ``T`` per cycle (period ``4T``),
    so the velocity is a triangle between ``+-a T`` and the position swings between 0 and
    ``a T^2``. Default ``a = 1.2 rad/s^2``, ``T = 0.5 s``: 0.3 rad swings at up to 0.6 rad/s.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def square_wave(
    dt: float,
    acceleration: float = 1.2,
    half_period: float = 0.5,
    cycles: int = 2,
    rest: float = 0.5,
) -> SquareWave:
    """Sample the square-wave trajectory with ``rest`` seconds at rest before and after."""
    a = _check_positive("acceleration", acceleration)
    T = _check_positive("half_period", half_period)
    if not isinstance(cycles, int) or cycles < 1:
        raise ParameterError(f"square_wave: 'cycles' must be an integer >= 1, got {cycles!r}")
    n_rest = round(rest / dt)
    n_T = round(T / dt)
    cycle = np.concatenate([np.full(n_T, a), np.full(2 * n_T, -a), np.full(n_T, a)])
    acc = np.concatenate([np.zeros(n_rest), np.tile(cycle, cycles), np.zeros(n_rest)])
    # exact integration of the piecewise-constant acceleration
    vel = np.concatenate([[0.0], np.cumsum(acc) * dt])
    pos = np.concatenate([[0.0], np.cumsum(0.5 * (vel[:-1] + vel[1:])) * dt])
    t = np.arange(len(acc) + 1) * dt
    return SquareWave(t=t, position=pos, velocity=vel, acceleration=np.append(acc, 0.0))


def position_mode_run(config: JointSimConfig, command: np.ndarray, seed: int = 0) -> Trace:
    """Follow ``command`` (rad per sample) in the built-in position mode (Fig. 3, Sec. V)."""
    sim = JointSimulator(config, seed=seed)
    sim.reset(float(command[0]))
    n = len(command)
    cols = {
        k: np.empty(n)
        for k in ("command", "interpolated", "theta_m", "tau_J", "true_theta_m", "true_theta_l")
    }
    cols["command"][:] = command
    ip, th, tq, tm, tl = (
        cols["interpolated"],
        cols["theta_m"],
        cols["tau_J"],
        cols["true_theta_m"],
        cols["true_theta_l"],
    )
    for k, c in enumerate(np.asarray(command, dtype=float).tolist()):
        sim.step_position(c)
        ip[k] = sim.interpolated_position
        th[k] = sim.theta_m
        tq[k] = sim.tau_J
        tm[k] = sim._tm
        tl[k] = sim._tl
    return Trace(t=(np.arange(n) + 1) * config.dt, columns=cols)


def position_mode_tracking_error(config: JointSimConfig, wave: SquareWave, seed: int = 0) -> float:
    """Peak link tracking error ``|theta_l,des - theta_l|`` (rad) in position mode (Sec. V).

    The command sample ``k`` is compared with the link after the step it drives.
    """
    trace = position_mode_run(config, wave.position[1:], seed=seed)
    return float(np.max(np.abs(wave.position[1:] - trace["true_theta_l"])))
