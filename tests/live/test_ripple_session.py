"""Ripple compensation on live FRI runs: the lockstep emulator (default non-idealities, ripple
on), FSF on the Fig. 8 wave, the native loop and the Python path.

Band figures are 15-32 Hz RMS over the motion (``lbrtrack.experiments.metrics.band_rms``).
"feedback ripple" is the command without the ripple feedforward (``tau_d + ripple_ff``): the
cancelling torque is itself a band command, so the total command ripple of a compensated run is
larger, by what it cancels (``docs/controllers.md``). The feedforward of each cycle is
recomputed from the logged ``theta_m`` with the Python law. The FSF runs the filter-aware named
design (the paper's poles; the figures characterise the compensation on that design).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from lbrtrack import native as native_core
from lbrtrack.cli.main import main
from lbrtrack.control.runtime import ControllerSettings, Reference, make_controller
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.metrics import DEFAULT_BAND_HZ, band_rms
from lbrtrack.experiments.ripple_compensation import identify_simulated_ripple
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live import LinkSettings, RunSettings, run_tracking_session
from lbrtrack.model import PAPER_A1
from lbrtrack.model.paramfile import write_param_file
from lbrtrack.simulation import JointSimConfig
from lbrtrack.trajectories import AccelSquareWave, SampledTrajectory
from tests.native.conftest import requires_core

WAVE = AccelSquareWave(1.2, 0.5, start=0.2)
#: The wave as a 1 ms table: both loops then read the same reference samples.
TABLE = SampledTrajectory.from_trajectory(WAVE, 1e-3, WAVE.duration + 0.5)
#: Lockstep emulator, gaps from the sequence counter only (no wall clock in the figures).
LOCKSTEP = LinkSettings(gap_timeout_s=30.0, harness=EMULATED)
#: The FSF design these figures were measured with.
PAPER_LIKE = {"design_method": "filter-aware"}
LOOPS = [pytest.param(True, id="native", marks=requires_core), pytest.param(False, id="python")]


@pytest.fixture(scope="module")
def ripple():
    """The ripple identified from a constant-torque ramp of the simulated joint."""
    return identify_simulated_ripple(JointSimConfig()).model


@pytest.fixture(scope="module")
def runs(ripple):
    """``runs[(native, mode)]`` -> SessionResult, fsf on the wave."""
    out = {}
    for native in (True, False):
        if native and native_core._core is None:
            continue
        for mode in ("none", "feedforward"):
            out[(native, mode)] = run_tracking_session(
                "fsf",
                TABLE,
                link=LOCKSTEP,
                ripple=ripple,
                ripple_compensation=mode,
                native=native,
                handle_sigint=False,
                controller_options=PAPER_LIKE,
            )
    return out


def _replayed_feedforward(cols: dict[str, np.ndarray], ripple) -> np.ndarray:
    """``ripple_ff`` of every active row, recomputed from the logged motor position."""
    ctrl = make_controller(
        "fsf",
        PAPER_A1,
        ControllerSettings(ripple=ripple, ripple_compensation="feedforward", **PAPER_LIKE),
    )
    state = ctrl.new_state()
    ref = Reference()
    act = cols["active"] > 0.5
    t0 = cols["t"][act][0]
    ff = []
    for t, q, tj, pos, vel in zip(
        cols["t"][act],
        cols["theta_m"][act],
        cols["tau_J"][act],
        cols["theta_l_des"][act],
        cols["omega_l_des"][act],
        strict=True,
    ):
        ctrl.step(state, t - t0, q, tj, ref.set(pos, vel))
        ff.append(state.ripple_ff)
    return np.asarray(ff)


def _band_figures(result, ripple, compensated: bool) -> dict[str, float]:
    """Band command, feedback command (N m) and true motor velocity (rad/s) over the motion."""
    cols = result.log.columns
    act = cols["active"] > 0.5
    t = cols["t"][act] - cols["t"][act][0]
    motion = (t >= WAVE.start) & (t <= WAVE.duration)
    tau = cols["tau_d"][act]
    ff = _replayed_feedforward(cols, ripple) if compensated else np.zeros_like(tau)
    omega = np.gradient(cols["theta_m_true"][act], 1e-3)
    return {
        "command": band_rms(tau, 1000.0, DEFAULT_BAND_HZ, motion),
        "feedback": band_rms(tau + ff, 1000.0, DEFAULT_BAND_HZ, motion),
        "cancelling": band_rms(ff, 1000.0, DEFAULT_BAND_HZ, motion),
        "velocity": band_rms(omega, 1000.0, DEFAULT_BAND_HZ, motion),
    }


@pytest.mark.parametrize("native", LOOPS)
def test_feedforward_cuts_the_feedback_ripple_and_the_band_velocity(runs, ripple, native):
    off = runs[(native, "none")]
    on = runs[(native, "feedforward")]
    for r in (off, on):
        assert r.as_dict()["ended"] == "done" and r.as_dict()["anchors"] == 1
        assert r.as_dict()["faults"] == [] and r.as_dict()["emulator"]["safety_stops"] == 0
    a = _band_figures(off, ripple, compensated=False)
    b = _band_figures(on, ripple, compensated=True)
    # measured: feedback ripple 0.199 vs 0.573 N m, band velocity 1.90 vs 4.26 mrad/s
    assert b["feedback"] <= 0.45 * a["command"]
    assert b["velocity"] <= 0.55 * a["velocity"]
    # the total command carries the cancelling torque (0.77 N m band): 0.80 vs 0.57 N m
    assert b["cancelling"] > 0.6
    assert a["command"] < b["command"] < a["command"] + b["cancelling"]
    # what ran is reported
    assert off.as_dict()["ripple_compensation"] == "none" and off.as_dict()["ripple"] is None
    assert on.as_dict()["ripple_compensation"] == "feedforward"
    assert on.as_dict()["ripple"] == ripple.as_dict()
    assert on.log.metadata["ripple_compensation"] == "feedforward"
    assert on.as_dict()["loop"] == ("native" if native else "python")


@requires_core
@pytest.mark.parametrize("mode", ["none", "feedforward"])
def test_native_and_python_commands_agree_with_the_ripple_on(runs, mode):
    nat = runs[(True, mode)].log.columns
    py = runs[(False, mode)].log.columns
    for name in ("t", "tau_d", "theta_m", "tau_J", "theta_l_des", "active"):
        np.testing.assert_array_equal(nat[name], py[name], err_msg=name)
    assert np.count_nonzero(nat["active"]) > 2500


def test_compensation_settings_are_checked(ripple):
    with pytest.raises(ParameterError, match=r"needs a 'ripple' model \(a \[ripple\] table\)"):
        RunSettings("fsf", WAVE, ripple_compensation="feedforward")
    with pytest.raises(ParameterError, match="'ripple_compensation' must be one of"):
        RunSettings("fsf", WAVE, ripple=ripple, ripple_compensation="notch")
    with pytest.raises(ParameterError, match="needs a torque controller"):
        RunSettings("position-mode", WAVE, ripple=ripple, ripple_compensation="spatial")
    with pytest.raises(ParameterError, match="'ripple' must be a RippleModel"):
        RunSettings("fsf", WAVE, ripple={"period": 0.02})


def test_cli_without_a_ripple_table_exits_2_naming_the_file(tmp_path, capsys):
    path = write_param_file(tmp_path / "a1.toml", PAPER_A1)
    for command in ("run", "track"):
        args = [command, "--emulate", "--params", str(path), "--ripple-compensation", "spatial"]
        assert main(args) == 2
        err = capsys.readouterr().err
        assert str(path) in err and "no [ripple] table" in err


def test_cli_run_reports_the_compensation_it_ran(tmp_path, capsys, ripple):
    path = write_param_file(tmp_path / "a1.toml", PAPER_A1, {"ripple": ripple.as_dict()})
    args = ["run", "--emulate", "--params", str(path), "--trajectory", "minimum-jerk"]
    args += ["--move-time", "0.5", "--amplitude", "0.2", "--ripple-compensation", "feedforward"]
    assert main([*args, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["ripple_compensation"] == "feedforward"
    assert summary["ripple"]["period"] == pytest.approx(ripple.period, rel=1e-12)
