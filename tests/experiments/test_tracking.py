"""Sec. V on the simulator (default non-idealities): what Fig. 8 shows, as numbers.

One run of every controller on the paper-like acceleration square wave (1.2 rad/s^2, 0.5 s
half-period: the trajectory on which the simulated position mode has the paper's ~3 mrad error).
Where the simulator contradicts the paper, the paper's claim is kept as a strict xfail whose
reason gives the measured numbers and the physics; it turns into a failure the day it holds.
"""

import itertools
import json
import math

import numpy as np
import pytest

from lbrtrack.cli.main import main
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.gains import PAPER_PD
from lbrtrack.control.sampled import sampled_loop_gain
from lbrtrack.experiments import EXPERIMENT_CONTROLLERS, run_tracking
from lbrtrack.model import PAPER_A1
from lbrtrack.recording import read_log
from lbrtrack.simulation import JointSimConfig, NonIdealities
from lbrtrack.trajectories import AccelSquareWave

PAPER_CONTROLLERS = ("pd", "pd-stiffness", "fsf", "fsf-aggressive")


def _wave():
    return AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)


@pytest.fixture(scope="module")
def runs():
    result = run_tracking(list(EXPERIMENT_CONTROLLERS), _wave(), JointSimConfig())
    return {r.name: r.metrics for r in result.runs}


@pytest.fixture(scope="module")
def ideal_placement():
    """The FSF placed for ideal derivatives (the paper's placement, no longer the default)."""
    result = run_tracking(["fsf"], _wave(), JointSimConfig(), design_cutoff_hz=None)
    return result.runs[0].metrics


@pytest.fixture(scope="module")
def filter_aware():
    """The FSF laws with the filter-aware placement of the paper's poles (the previous default)."""
    names = ["fsf", "fsf-aggressive", "model-based"]
    result = run_tracking(names, _wave(), JointSimConfig(), design_method="filter-aware")
    return {r.name: r.metrics for r in result.runs}


@pytest.fixture(scope="module")
def runs_without_ripple():
    cfg = JointSimConfig(nonideal=NonIdealities.paper().without("ripple"))
    result = run_tracking(["pd", "fsf"], _wave(), cfg)
    return {r.name: r.metrics for r in result.runs}


def test_every_run_is_fault_free_and_within_the_torque_limit(runs):
    for name, m in runs.items():
        assert m.faults == 0, name
        assert m.peak_torque < 320.0
        assert math.isfinite(m.max_error)


def test_pd_excites_the_22hz_mode_through_the_ripple(runs, runs_without_ripple):
    pd, quiet = runs["pd"], runs_without_ripple["pd"]
    assert 18.0 <= pd.velocity_oscillation_hz <= 28.0
    assert pd.velocity_oscillation > 1.5 * quiet.velocity_oscillation
    assert pd.torque_ripple > 1.5 * quiet.torque_ripple


def test_fsf_damps_the_motor_velocity_oscillation(runs, ideal_placement, filter_aware):
    # default (sampled design, 5@0.65 120@0.6 Hz): 3.19 vs PD 4.56 mrad/s (0.70x); filter-aware
    # placement of the paper's poles: 4.03 (0.88x); the ideal-derivative placement: 0.64x
    assert runs["fsf"].velocity_oscillation < 0.75 * runs["pd"].velocity_oscillation
    assert filter_aware["fsf"].velocity_oscillation < 0.92 * runs["pd"].velocity_oscillation
    assert ideal_placement.velocity_oscillation < 0.75 * runs["pd"].velocity_oscillation


def test_no_fsf_law_oscillates_more_than_with_the_filter_aware_design(runs, filter_aware):
    # the sweep's band cap (benchmarks/sweep_design.py): each law's 15-32 Hz band velocity at
    # most that of the previous (filter-aware) design: fsf 3.19 <= 4.03, fsf-aggressive
    # 3.76 <= 4.29, model-based 3.32 <= 4.30 mrad/s
    for name in ("fsf", "fsf-aggressive", "model-based"):
        assert runs[name].velocity_oscillation <= filter_aware[name].velocity_oscillation, name


def _complementary_sensitivity(gains, f_hz: float) -> float:
    loop = sampled_loop_gain(PAPER_A1, gains, delay_samples=1, derivative_cutoff_hz=50.0)
    z = np.exp(2j * math.pi * f_hz * loop.dt)
    n = loop.A.shape[0]
    L = (loop.C @ np.linalg.solve(z * np.eye(n) - loop.A, loop.B) + loop.D)[0, 0]
    return abs(L / (1.0 + L))


def test_commanded_ripple_follows_the_input_complementary_sensitivity(
    runs, runs_without_ripple, filter_aware
):
    """A motor-side ripple d reaches the command as -T d, T = L/(1+L): the FSF/PD ratio of the
    ripple-induced band torque matches |T_fsf|/|T_pd| at 22 Hz (1-sample sensor delay), for the
    filter-aware FSF. For the swept default the 22 Hz ratio does not predict it (measured 0.83,
    |T| ratio 1.27): the ripple sweeps the band and the default's |T| is not that of 22 Hz."""
    cfg = JointSimConfig(nonideal=NonIdealities.paper().without("ripple"))
    quiet = run_tracking(["fsf"], _wave(), cfg, design_method="filter-aware").runs[0].metrics

    def part(on, off):
        return math.sqrt(on.torque_ripple**2 - off.torque_ripple**2)

    measured = part(filter_aware["fsf"], quiet) / part(runs["pd"], runs_without_ripple["pd"])
    fsf = fsf_design(PAPER_A1, method="filter-aware").gains
    predicted = _complementary_sensitivity(fsf, 22.0) / _complementary_sensitivity(PAPER_PD, 22.0)
    assert predicted > 1.0
    assert measured == pytest.approx(predicted, rel=0.3)


@pytest.mark.xfail(
    strict=True,
    reason="paper claim not reproduced: on the simulated Table I joint with a motor-side ripple "
    "the FSF's 15-32 Hz command ripple is ~1.15x the PD's, not <= 1/3 (|T| at 22 Hz: FSF 0.84, "
    "PD 0.67); it needs a lightly damped (zeta < ~0.2) 22 Hz PD mode, the model gives 0.64-0.75",
)
def test_paper_claim_fsf_torque_ripple_at_most_a_third_of_pd(runs):
    assert runs["fsf"].torque_ripple <= runs["pd"].torque_ripple / 3.0


def test_aggressive_fsf_commands_more_ripple_than_fsf(filter_aware):
    # the paper's pole sets (filter-aware)
    assert filter_aware["fsf-aggressive"].torque_ripple > filter_aware["fsf"].torque_ripple


def test_paper_claim_aggressive_fsf_brings_the_oscillation_back(runs, filter_aware):
    # reproduced with the filter-aware placement (4.29 vs PD 4.56 mrad/s); with the
    # ideal-derivative placement it stayed at the FSF's level (~0.6x PD's)
    agg = filter_aware["fsf-aggressive"]
    assert agg.velocity_oscillation >= 0.8 * runs["pd"].velocity_oscillation


def test_fsf_link_error_against_pd_and_position_mode(runs, ideal_placement, filter_aware):
    pm = runs["position-mode"]
    assert 0.002 < pm.max_error < 0.005  # the paper's ~0.003 rad reference
    # each law's own feedforward: the default design (the sweep's winner, sampled loop) fsf
    # 1.079, model-based 0.767 and the aggressive design 0.502 mrad against the position
    # mode's 3.75 (0.288x, 0.205x, 0.134x)
    assert runs["fsf"].max_error <= 0.33 * pm.max_error
    assert runs["model-based"].max_error < 0.21 * pm.max_error
    assert runs["model-based"].max_error < runs["fsf"].max_error
    assert runs["fsf-aggressive"].max_error <= 0.25 * pm.max_error  # the goal, met
    assert runs["fsf-aggressive"].max_error == pytest.approx(0.502e-3, rel=0.05)
    assert runs["fsf-aggressive"].max_error < 0.5 * runs["fsf"].max_error
    # the filter-aware placement of the paper's poles performs like the PD with stiffness
    # feedforward (Sec. V.C "approximately equals the original PD"): 4.53 vs 4.54 mrad
    assert filter_aware["fsf"].max_error == pytest.approx(runs["pd-stiffness"].max_error, rel=0.05)
    assert filter_aware["fsf"].max_error < runs["pd"].max_error
    # the stiffer ideal-derivative placement halves position mode's error (1.66 mrad)
    assert ideal_placement.max_error <= 0.5 * pm.max_error


def test_goals_with_the_experiment_defaults(capsys):
    """``lbrtrack experiment tracking`` as shipped (the per-law defaults, the gearing ripple
    identified from a simulated ramp and cancelled): fsf 0.695, fsf-aggressive 0.526,
    model-based 0.453 mrad against the position mode's 3.749 (0.185x, 0.140x, 0.121x; goals
    0.33x, 0.25x, 0.2x); every law's row its own (pd 5.53, pd-stiffness 4.53 mrad: the paper's
    laws), the order model-based < fsf-aggressive < fsf < position mode < pd-stiffness < pd
    with at least 10 % between neighbours, and no law's 15-32 Hz band velocity above its value
    when the sampled-loop work began (each law's own feedforward, the filter-aware design: pd
    4.564, pd-stiffness 4.912, fsf 4.032, fsf-aggressive 4.286, model-based 4.304 mrad/s;
    measured 2.58, 2.93, 2.59, 2.97, 3.32)."""
    assert main(["experiment", "tracking", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feedforward"] == "per-law" and out["ripple_compensation"] == "feedforward"
    assert out["law_feedforward"] == {
        "pd": "inertial",
        "pd-stiffness": "inertial",
        "fsf": "model-following",
        "fsf-aggressive": "model",
        "model-based": "model",
    }
    c = out["controllers"]
    pm = c["position-mode"]["max_error"]
    for name, goal in (("fsf", 0.33), ("fsf-aggressive", 0.25), ("model-based", 0.2)):
        assert c[name]["max_error"] <= goal * pm, name
        assert c[name]["faults"] == 0
    # no law latched a fault, tripped the watchdog or passed A1's limits: the run is clean
    assert out["faulted"] == {} and all(c[n]["outcome"] == [] for n in c)
    assert out["limits"]["torque"] == 320.0 and out["demand"]["velocity"] == pytest.approx(0.6)
    assert c["model-based"]["max_error"] / pm == pytest.approx(0.121, abs=0.006)
    assert c["fsf"]["max_error"] / pm == pytest.approx(0.185, abs=0.006)
    order = ("model-based", "fsf-aggressive", "fsf", "position-mode", "pd-stiffness", "pd")
    for better, worse in itertools.pairwise(order):
        assert c[better]["max_error"] < 0.9 * c[worse]["max_error"], (better, worse)
    before = {"pd": 4.564, "pd-stiffness": 4.912, "fsf": 4.032, "fsf-aggressive": 4.286}
    for name, cap in (before | {"model-based": 4.304}).items():
        assert c[name]["velocity_oscillation"] <= cap * 1e-3, name
    # fsf keeps the shared defaults' band velocity (model-following, 2.801 mrad/s before the
    # ripple was cancelled)
    assert c["fsf"]["velocity_oscillation"] <= 2.801e-3
    # the design each FSF law ran: the default (fsf), the aggressive one, the robust one
    assert c["fsf-aggressive"]["description"]["gains"]["Cp"] == pytest.approx(15266.3, rel=1e-4)
    assert c["fsf"]["description"]["gains"]["Cp"] == pytest.approx(6537.88, rel=1e-5)
    assert c["model-based"]["description"]["gains"]["Cp"] == pytest.approx(17486, rel=1e-3)
    loops = out["sampled_loops"]
    for name in ("fsf", "fsf-aggressive", "model-based"):
        loop = loops[name]
        assert loop["gain_margin_db"] >= 6.0 and loop["phase_margin_deg"] >= 35.0, name
        assert loop["delay_margin_samples"] >= 2.0, name


def test_the_shared_feedforward_defaults_stay_available(capsys):
    """``--feedforward model-following`` (the previous default, every law on one feedforward):
    the laws within 6 % of each other (pd 0.729, fsf 0.695, fsf-aggressive 0.689 mrad), pd and
    pd-stiffness identical, fsf and model-based identical: the reason for the per-law default."""
    assert main(["experiment", "tracking", "--feedforward", "model-following", "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["controllers"]
    errs = {n: c[n]["max_error"] for n in ("pd", "fsf", "fsf-aggressive", "model-based")}
    assert max(errs.values()) < 1.06 * min(errs.values())
    assert c["pd"]["max_error"] == c["pd-stiffness"]["max_error"]
    assert c["fsf"]["max_error"] == c["model-based"]["max_error"]
    assert c["model-based"]["max_error"] / c["position-mode"]["max_error"] == pytest.approx(
        0.185, abs=0.006
    )


def test_model_based_beats_every_paper_controller_at_equal_smoothness(runs, filter_aware):
    # the paper's controllers: the PDs and the FSFs with the paper's poles (filter-aware)
    mb = runs["model-based"]
    paper = {"pd": runs["pd"], "pd-stiffness": runs["pd-stiffness"]}
    paper |= {n: filter_aware[n] for n in ("fsf", "fsf-aggressive")}
    best = min(m.max_error for m in paper.values())
    assert mb.max_error < 0.9 * best
    assert mb.steady_state_error < 0.5 * min(m.steady_state_error for m in paper.values())
    assert mb.torque_ripple <= runs["fsf"].torque_ripple
    assert mb.velocity_oscillation <= 1.1 * runs["fsf"].velocity_oscillation


def test_the_sampled_default_commands_more_band_torque_than_the_filter_aware(runs, filter_aware):
    # the price of the stiffer default: it fights the ripple with more 15-32 Hz command
    # while its band velocity is lower (3.19 vs 4.03 mrad/s)
    assert runs["fsf"].torque_ripple > filter_aware["fsf"].torque_ripple
    assert runs["fsf"].velocity_oscillation < filter_aware["fsf"].velocity_oscillation


def test_cli_json_plot_and_logs(tmp_path, capsys):
    plot = tmp_path / "fig8.png"
    code = main(
        [
            "experiment",
            "tracking",
            "--controllers",
            "pd,model-based",
            "--amplitude",
            "1.2",
            "--half-period",
            "0.3",
            "--plot",
            str(plot),
            "-o",
            str(tmp_path),
            "--feedforward",
            "law",  # each law's own feedforward: the paper's ranking
            "--json",
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feedforward"] == "law"
    assert set(out["controllers"]) == {"pd", "model-based"}
    assert out["controllers"]["model-based"]["max_error"] < out["controllers"]["pd"]["max_error"]
    assert plot.stat().st_size > 10_000
    log = read_log(out["logs"]["pd"])
    assert {"theta_l_des", "theta_l_true", "theta_l_est"} <= set(log.columns)


def test_cli_rejects_unknown_controllers(capsys):
    assert main(["experiment", "tracking", "--controllers", "pd,lqr"]) == 2
    assert "lqr" in capsys.readouterr().err
