"""Gain scheduling on M(q) in the 1 kHz loop: each joint's frozen schedule and its evaluation.

A joint's link inertia is ``Jl = M(q)[i, i]``; the FSF gains (eq. 14) placed for one ``Jl``
move the closed-loop poles at another (:mod:`lbrtrack.control.scheduling`, ``docs/arm.md``).
Here the gains follow the pose during a run:

- :class:`JointGainTable` is one joint's schedule as the loop evaluates it (frozen): the grid of
  ``Jl`` (kg m^2), its logs, and per interval the cubic spline's coefficients in
  ``u = log Jl - log grid[k]`` for ``Cp, Cd, Ct, Cu`` (:meth:`GainSchedule.place
  <lbrtrack.control.scheduling.GainSchedule.place>`); the feedforward's inertia (``Jl`` of
  eq. 11-13, the model-based inverse, FSF's inertial feedforward) is the clamped ``Jl`` itself.
  A PD controller's table sets ``Jl`` only.
- :class:`ArmGainSchedule` holds the seven (None: the joint keeps its design);
  :func:`build_arm_schedule` makes it for a controller and the load data's mass matrix.
- :class:`LiveSchedule` is the run state's schedule part: the ``Jl`` in use and the counts.
  Every commanding cycle, before the controllers step, :meth:`LiveSchedule.apply` takes the
  eq. 3 link estimates ``theta_l = theta_m - tau_J/K`` of the raw measurement moved on by
  ``lead_s`` (1.5 ms) at the controllers' filtered motor velocities (the pose of the coming
  sample: the measurement is a sample old, the command is held over the next one), ``M_ii``
  there (the ``mass_diagonal`` function: pinocchio's mass matrix, or the native core's
  Newton-Euler columns), clamps each to its grid and writes the gains and ``Jl`` into the
  gains in force of each scheduled joint's run state
  (:class:`~lbrtrack.control.runtime.ControllerState`: ``Cp, Cd, Ct, Cu, jl, ff_gain,
  gov_inv_cp``). This is pinocchio's ``Model``/``Data`` split: the frozen controller
  description and the frozen tables are the model, the gains in force are data of the run;
  no description is ever changed (a test hashes them before and after a run). The native
  core does the same in its own run state (``native/include/lbrtrack/schedule.hpp``,
  ``Gains`` of ``controller.hpp``; the same arithmetic in the same order).

Per cycle, not every N cycles: the cost is small (``benchmarks/bench_arm_loop.py``) and a gain
change per cycle is the smallest step. Bumpless by construction: the run state's memories
(rate filters, the model-based feedforward lag and delay ring) are not touched, so a change of gains
changes the command by exactly what the new gains give on the same state; the laws have no
integrator whose stored value would need rescaling. ``Jl`` outside the grid is clamped; a
non-finite link estimate or inertia keeps the last gains (counted in ``held``), never NaN.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from lbrtrack.control.runtime.controller import ControllerState, TrackingController
from lbrtrack.control.runtime.laws import FullStateFeedback, PDInertial, PDStiffness
from lbrtrack.errors import ParameterError

__all__ = [
    "DEFAULT_LEAD_S",
    "MAX_SCHEDULE_GRID",
    "SCHEDULE_MODES",
    "ArmGainSchedule",
    "JointGainTable",
    "LiveSchedule",
    "build_arm_schedule",
]

#: ``schedule`` values: ``live`` the gains follow M(q) every cycle, ``start`` placed once on
#: M(q) at the start pose, ``off`` the parameters' own design.
SCHEDULE_MODES = ("live", "start", "off")
#: Most grid points of a joint's schedule (the native core's fixed arrays).
MAX_SCHEDULE_GRID = 257
#: The lead of the pose the schedule is evaluated at (s): FRI's measurement is one sample old
#: and the command is held over the coming sample, so its middle is 1.5 samples ahead.
DEFAULT_LEAD_S = 1.5e-3


@dataclass(frozen=True, slots=True)
class JointGainTable:
    """One joint's schedule as the 1 kHz loop evaluates it (module doc).

    Attributes:
        joint: 0-based joint index.
        grid: increasing link inertias, kg m^2 (2..257 points).
        log_grid: ``math.log`` of each.
        coefficients: per interval ``k``, per gain ``g`` (``Cp, Cd, Ct, Cu``), the cubic's four
            coefficients highest power first, flat at ``16 k + 4 g + p``.
        gains: the gains follow the spline (FSF laws); False: only ``Jl`` (PD laws).
        ff_inertial: FSF with the inertial feedforward (its gain is ``Jl``).
    """

    joint: int
    grid: tuple[float, ...]
    log_grid: tuple[float, ...]
    coefficients: tuple[float, ...]
    gains: bool = True
    ff_inertial: bool = False

    def __post_init__(self) -> None:
        n = len(self.grid)
        if not 2 <= n <= MAX_SCHEDULE_GRID:
            raise ParameterError(f"JointGainTable: 2..{MAX_SCHEDULE_GRID} grid points, got {n}")
        if any(not (math.isfinite(v) and v > 0.0) for v in self.grid) or any(
            b <= a for a, b in zip(self.grid, self.grid[1:], strict=False)
        ):
            raise ParameterError("JointGainTable: grid must be increasing inertias > 0 (kg m^2)")
        if len(self.log_grid) != n or len(self.coefficients) != 16 * (n - 1):
            raise ParameterError(
                f"JointGainTable: need {n} logs and {16 * (n - 1)} coefficients, got"
                f" {len(self.log_grid)} and {len(self.coefficients)}"
            )
        if not 0 <= self.joint < 7:
            raise ParameterError(f"JointGainTable: joint must be 0..6, got {self.joint}")

    @classmethod
    def from_schedule(
        cls, joint: int, schedule: Any, *, ff_inertial: bool = False
    ) -> JointGainTable:
        """The table of a :class:`~lbrtrack.control.scheduling.GainSchedule` (2+ points)."""
        grid = tuple(float(v) for v in schedule.jl_grid)
        if len(grid) < 2:
            raise ParameterError("JointGainTable: a schedule of one point has no spline")
        flat = tuple(
            float(c) for interval in schedule.coefficients for gain in interval for c in gain
        )
        return cls(joint, grid, tuple(math.log(v) for v in grid), flat, True, ff_inertial)

    @classmethod
    def inertia_only(cls, joint: int, jl_min: float, jl_max: float) -> JointGainTable:
        """A table that sets ``Jl`` (clamped to ``[jl_min, jl_max]``) and keeps the gains."""
        grid = (float(jl_min), float(jl_max))
        return cls(joint, grid, tuple(math.log(v) for v in grid), (0.0,) * 16, False, False)

    def clamp(self, jl: float) -> float:
        """``jl`` clamped to the grid, kg m^2."""
        lo = self.grid[0]
        hi = self.grid[-1]
        return lo if jl < lo else (hi if jl > hi else jl)

    def gains_at(self, jl: float) -> tuple[float, float, float, float]:
        """``(Cp, Cd, Ct, Cu)`` at ``jl`` (clamped; finite and > 0 expected)."""
        x = self.clamp(jl)
        grid = self.grid
        k = bisect_right(grid, x) - 1
        n = len(grid)
        if k > n - 2:
            k = n - 2
        if k < 0:
            k = 0
        u = math.log(x) - self.log_grid[k]
        c = self.coefficients
        b = 16 * k
        return (
            ((c[b] * u + c[b + 1]) * u + c[b + 2]) * u + c[b + 3],
            ((c[b + 4] * u + c[b + 5]) * u + c[b + 6]) * u + c[b + 7],
            ((c[b + 8] * u + c[b + 9]) * u + c[b + 10]) * u + c[b + 11],
            ((c[b + 12] * u + c[b + 13]) * u + c[b + 14]) * u + c[b + 15],
        )

    def apply(self, state: ControllerState, jl: float) -> float | None:
        """Put the gains and ``Jl`` for ``M_ii = jl`` (kg m^2) in force in the joint's run
        state; returns the ``Jl`` used, or None (the state's gains unchanged) for a
        non-finite or non-positive inertia."""
        if not (math.isfinite(jl) and jl > 0.0):
            return None
        x = self.clamp(jl)
        if self.gains:
            cp, cd, ct, cu = self.gains_at(x)
            state.Cp = cp
            state.Cd = cd
            state.Ct = ct
            state.Cu = cu
            if state.gov_inv_cp != 0.0 and cp > 0.0:  # back-calculation on the gain in use
                state.gov_inv_cp = 1.0 / cp
        state.jl = x
        if self.ff_inertial:
            state.ff_gain = x
        return x


@dataclass(frozen=True, slots=True)
class ArmGainSchedule:
    """The seven joints' tables (None: the joint keeps its design) and why.

    Attributes:
        tables: seven :class:`JointGainTable` or None, A1 first.
        notes: per joint what it runs (``"live"``, or the reason it keeps its design).
        start_jl: ``M_ii`` at the start pose per joint, kg m^2.
        lead_s: ``M(q)`` is evaluated at ``theta_l + lead_s * omega_m`` (s; the controllers'
            filtered motor velocities of the last cycle): the pose of the coming sample.
    """

    tables: tuple[JointGainTable | None, ...]
    notes: tuple[str, ...]
    start_jl: tuple[float, ...] = ()
    lead_s: float = DEFAULT_LEAD_S

    def __post_init__(self) -> None:
        if len(self.tables) != 7 or len(self.notes) != 7:
            raise ParameterError("ArmGainSchedule: seven tables and seven notes")
        if not (math.isfinite(self.lead_s) and 0.0 <= self.lead_s <= 0.1):
            raise ParameterError(
                f"ArmGainSchedule: lead_s must be in [0, 0.1] s, got {self.lead_s}"
            )
        for i, t in enumerate(self.tables):
            if t is not None and t.joint != i:
                raise ParameterError(f"ArmGainSchedule: table {i} is joint {t.joint}'s")

    @property
    def scheduled(self) -> tuple[bool, ...]:
        """Which joints follow M(q)."""
        return tuple(t is not None for t in self.tables)

    def describe(self) -> dict[str, object]:
        """JSON-friendly: per joint the note and the grid's range (kg m^2)."""
        return {
            f"A{i + 1}": {
                "schedule": note,
                "jl_min": t.grid[0] if t is not None else None,
                "jl_max": t.grid[-1] if t is not None else None,
                "jl_start": self.start_jl[i] if self.start_jl else None,
            }
            for i, (t, note) in enumerate(zip(self.tables, self.notes, strict=True))
        }


class LiveSchedule:
    """Run state of the live schedule (module doc): the ``Jl`` in use and the counts; the
    gains themselves are put in force in the joints' :class:`ControllerState`.

    Args:
        schedule: the frozen tables.
        controllers: the seven descriptions the run was built with (frozen, never changed:
            the loop steps them with the gains in force of their run states).
        mass_diagonal: ``theta_l (7, rad) -> M_ii`` (a sequence of 7, kg m^2; only the
            scheduled joints' entries are read).

    Attributes:
        controllers: the seven descriptions, as given.
        jl: the ``Jl`` in use per joint (kg m^2; 0 for joints not scheduled or before the
            first cycle).
        updates, held: cycles whose gains were set / that kept the last gains.
    """

    def __init__(
        self,
        schedule: ArmGainSchedule,
        controllers: Sequence[TrackingController],
        mass_diagonal: Callable[[list[float]], Sequence[float]],
    ) -> None:
        if len(controllers) != 7:
            raise ParameterError("LiveSchedule: seven controllers")
        self.schedule = schedule
        self.tables = schedule.tables
        self.controllers = tuple(controllers)
        self.mass_diagonal = mass_diagonal
        self.lead = float(schedule.lead_s)
        self.jl = [0.0] * 7
        self.updates = 0
        self.held = 0
        self._q = [0.0] * 7

    def apply(
        self,
        theta_m: Sequence[float],
        tau_J: Sequence[float],
        inv_K: Sequence[float],
        states: Sequence[ControllerState],
    ) -> None:
        """One cycle: the link estimates of the raw measurement (rad, N m; ``inv_K`` 1/K in
        rad/(N m)), moved on by ``lead_s`` at the controllers' filtered motor velocities of
        the last cycle (``states``, the joints' run states) -> the scheduled joints' gains in
        force in those states."""
        q = self._q
        isfinite = math.isfinite
        lead = self.lead
        for i in range(7):
            v = theta_m[i] - tau_J[i] * inv_K[i]
            v = v + lead * states[i].omega_m
            if not isfinite(v):
                self.held += 1
                return
            q[i] = v
        diag = self.mass_diagonal(q)
        ok = True
        jl = self.jl
        for i, table in enumerate(self.tables):
            if table is None:
                continue
            used = table.apply(states[i], float(diag[i]))
            if used is None:
                ok = False
            else:
                jl[i] = used
        if ok:
            self.updates += 1
        else:
            self.held += 1


def workspace_inertias(
    mass_matrix: Callable[[Any], Any],
    ranges: Sequence[float],
    *,
    start_pose: Sequence[float] | None = None,
    samples: int = 1500,
    seed: int = 0,
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Smallest and largest ``M_ii`` per joint over random poses within 95 % of ``ranges``
    (rad, per joint; A1 does not change M) and the start pose, kg m^2."""
    import numpy as np

    rng = np.random.default_rng(seed)
    r = 0.95 * np.asarray(ranges, dtype=float)
    poses = rng.uniform(-r, r, size=(samples, 7))
    poses[:, 0] = 0.0
    if start_pose is not None:
        poses = np.vstack([poses, np.asarray(start_pose, dtype=float)])
    diag = np.array([np.diag(mass_matrix(q)) for q in poses])
    return tuple(float(v) for v in diag.min(axis=0)), tuple(float(v) for v in diag.max(axis=0))


def build_arm_schedule(
    controller: str,
    params: Sequence[Any],
    controllers: Sequence[TrackingController],
    mass_matrix: Callable[[Any], Any],
    start_pose: Sequence[float],
    ranges: Sequence[float],
    *,
    poles_hz: Sequence[float | complex],
    design_cutoff_hz: float | None,
    points: int = 129,
    margin: float = 0.05,
    gain_tolerance: float = 1e-3,
    lead_s: float = DEFAULT_LEAD_S,
) -> ArmGainSchedule:
    """The live schedule of ``controller`` on the arm (module doc).

    A joint is scheduled when its start-pose design is on ``M_ii`` (``controllers[i]`` runs
    ``Jl = M_ii(start)``, :func:`lbrtrack.live.arm_session.scheduled_params`: the link at least
    as heavy as its motor); its grid spans ``M_ii`` over the workspace (``ranges``, widened by
    ``margin``), never below ``Jc`` (a link lighter than its motor would need positive torque
    feedback). FSF laws: the gains are placed at ``points`` grid inertias on the poles the
    start design placed (``poles_hz`` as :func:`~lbrtrack.control.fsf.fsf_design` with its
    stuck-link check gives them at ``M_ii(start)``) and ``design_cutoff_hz``; at the start
    pose they must agree with ``controllers[i]``'s within ``gain_tolerance`` (relative), else
    the joint keeps its start design. PD laws: ``Jl`` only.
    """
    from dataclasses import replace

    import numpy as np

    from lbrtrack.control.fsf import fsf_design
    from lbrtrack.control.scheduling import GainSchedule, continuous_method

    if len(params) != 7 or len(controllers) != 7:
        raise ParameterError("build_arm_schedule: seven joints")
    if not 2 <= points <= MAX_SCHEDULE_GRID:
        raise ParameterError(f"build_arm_schedule: points must be 2..{MAX_SCHEDULE_GRID}")
    start = np.diag(mass_matrix(np.asarray(start_pose, dtype=float)))
    lo, hi = workspace_inertias(mass_matrix, ranges, start_pose=start_pose)
    tables: list[JointGainTable | None] = []
    notes: list[str] = []
    for i, (p, ctrl) in enumerate(zip(params, controllers, strict=True)):
        jl_start = float(start[i])
        if ctrl.params.Jl != jl_start:
            tables.append(None)
            notes.append("own design (M_ii < Jc or not placeable at the start pose)")
            continue
        jl_min = max(lo[i] * (1.0 - margin), p.Jc)
        jl_max = hi[i] * (1.0 + margin)
        if not jl_max > jl_min * (1.0 + 1e-6):
            tables.append(None)
            notes.append("start design (M_ii does not change over the workspace)")
            continue
        if isinstance(ctrl, PDInertial | PDStiffness):
            tables.append(JointGainTable.inertia_only(i, jl_min, jl_max))
            notes.append("live (Jl only)")
            continue
        # the poles the start design placed (the stuck-link check may have moved the asked
        # ones, lbrtrack.control.fsf), kept at every grid point
        placed = fsf_design(
            replace(p, Jl=jl_start),
            poles_hz,
            derivative_cutoff_hz=design_cutoff_hz,
            method=continuous_method(design_cutoff_hz),
        ).poles_hz
        sched = GainSchedule.place(
            p, placed, jl_min, jl_max, points, derivative_cutoff_hz=design_cutoff_hz
        )
        ff = isinstance(ctrl, FullStateFeedback) and ctrl.feedforward == "inertial"
        table = JointGainTable.from_schedule(i, sched, ff_inertial=ff)
        want = (ctrl.Cp, ctrl.Cd, ctrl.Ct, ctrl.Cu)
        got = table.gains_at(jl_start)
        if any(
            abs(g - w) > gain_tolerance * max(abs(w), 1e-12) for g, w in zip(got, want, strict=True)
        ):
            tables.append(None)
            notes.append("start design (its gains are not the schedule's at the start pose)")
            continue
        tables.append(table)
        notes.append("live")
    return ArmGainSchedule(
        tuple(tables), tuple(notes), tuple(float(v) for v in start), float(lead_s)
    )
