"""Pushes on the simulated joint (every non-ideality, 2 N m/ms slew, 320 N m): each torque-mode
law recovers, on the Python reference and the native core's step alike; without the
rate-saturation-aware offset the same pushes start the sustained +-320 N m limit cycle."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.control.runtime import A1_LIMITS
from lbrtrack.core.reference import Reference
from lbrtrack.experiments import run_tracking
from lbrtrack.experiments.recovery import TORQUE_LAWS, push_probe, recovery_table
from lbrtrack.native import why_not
from lbrtrack.simulation import JointSimConfig, JointSimulator
from lbrtrack.simulation.disturbance import Push, PushSchedule
from lbrtrack.trajectories import AccelSquareWave

PROBES = [(150.0, 0.1), (300.0, 0.2)]


@pytest.mark.parametrize("native", [False, True], ids=["python", "native"])
@pytest.mark.parametrize("law", TORQUE_LAWS)
def test_every_law_recovers_from_the_probe_pushes_within_a_second(law, native):
    if native and why_not():
        pytest.skip(why_not())
    # the stiff aggressive design yields further and takes longer: 1.10 s after 300 N m x 200 ms
    limit = 1.2 if law == "fsf-aggressive" else 1.0
    for torque, duration in PROBES:
        p = push_probe(law, torque, duration, native=native)
        # back within 5 mrad of its path and the command below 60 N m, for good, within 1 s
        assert p.recovered_s is not None and p.recovered_s < limit, (torque, duration, p)
        assert not p.limit_cycle and p.final_torque_amplitude < 10.0
        assert p.peak_torque == pytest.approx(320.0) or torque < 320.0


@pytest.mark.skipif(bool(why_not()), reason="native core not built")
@pytest.mark.parametrize("law", ["pd", "fsf", "model-based"])
def test_the_native_step_recovers_exactly_as_the_python_law(law):
    a = push_probe(law, 200.0, 0.15)
    b = push_probe(law, 200.0, 0.15, native=True)
    assert a == b  # same recovery time, excursion and torques, to the bit


@pytest.mark.parametrize(
    ("law", "small"), [("fsf", 100.0), ("fsf-aggressive", 60.0), ("model-based", 100.0)]
)
def test_without_the_offset_the_probe_push_starts_the_full_torque_limit_cycle(law, small):
    p = push_probe(law, 150.0, 0.1, recovery=False)
    assert p.recovered_s is None and p.limit_cycle
    assert p.max_error > 1.5  # about +-2 rad
    assert push_probe(law, small, 0.1, recovery=False).recovered_s < 0.5  # small ones recover
    if law == "fsf-aggressive":  # the stiffer literal law winds up from 100 N m x 50 ms on
        assert push_probe(law, 100.0, 0.05, recovery=False).limit_cycle


def test_the_limit_cycle_is_bang_bang_through_the_slew_limit():
    """FSF (the filter-aware design this was measured with) without the offset after
    150 N m x 100 ms: the command sits at +-320 N m and slews between at the drive's 2 N m/ms
    (320 ms per reversal), half the time each; the link swings +-2.05 rad at up to 10.4 rad/s,
    a period of 1.27 s, for good."""
    from lbrtrack.control.runtime import ControllerSettings, make_controller

    cfg = JointSimConfig()
    ctrl = make_controller(
        "fsf",
        cfg.observable_params(),
        ControllerSettings(
            limits=replace(A1_LIMITS, torque_rate=2000.0),
            recovery=False,
            design_method="filter-aware",
        ),
    )
    sim = JointSimulator(cfg, seed=0)
    sim.reset(0.0)
    st = ctrl.new_state()
    ref = Reference()
    push = PushSchedule((Push(150.0, 0.3, 0.1),))
    n = 6000
    tau = np.zeros(n)
    th = np.zeros(n)
    w = np.zeros(n)
    for k in range(n):
        tau[k] = ctrl.step(st, k * 1e-3, sim.theta_m, sim.tau_J, ref)
        sim.step(tau[k], push.torque(k * 1e-3))
        th[k] = sim.true_theta_l
        w[k] = sim.true_omega_l
    late = slice(3000, n)
    at_clamp = np.mean(np.abs(tau[late]) >= 320.0 - 1e-9)
    slewing = np.mean(np.abs(np.diff(tau[late])) >= 2.0 - 1e-9)
    assert at_clamp == pytest.approx(0.5, abs=0.03) and slewing == pytest.approx(0.5, abs=0.03)
    up = np.flatnonzero((tau[1:] >= 0.0) & (tau[:-1] < 0.0))
    period = np.mean(np.diff(up[up > 3000])) * 1e-3
    assert period == pytest.approx(1.27, abs=0.03)
    assert np.ptp(th[late]) / 2 == pytest.approx(2.05, abs=0.1)
    assert np.max(np.abs(w[late])) == pytest.approx(10.4, abs=0.3)


def test_the_recovery_table_names_cycles_and_times():
    grid = [[push_probe("fsf", T, 0.1, recovery=False) for _ in range(1)] for T in (60.0, 150.0)]
    table = recovery_table(grid)
    assert "| 60 | 0.07 s |" in table and "| 150 | cycle |" in table


def test_a_push_in_the_tracking_experiment_is_rejected_by_every_law():
    """The Sec. V square wave with a 150 N m x 100 ms push at 0.5 s (controllers at the drive's
    slew): every torque-mode law ends the run back on its path (final error below 5 mrad)."""
    wave = AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)
    result = run_tracking(
        list(TORQUE_LAWS),
        wave,
        JointSimConfig(),
        pushes=PushSchedule((Push(150.0, 0.5, 0.1),)),
        limits=replace(A1_LIMITS, torque_rate=2000.0),
    )
    for run in result.runs:
        err = np.abs(run.theta_l_des - run.theta_l_true)
        assert np.max(err) > 0.05, run.name  # the push moved it
        assert np.max(err[-300:]) < 5e-3, run.name
