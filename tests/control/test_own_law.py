"""A user's own law (OwnLaw, register_law) runs in the loop with the built-ins' log and limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from lbrtrack.control.gains import PAPER_PD
from lbrtrack.control.runtime import ControllerState, Reference, make_controller
from lbrtrack.control.runtime.own import OwnLaw, own_law_names, register_law, unregister_law
from lbrtrack.errors import ParameterError
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live import LinkSettings, run_tracking_session
from lbrtrack.model.params import PAPER_A1
from lbrtrack.recording import read_log
from lbrtrack.recording.mcap_log import read_mcap_extras
from lbrtrack.trajectories import MinimumJerk


@dataclass(frozen=True, kw_only=True)
class Eq11(OwnLaw):
    """The built-in ``pd`` (eq. 11) restated, gains scaled by Jc as build_controllers does."""

    cp: float = PAPER_PD.Cp
    cd: float = PAPER_PD.Cd
    name = "eq11"

    def law(self, state: ControllerState, ref: Reference) -> float:
        scale = self.params.Jc / PAPER_A1.Jc
        return (
            self.cp * scale * (ref.pos - state.theta_m_prev)
            + self.cd * scale * (ref.vel - state.omega_m)
            + self.params.Jl * ref.acc
        )


@dataclass(frozen=True, kw_only=True)
class Push(OwnLaw):
    """A constant torque: the common step's torque and slew limits act on it."""

    torque: float = 1e6

    def law(self, state: ControllerState, ref: Reference) -> float:
        return self.torque


@pytest.fixture()
def registered():
    register_law("eq11", Eq11)
    register_law("push", Push)
    yield
    unregister_law("eq11")
    unregister_law("push")


def test_a_restated_eq11_gives_the_built_in_pd_log_bit_for_bit(registered, tmp_path) -> None:
    move = MinimumJerk(0.0, 0.3, 0.6, start=0.1)
    runs = {}
    for name in ("pd", "eq11"):
        runs[name] = run_tracking_session(
            name,
            move,
            native=False,
            duration=0.8,
            log_path=tmp_path / f"{name}.mcap",
            link=LinkSettings(harness=EMULATED),
        )
    pd, own = runs["pd"], runs["eq11"]
    assert own.as_dict()["client_errors"] == 0 and own.as_dict()["faults"] == pd.as_dict()["faults"]
    for column in pd.log.columns:
        if column != "t_local":  # the local clock differs between runs
            np.testing.assert_array_equal(own.log.columns[column], pd.log.columns[column])
    assert own.as_dict()["tracking_error_true"] == pd.as_dict()["tracking_error_true"]
    assert own.as_dict()["gains"] == {"cp": PAPER_PD.Cp, "cd": PAPER_PD.Cd}
    log = read_log(tmp_path / "eq11.mcap")  # the MCAP log, its truth and provenance
    assert log.metadata["controller"] == "eq11" and "theta_l_true" in log.columns
    assert read_mcap_extras(tmp_path / "eq11.mcap")["controller"]["controller"] == "eq11"


def test_the_common_step_limits_a_law_that_asks_too_much(registered) -> None:
    ctrl = make_controller("push", PAPER_A1)
    state, ref = ctrl.new_state(), Reference()
    taus = [ctrl.step(state, k * 1e-3, 0.0, 0.0, ref) for k in range(400)]
    slew = ctrl.limits.torque_rate * 1e-3
    assert taus[0] == pytest.approx(slew)  # one slew step from 0
    assert max(taus) == ctrl.limits.torque  # then clamped at the torque limit
    ref.pos = math.nan  # a NaN reference latches the hold, the law sees the hold reference
    ctrl.step(state, 0.5, 0.0, 0.0, ref)
    assert state.fault != 0


def test_registration_is_checked() -> None:
    with pytest.raises(ParameterError, match="new non-empty string"):
        register_law("fsf", Eq11)
    with pytest.raises(ParameterError, match="OwnLaw subclass"):
        register_law("mine", object)  # type: ignore[arg-type]
    assert "mine" not in own_law_names()


LAW_FILE = '''
from dataclasses import dataclass

from lbrtrack.control.runtime.own import OwnLaw


@dataclass(frozen=True, kw_only=True)
class Hold(OwnLaw):
    """A stiff motor-side PD about the desired link position, gains scaled by Jc."""

    kp: float = 2000.0
    kd: float = 140.0
    name = "hold-law"

    def law(self, state, ref):
        scale = self.params.Jc / 1.03
        return self.kp * scale * (ref.pos - state.theta_m_prev) + self.kd * scale * (
            ref.vel - state.omega_m
        )
'''


def test_run_law_runs_a_users_file_with_the_log_and_summary(tmp_path, capsys) -> None:
    import json

    from lbrtrack.cli.main import main

    law = tmp_path / "my_law.py"
    law.write_text(LAW_FILE)
    out = tmp_path / "run.csv"
    argv = ["run", "--emulate", "--trajectory", "minimum-jerk", "--duration", "0.8"]
    try:
        code = main([*argv, "--law", f"{law}:Hold", "--log", str(out), "--json"])
    finally:
        unregister_law("hold-law")
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert summary["controller"] == "hold-law" and summary["loop"] == "python"
    assert summary["gains"] == {"kp": 2000.0, "kd": 140.0} and summary["client_errors"] == 0
    log = read_log(out)
    assert log.metadata["controller"] == "hold-law" and "--law" in log.metadata["command"]
    assert abs(summary["tracking_error_true"]["max"]) < 0.05  # rad: it tracked
    for bad, message in (
        (f"{tmp_path / 'none.py'}:Hold", "no file"),
        (f"{law}:Missing", "has no OwnLaw subclass 'Missing'"),
        (str(law), "expected FILE.py:CLASS"),
    ):
        assert main([*argv, "--law", bad]) == 2
        assert message in capsys.readouterr().err
