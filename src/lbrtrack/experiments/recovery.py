"""Recovery from pushes: each torque-mode law holding still on the simulated joint, pushed.

:func:`push_probe` runs one law (Python reference or the native core's step) on A1 with every
non-ideality (:class:`~lbrtrack.simulation.JointSimConfig` defaults: the drive's 2 N m/ms slew),
the controller's torque limit 320 N m and slew limit set to the drive's, holding at 0 rad, and
one :class:`~lbrtrack.simulation.disturbance.Push` on the link. It reports when, after the
push's end, the link is back within ``position_tol`` of its path *and* the command below
``torque_tol`` for good (``recovered_s``), and whether the run ended in a sustained full-torque
cycle. :func:`recovery_map` tabulates the recovery time over push torque x duration
(``docs/controllers.md``, "Saturation and recovery").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from lbrtrack.control.runtime import A1_LIMITS, ControllerSettings, make_controller
from lbrtrack.core.reference import Reference
from lbrtrack.experiments.runner import friction_from_simulation
from lbrtrack.simulation import JointSimConfig, JointSimulator
from lbrtrack.simulation.disturbance import Push, PushSchedule

__all__ = ["PushProbe", "push_probe", "recovery_map", "recovery_table"]

#: Laws commanded in torque (the ones a push can wind up).
TORQUE_LAWS = ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based")


@dataclass(frozen=True)
class PushProbe:
    """One push on one law: ``recovered_s`` s after the push's end (None: not within the run),
    ``max_error`` rad (largest true link excursion), ``peak_torque`` N m and
    ``final_torque_amplitude`` N m (largest |tau_d| over the run's last 0.5 s)."""

    law: str
    torque: float
    duration: float
    recovered_s: float | None
    max_error: float
    peak_torque: float
    final_torque_amplitude: float

    @property
    def limit_cycle(self) -> bool:
        """A sustained full-torque cycle at the run's end (above 90 % of 320 N m)."""
        return self.final_torque_amplitude > 0.9 * A1_LIMITS.torque


def push_probe(
    law: str,
    torque: float,
    duration: float,
    *,
    recovery: bool = True,
    native: bool = False,
    start: float = 0.3,
    after: float = 2.0,
    position_tol: float = 5e-3,
    torque_tol: float = 60.0,
    config: JointSimConfig | None = None,
) -> PushProbe:
    """Push ``law`` holding still with ``torque`` N m for ``duration`` s (module doc);
    ``native``: the native core's controller step instead of the Python reference.

    ``recovery``: with the governed offset (False: the literal law); ``start``: the push's start
    (s); ``after``: s simulated after the push's end; ``position_tol`` (rad) and ``torque_tol``
    (N m): the link error and command within which the joint counts as recovered; ``config``:
    the simulated joint (default :class:`JointSimConfig`).
    """
    cfg = config or JointSimConfig()
    params = cfg.observable_params()
    limits = replace(A1_LIMITS, torque_rate=cfg.nonideal.slew.rate)
    sensors = cfg.nonideal.sensors
    settings = ControllerSettings(
        dt=cfg.dt,
        limits=limits,
        friction=friction_from_simulation(cfg),
        measurement_delay=sensors.delay_samples if sensors.enabled else 0,
        recovery=recovery,
    )
    ctrl = make_controller(law, params, settings)
    sim = JointSimulator(cfg, seed=0)
    sim.reset(0.0)
    ref = Reference()
    ref.set(0.0)
    pushes = PushSchedule((Push(torque, start, duration),))
    if native:
        from lbrtrack import _core
        from lbrtrack.native.build import controller_config

        core = _core.Controller(controller_config(ctrl))

        def step(t: float) -> float:
            return core.step(t, sim.theta_m, sim.tau_J, 0.0, 0.0, 0.0, 0.0, 0.0)
    else:
        state = ctrl.new_state()

        def step(t: float) -> float:
            return ctrl.step(state, t, sim.theta_m, sim.tau_J, ref)

    end = start + duration
    n = round((end + after) / cfg.dt)
    k_end = round(end / cfg.dt)
    last_bad = k_end
    max_error = peak = final = 0.0
    k_final = n - round(0.5 / cfg.dt)
    for k in range(n):
        t = k * cfg.dt
        tau = step(t)
        sim.step(tau, pushes.torque(t))
        e = abs(sim.true_theta_l)
        a = abs(tau)
        max_error = max(max_error, e)
        peak = max(peak, a)
        if k >= k_final:
            final = max(final, a)
        if k >= k_end and (e > position_tol or a > torque_tol):
            last_bad = k
    recovered = (last_bad + 1 - k_end) * cfg.dt if last_bad < n - 1 else None
    return PushProbe(law, torque, duration, recovered, max_error, peak, final)


def recovery_map(
    laws: Sequence[str] = TORQUE_LAWS,
    torques: Sequence[float] = (100.0, 150.0, 200.0, 300.0),
    durations: Sequence[float] = (0.1, 0.15, 0.2, 0.5),
    **probe: object,
) -> dict[str, list[list[PushProbe]]]:
    """:func:`push_probe` for every law over ``torques`` x ``durations`` (rows x columns).

    ``laws``: the torque laws probed; ``torques`` (N m) and ``durations`` (s) the pushes;
    ``probe`` :func:`push_probe`'s options.
    """
    return {
        law: [[push_probe(law, T, D, **probe) for D in durations] for T in torques]  # type: ignore[arg-type]
        for law in laws
    }


def recovery_table(grid: list[list[PushProbe]]) -> str:
    """A Markdown table of one law's map: recovery time after the push (s), or ``cycle``
    (sustained full-torque cycle) / ``--`` (not recovered within the run).

    ``grid``: one law's :func:`recovery_map` rows.
    """
    durations = [p.duration for p in grid[0]]
    lines = [
        "| push (N m) | " + " | ".join(f"{d * 1e3:.0f} ms" for d in durations) + " |",
        "|---|" + "---|" * len(durations),
    ]
    for row in grid:
        cells = []
        for p in row:
            if p.recovered_s is not None:
                cells.append(f"{p.recovered_s:.2f} s")
            else:
                cells.append("cycle" if p.limit_cycle else "--")
        lines.append(f"| {row[0].torque:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
