"""The live gain schedule's table and run state (lbrtrack.control.runtime.schedule)."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import pytest

from lbrtrack.control.gains import PAPER_FSF_POLES_HZ, FSFGains
from lbrtrack.control.runtime import Reference, make_controller
from lbrtrack.control.runtime.laws import ModelBased
from lbrtrack.control.runtime.schedule import ArmGainSchedule, JointGainTable, LiveSchedule
from lbrtrack.control.scheduling import GainSchedule
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import PAPER_A1


@pytest.fixture(scope="module")
def table() -> JointGainTable:
    sched = GainSchedule.place(PAPER_A1, PAPER_FSF_POLES_HZ, 1.5, 4.5, 33)
    return JointGainTable.from_schedule(0, sched, ff_inertial=True)


def test_table_evaluates_the_schedules_spline_and_clamps(table):
    sched = GainSchedule.place(PAPER_A1, PAPER_FSF_POLES_HZ, 1.5, 4.5, 33)
    for jl in (1.5, 2.0, 3.3, 4.5):
        g = sched.gains_at(jl)
        assert table.gains_at(jl) == pytest.approx((g.Cp, g.Cd, g.Ct, g.Cu), rel=1e-12)
    assert table.gains_at(0.2) == table.gains_at(1.5)  # below the grid: its first point
    assert table.gains_at(40.0) == table.gains_at(4.5)


def test_apply_sets_gains_and_inertia_and_refuses_nan(table):
    ctrl = make_controller("fsf", replace(PAPER_A1, Jl=2.0))
    before = copy.deepcopy(ctrl)
    work = ctrl.new_state()
    assert (work.Cp, work.Cd, work.Ct, work.Cu) == (ctrl.Cp, ctrl.Cd, ctrl.Ct, ctrl.Cu)
    assert work.jl == 2.0 and work.ff_gain == 2.0  # the design's, to start with
    assert table.apply(work, 3.0) == 3.0
    g = table.gains_at(3.0)
    assert (work.Cp, work.Cd, work.Cu, work.Ct) == (g[0], g[1], g[3], g[2])
    assert work.jl == 3.0 and work.ff_gain == 3.0
    assert work.gov_inv_cp == 1.0 / g[0]  # the back-calculation on the gain in force
    assert ctrl == before and ctrl.Cp != work.Cp  # the description is unchanged
    work.reset()  # a re-anchor forgets the filters, not the gains in force
    assert work.Cp == g[0] and work.jl == 3.0
    for bad in (math.nan, math.inf, 0.0, -1.0):
        assert table.apply(work, bad) is None
    assert work.Cp == g[0]  # the last gains kept
    assert table.apply(work, 100.0) == 4.5  # clamped, never NaN


def test_gain_change_is_bumpless(table):
    """A change of gains changes the command by exactly what the new gains give on the same
    state: stepping with the scheduled gains in force equals stepping a controller built with
    those gains."""
    table = replace(table, ff_inertial=False)  # model-based: its inverse uses Jl itself
    p = replace(PAPER_A1, Jl=2.0)
    ctrl = make_controller("model-based", p)
    work = ctrl
    sa, sb = ctrl.new_state(), ctrl.new_state()
    ref = Reference()
    for k in range(300):
        t = k * 1e-3
        ref.pos, ref.vel, ref.acc = (
            0.2 * math.sin(3 * t),
            0.6 * math.cos(3 * t),
            -1.8 * math.sin(3 * t),
        )
        theta_m, tau_J = 0.19 * math.sin(3 * t - 0.01), 4.0 * math.sin(3 * t)
        if k == 150:  # the schedule moves: the reference built with the new gains and inertia
            table.apply(sa, 3.0)
            g = table.gains_at(3.0)
            ctrl = ModelBased(params=replace(p, Jl=3.0), gains=FSFGains(*g), limits=ctrl.limits)
            ctrl.design_gains(sb)  # sb was built with the old design: the new one in force
            assert (sa.Cp, sa.Cd, sa.Ct, sa.Cu, sa.jl) == (sb.Cp, sb.Cd, sb.Ct, sb.Cu, sb.jl)
        a = work.step(sa, t, theta_m, tau_J, ref)
        b = ctrl.step(sb, t, theta_m, tau_J, ref)
        assert a == b, k


def test_live_schedule_holds_on_a_nan_measurement(table):
    ctrls = [make_controller("fsf", replace(PAPER_A1, Jl=2.0)) for _ in range(7)]
    sched = ArmGainSchedule((table,) + (None,) * 6, ("live",) + ("off",) * 6)
    live = LiveSchedule(sched, ctrls, lambda q: [3.0] * 7)
    assert all(a is b for a, b in zip(live.controllers, ctrls, strict=True))
    inv_K = [1e-4] * 7
    states = [c.new_state() for c in ctrls]
    live.apply([0.1] * 7, [1.0] * 7, inv_K, states)
    assert live.jl[0] == 3.0 and live.updates == 1
    live.apply([math.nan] + [0.1] * 6, [1.0] * 7, inv_K, states)
    assert live.held == 1 and states[0].Cp == table.gains_at(3.0)[0]
    assert states[1].Cp == ctrls[1].Cp  # a joint not scheduled keeps its design
    with pytest.raises(ParameterError, match="seven tables"):
        ArmGainSchedule((table,), ("live",))
    with pytest.raises(ParameterError, match="grid"):
        JointGainTable(0, (2.0, 1.0), (0.0, 0.0), (0.0,) * 16)
