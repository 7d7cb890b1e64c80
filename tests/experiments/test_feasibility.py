"""The feasibility of a reference on a joint (``lbrtrack.experiments.feasibility``) and how a
run says it faulted (``TrackingRun.outcome``): numbers from the model's equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lbrtrack.control.runtime import ControllerSettings, make_controller
from lbrtrack.control.runtime.limits import IIWA14_LIMITS, JointLimits
from lbrtrack.core.reference import Reference
from lbrtrack.experiments import run_tracking
from lbrtrack.experiments.feasibility import (
    TRACKING_MARGIN,
    VELOCITY_SLACK,
    beyond_limits,
    check_feasible,
    reference_demand,
)
from lbrtrack.model.params import PAPER_A1
from lbrtrack.simulation import JointSimConfig, NonIdealities
from lbrtrack.simulation.arm import ARM_PARAMS
from lbrtrack.trajectories import AccelSquareWave, Sinusoid


def test_the_square_waves_torque_is_inertia_times_acceleration_plus_friction():
    """A = 2 rad/s^2, T = 0.5 s, ideal corners (no jerk): the peak is at the end of the first
    half-period, (Jl + Jc) A + bl A T = 6.63 x 2 + 20 x 1 = 33.26 N m (eq. 2, 6)."""
    d = reference_demand(AccelSquareWave(2.0, 0.5), PAPER_A1)
    p = PAPER_A1
    assert d.torque == pytest.approx((p.Jl + p.Jc) * 2.0 + p.bl * 1.0, rel=2e-3)
    assert d.velocity == pytest.approx(1.0, rel=1e-9)
    assert d.position == pytest.approx(0.5, rel=1e-9)
    assert d.acceleration == 2.0 and d.jerk == 0.0
    assert check_feasible(d, IIWA14_LIMITS[0]) is None
    # 40 N m with the feedback's 20 %: 32 N m is less than the 33.26 needed
    bad = check_feasible(d, JointLimits(torque=40.0))
    assert bad is not None and bad.quantity == "torque"
    assert bad.limit == pytest.approx(TRACKING_MARGIN * 40.0)
    assert "torque needed 33.2" in bad.text("A1") and "the rest is the feedback's" in bad.text("A1")


def test_the_spring_adds_the_motors_share_of_the_deflection():
    """A sinusoid A sin(w t) at 3 Hz: theta_m = theta_l + tau_J / K (eq. 3), so the motor's
    acceleration carries tau_J'' / K = (Jl snap + bl jerk) / K = -w^2 tau_J / K beside the
    link's: the command's in-phase part is (Jl + Jc (1 - Jl w^2 / K)) A w^2, its quadrature part
    bl (1 - Jc w^2 / K) A w; the peak is their hypotenuse (10.8 % less of Jc's share than a
    rigid joint would need at 3 Hz: Jl w^2 / K = 0.108)."""
    a, f = 0.01, 3.0
    d = reference_demand(Sinusoid(a, f, duration=1.0), PAPER_A1)
    p, w = PAPER_A1, 2 * math.pi * f
    in_phase = (p.Jl + p.Jc * (1.0 - p.Jl * w * w / p.K)) * a * w * w
    quadrature = p.bl * (1.0 - p.Jc * w * w / p.K) * a * w
    assert d.torque == pytest.approx(math.hypot(in_phase, quadrature), rel=1e-3)
    assert p.Jl * w * w / p.K == pytest.approx(0.108, abs=5e-4)


def test_limits_are_checked_in_order_and_on_each_joint():
    sine = Sinusoid(1.2, 0.5, duration=4.0)  # 3.77 rad/s, 11.8 rad/s^2
    d = reference_demand(sine, ARM_PARAMS[6])
    for limits in (IIWA14_LIMITS[0], IIWA14_LIMITS[6]):
        bad = check_feasible(d, limits)
        assert bad.quantity == "velocity" and bad.limit == limits.velocity
    assert check_feasible(d, JointLimits(velocity=4.0)) is None  # 11.8 < 15 rad/s^2


def test_beyond_limits_names_each_limit():
    t = np.arange(100) * 1e-3
    calm = 0.1 * t
    lim = IIWA14_LIMITS[6]
    assert beyond_limits(t, calm, np.full(100, 39.9), lim) == []
    assert beyond_limits(t, calm, np.full(100, 40.1), lim) == ["torque-limit"]
    assert beyond_limits(t, calm + 3.1, np.zeros(100), lim) == ["position-limit"]
    fast = 1.05 * VELOCITY_SLACK * lim.velocity * t
    assert beyond_limits(t, fast, np.zeros(100), lim) == ["velocity-limit"]
    slow = 0.95 * VELOCITY_SLACK * lim.velocity * t
    assert beyond_limits(t, slow, np.zeros(100), lim) == []
    assert beyond_limits(t, calm, np.full(100, math.nan), lim) == ["torque-limit"]


def test_a_sweep_reads_a_faulted_run_as_data():
    """run_tracking called directly runs an infeasible reference to its end and records the
    faults (the latched reference-velocity fault, the physical limits passed) in the run's
    outcome: the caller decides; the position mode (its own interpolator limits the motion)
    has no fault bits and stays within A1's limits, lagging instead."""
    sine = Sinusoid(1.2, 0.5, phase=-math.pi / 2, offset=1.2, start=0.2, duration=1.2)
    cfg = JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.off())
    res = run_tracking(["pd", "position-mode"], sine, cfg, settle=0.1)
    pd = res.run("pd")
    assert pd.outcome[0] == "reference-velocity-limit"
    assert pd.metrics.faults == 4
    assert "position-mode" not in res.faulted_runs()
    assert res.run("position-mode").metrics.max_error > 0.5  # rad: it could not follow
    assert res.summary()["faulted"]["pd"][0] == "reference-velocity-limit"


def test_a7s_command_is_clamped_at_its_own_limit_on_both_paths():
    """pd on sim-A7 with A7's data-sheet limits (40 N m) asked for a large step: the Python law
    and the native core clamp it at 40 N m, bit for bit, cycle for cycle."""
    core = pytest.importorskip("lbrtrack._core")
    from lbrtrack.native.build import controller_config

    lim = IIWA14_LIMITS[6]
    ctrl = make_controller("pd", ARM_PARAMS[6], ControllerSettings(limits=lim))
    assert ctrl.limits.torque == 40.0
    native = core.Controller(controller_config(ctrl))
    state = ctrl.new_state()
    ref = Reference()
    out = []
    for k in range(300):
        ref.set(0.5 if k >= 10 else 0.0)
        a = ctrl.step(state, k * 1e-3, 0.0, 0.0, ref)
        b = native.step(k * 1e-3, 0.0, 0.0, ref.pos, ref.vel, ref.acc, ref.jerk, ref.snap)
        assert a == b, k
        out.append(a)
    assert max(abs(v) for v in out) == 40.0
