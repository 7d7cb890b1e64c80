"""Live ``run`` sessions against the lockstep emulator (real UDP on 127.0.0.1)."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.cli.main import main
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.runtime import Reference
from lbrtrack.control.runtime.watchdog import WatchdogConfig
from lbrtrack.emulator import default_joint_configs
from lbrtrack.emulator.faults import FaultConfig
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.runner import run_controller
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.harness.emulated import EMULATED, default_emulator
from lbrtrack.live import (
    LinkSettings,
    build_controllers,
    run_excitation_session,
    run_tracking_session,
)
from lbrtrack.live.verdict import session_failures
from lbrtrack.model import PAPER_A1
from lbrtrack.recording import read_log
from lbrtrack.simulation import ARM_PARAMS
from lbrtrack.trajectories import AccelSquareWave, MinimumJerk, Sinusoid, Trajectory

MOVE = MinimumJerk(0.0, 0.5, 1.5, start=0.2)
#: The in-process lockstep emulator with no wall-clock gap detection: robot time waits for the
#: client, so a process stalled on a loaded machine is no gap (a real one shows in the counter).
LOCKSTEP = LinkSettings(gap_timeout_s=30.0, harness=EMULATED)
EMULATED_LINK = LinkSettings(harness=EMULATED)


def test_fsf_tracks_minimum_jerk_on_the_emulated_a1() -> None:
    result = run_tracking_session("fsf", MOVE, link=LOCKSTEP, handle_sigint=False)
    s = result.as_dict()
    assert s["ended"] == "done" and s["faults"] == [] and s["faults_other_joints"] == []
    assert s["emulator"]["rejected"] == 0 and s["emulator"]["safety_stops"] == 0
    # a clean lockstep session: nothing lost (the emulator's wait for a reply the client never
    # sends once it has ended is no lost cycle), and only the two resyncs every session has
    assert s["emulator"]["lost_cycles"] == 0 and s["missed"] == 0
    assert s["emulator"]["replies_on_time"] == s["emulator"]["cycles"] == s["cycles"]
    assert s["resyncs"] == 2
    assert s["resync_reasons"] == {"start": 1, "commanding": 1, "gaps": 0}
    assert s["truth_alignment"] == 1.0  # every row's theta_m is the emulator's sensed value
    active = result.active
    assert abs(result.log.t[active][-1] - result.log.t[active][0] - (MOVE.duration + 0.5)) < 2e-3
    # The emulator's A1 is the simulator's joint and FRI adds no dynamics (message k carries
    # the state after k periods, the reply acts over the next one: the offline loop's timing),
    # so the TRUE link error must be the offline simulation's of the same controller ...
    ctrl = build_controllers("fsf", ARM_PARAMS)[0]
    offline = run_controller(ctrl, MOVE, default_joint_configs()[0], seed=0)
    e_off = np.max(np.abs(offline.theta_l_des - offline.theta_l_true))
    e_live = s["tracking_error_true"]["max"]
    assert e_live == pytest.approx(e_off, rel=0.02)
    # The default design (filter-aware, poles at 9.5/9/7.5/7 Hz) tracks like the PD: 4.97 mrad.
    assert e_live < 5.5e-3
    # The summary's gains are those of the controller that ran: the default design's.
    assert s["gains"] == fsf_design(PAPER_A1).gains.as_dict()
    assert s["design"] is None
    # The whole move happened on the link: the truth ends 0.5 rad from where it started.
    theta = result.log.column("theta_l_true")[active]
    assert theta[-1] - theta[0] == pytest.approx(0.5, abs=3e-3)
    # A2-A7 held where they were: their true link angles are not logged, but their faults are
    # none and A1's command stayed within the guard (what was logged is what was sent).
    assert np.max(np.abs(np.diff(result.log.tau_d[active]))) <= 2000.0 * 1e-3 + 1e-9


def test_a_design_handed_to_the_session_is_the_one_that_runs() -> None:
    # the stiffer ideal-derivative placement (a 52 Hz pair, 7.0 and 3.4 Hz with the filter)
    ideal = fsf_design(PAPER_A1, derivative_cutoff_hz=None)
    s = run_tracking_session(
        "fsf", MOVE, handle_sigint=False, design=ideal, link=EMULATED_LINK
    ).as_dict()
    assert s["ended"] == "done" and s["faults"] == []
    assert s["gains"] == ideal.gains.as_dict()  # read back from the A1 controller, bit for bit
    assert s["design"]["derivative_cutoff_hz"] is None
    assert s["design"]["poles_hz"] == [9.5, 9.0, 7.5, 7.0]
    # ... and stays below the built-in position mode's 3 mrad (paper, Sec. V).
    assert s["tracking_error_true"]["max"] < 3e-3
    with pytest.raises(ParameterError, match="applies to"):
        run_tracking_session("pd", MOVE, handle_sigint=False, design=ideal, link=EMULATED_LINK)


def test_position_mode_through_fri_is_the_baseline_fsf_beats() -> None:
    """The built-in position mode on the paper's square wave (Sec. V: 0.003 rad)."""
    square = AccelSquareWave(1.2, 0.5, start=0.2)
    pos = run_tracking_session(
        "position-mode", square, link=LOCKSTEP, handle_sigint=False
    ).as_dict()
    assert pos["ended"] == "done" and pos["emulator"]["rejected"] == 0
    offline = run_controller("position-mode", square, default_joint_configs()[0], seed=0)
    e_off = np.max(np.abs(offline.theta_l_des - offline.theta_l_true))
    assert pos["tracking_error_true"]["max"] == pytest.approx(e_off, rel=0.02)
    assert 2e-3 < pos["tracking_error_true"]["max"] < 5e-3  # the paper's 0.003 rad, in order
    assert pos["peak_tau_d"] == 0.0  # nothing commanded in torque
    ideal = fsf_design(PAPER_A1, derivative_cutoff_hz=None)
    fsf = run_tracking_session(
        "fsf", square, link=LOCKSTEP, handle_sigint=False, design=ideal
    ).as_dict()
    # the ideal-derivative FSF's link error is below the position mode's (docs/controllers.md)
    assert fsf["tracking_error_true"]["max"] < 0.6 * pos["tracking_error_true"]["max"]


def test_reanchoring_after_a_gap_does_not_jump() -> None:
    """The client stalls 1 s mid-move; the emulator misses cycles (holding the last
    command), the client resyncs on the silence and re-anchors at the eq. 3 estimate.

    The lockstep timeout (0.4 s) is the only wall-clock element: it ends the cycles the stalled
    client does not answer (1.6 s: about four). A loaded machine can still stall a reply past
    it now and then (at 0.2 s it added a resync once in a loaded run): such an extra gap is
    allowed, and the checks are made at the stall's gap."""
    stalled = []

    def stall(client) -> None:
        if not stalled and client.elapsed > 0.9:
            stalled.append(client.t)
            time.sleep(1.6)

    template = replace(default_emulator(), lockstep_timeout_s=0.4)
    link = LinkSettings(emulator=template, harness=EMULATED)
    result = run_tracking_session("fsf", MOVE, link=link, on_cycle=stall, handle_sigint=False)
    s = result.as_dict()
    assert stalled and s["ended"] == "done" and s["faults"] == []
    assert s["emulator"]["lost_cycles"] >= 3 and s["emulator"]["safety_stops"] == 0
    assert s["resyncs"] >= 3 and s["anchors"] >= 2  # start, COMMANDING, the gap
    assert s["resync_reasons"]["gaps"] == s["resyncs"] - 2 >= 1
    log = result.log
    t = log.t
    gaps = np.flatnonzero(np.diff(t) > 2.5e-3) + 1
    k = int(gaps[np.argmin(np.abs(t[gaps - 1] - stalled[0]))])  # first row after the stall
    missed = round((t[k] - t[k - 1]) / 1e-3) - 1
    assert missed >= 3
    des, est = log.column("theta_l_des"), log.column("theta_l_est")
    # a counter jump is confirmed only by the samples after it: the jump's sample and the
    # next are held (the last command repeated, logged with theta_l_des = theta_l_est)
    pre = k - 1  # the last row before the gap
    held = 0
    while des[k] == est[k] and held < 2:
        assert log.tau_d[k] == log.tau_d[k - 1]
        k += 1
        held += 1
    assert held == 2
    # the desired position is re-anchored at the measured link estimate plus the tracking
    # error the controller was correcting before the gap (its Cp term continues) ...
    e_prev = des[pre] - est[pre]
    assert des[k] - est[k] == pytest.approx(e_prev, abs=1e-12)
    assert abs(log.column("blend")[k]) > 0.0
    # ... and the blend back onto the trajectory has decayed 0.6 s later (up to a later gap a
    # loaded machine may add, which re-anchors again)
    later = gaps[gaps > k]
    end = int(later[0]) if later.size else len(t)
    assert end <= k + 600 or np.all(log.column("blend")[k + 600 : end] == 0.0)
    # no jump in tau_d: the command continues from the torque the robot held during the gap.
    # Over the next 20 ms it stays closer to it than the step a re-anchor without the carried
    # error would cause (Cp |e_prev|), and far below what restarting the velocity filter at
    # zero on the moving joint would demand (Cd |omega|).
    ctrl = build_controllers("fsf", ARM_PARAMS)[0]
    omega = (est[k] - est[k - 1]) / (t[k] - t[k - 1])
    deviation = np.max(np.abs(log.tau_d[k : k + 20] - log.tau_d[k - 1]))
    assert deviation < ctrl.Cp * abs(e_prev)
    assert deviation < 0.1 * ctrl.Cd * abs(omega)
    rate = GuardLimits().max_torque_rate[0]
    assert np.max(np.abs(np.diff(log.tau_d[k - 1 : k + 200]))) <= rate * 1e-3 + 1e-9
    # the move still ends where it should (the blend rejoined the trajectory)
    theta = log.column("theta_l_true")[result.active]
    assert theta[-1] - theta[0] == pytest.approx(0.5, abs=3e-3)
    # measured 5.56 mrad with the default (filter-aware) design; 4.97 mrad without the gap
    assert s["tracking_error_true"]["max"] < 6.5e-3


class _BreaksAt(Trajectory):
    """A minimum-jerk move whose reference turns NaN at ``t_bad`` (a corrupt trajectory)."""

    def __init__(self, t_bad: float) -> None:
        self.inner = MOVE
        self.t_bad = t_bad
        self.duration = MOVE.duration

    def sample(self, t: float, ref: Reference) -> Reference:
        self.inner.sample(t, ref)
        if t >= self.t_bad:
            ref.pos = math.nan
        return ref

    def describe(self) -> dict[str, object]:
        return {"kind": "breaks"}


def test_nan_reference_latches_a_fault_and_holds() -> None:
    # the controller's own hold (the watchdog, which would end commanding, told to let it be)
    result = run_tracking_session(
        "fsf",
        _BreaksAt(0.8),
        link=LOCKSTEP,
        handle_sigint=False,
        watchdog=WatchdogConfig(trip_on_fault=False),
    )
    s = result.as_dict()
    assert s["faults"] == ["reference-nonfinite"] and s["client_errors"] == 0
    log = result.log
    active = result.active
    fault = log.column("fault")[active]
    first = int(np.flatnonzero(fault)[0])
    des = log.column("theta_l_des")[active]
    # holding: the desired position is frozen at the estimate at the fault ...
    assert np.all(des[first:] == des[first])
    assert des[first] == pytest.approx(log.column("theta_l_est")[active][first], abs=1e-12)
    # ... and the link comes to rest near it (true velocity at the end below 5 mrad/s)
    assert abs(log.column("omega_l_true")[active][-1]) < 5e-3
    assert np.all(np.isfinite(log.tau_d))


@pytest.mark.parametrize("native", [False, True], ids=["python", "native"])
def test_nan_reference_ends_commanding_by_default(native: bool) -> None:
    """The watchdog ends commanding on the latched fault: the loop stops replying that cycle."""
    if native:
        pytest.importorskip("lbrtrack._core")
    result = run_tracking_session(
        "fsf", _BreaksAt(0.8), link=LOCKSTEP, handle_sigint=False, native=native
    )
    s = result.as_dict()
    assert s["ended"] == "watchdog"
    assert s["watchdog"]["reason"] == "controller-fault" and s["watchdog"]["trips"] == 1
    active = result.active
    t = result.log.t[active]
    assert t[-1] - t[0] == pytest.approx(0.8, abs=2e-3)  # no command after the fault's cycle
    assert session_failures(result.summary)


def test_run_cli_writes_a_readable_log(tmp_path, capsys) -> None:
    path = tmp_path / "run.csv"
    code = main(
        [
            "run",
            "--emulate",
            "--controller",
            "pd",
            "--trajectory",
            "minimum-jerk",
            "--amplitude",
            "0.3",
            "--move-time",
            "1.0",
            "--log",
            str(path),
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["ended"] == "done" and out["controller"] == "pd"
    log = read_log(path)  # uniform robot time: the default tolerance passes
    assert {"theta_l_true", "theta_l_des", "theta_l_est", "fault", "state"} <= set(log.columns)
    assert log.metadata["controller"] == "pd"
    assert out["tracking_error_true"]["max"] < 6e-3  # PD: the paper's 5.5 mrad class


def test_run_cli_exits_1_when_the_tracking_error_passes_its_bound(capsys) -> None:
    """PD with its own inertial feedforward: 5.5 mrad on a 0.3 rad move against a 2 mrad bound:
    commanding ends, exit 1."""
    args = ["run", "--emulate", "--controller", "pd", "--feedforward", "law", "--trajectory",
            "minimum-jerk", "--amplitude", "0.3", "--move-time", "1.0", "--json"]  # fmt: skip
    code = main([*args, "--error-bound", "0.002"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["ended"] == "watchdog"
    assert out["watchdog"]["reason"] == "tracking-error" and out["watchdog"]["value"] > 0.002
    assert out["watchdog"]["error_bound"] == 0.002
    assert any(f.startswith("watchdog tripped (tracking-error") for f in out["failures"])
    assert out["active_s"] < 1.0  # no command after the trip
    assert main([*args, "--saturation-time", "-1"]) == 2


def test_run_cli_rejects_bad_arguments(capsys) -> None:
    assert main(["run", "--trajectory", "sinusoid"]) == 2  # neither --robot nor --emulate
    assert "--robot" in capsys.readouterr().err
    assert main(["run", "--emulate", "--trajectory", "zigzag"]) == 2
    assert "zigzag" in capsys.readouterr().err
    assert main(["run", "--robot", "host:notaport", "--trajectory", "sinusoid"]) == 2


def test_excitation_through_fri_matches_the_simulator_experiment(tmp_path) -> None:
    """The same chirp on the emulator (FRI) and on the simulator gives the same motion."""
    from lbrtrack.identification.excitation import (
        ChirpSpec,
        SafetyBounds,
        SimulatorConnection,
        WeakPositionLoop,
        run_experiment,
    )
    from lbrtrack.simulation import JointSimulator

    chirp = ChirpSpec(f0_hz=1.0, f1_hz=40.0, duration=1.0, amplitude=20.0, repeats=2)
    excitation = chirp.signal(1e-3)
    loop, bounds = WeakPositionLoop(), SafetyBounds()
    log = run_excitation_session(
        excitation, bounds=bounds, loop=loop, link=LOCKSTEP, handle_sigint=False
    )
    assert log.metadata["completed"] == "yes" and len(log) == excitation.size
    sim = JointSimulator(default_joint_configs()[0], seed=0)
    sim.reset()
    offline = run_experiment(SimulatorConnection(sim), excitation, bounds=bounds, loop=loop)
    ref = offline.columns
    assert np.array_equal(log.columns["tau_exc"], ref["tau_exc"])
    # same physics: the motor motion agrees to the sensor's resolution, the torque to its noise
    assert np.max(np.abs(log.theta_m - ref["theta_m"])) < 1e-4
    assert np.corrcoef(log.tau_J, ref["tau_J"])[0, 1] > 0.999
    path = tmp_path / "chirp.csv"
    args = ["excite", "chirp", "--robot", "emulator", "--duration", "2", "--period", "1"]
    code = main([*args, "-o", str(path)])
    assert code == 0 and read_log(path).metadata["robot"].startswith("emulator")


def test_reentry_after_an_emulator_restart_starts_from_rest_without_a_torque_step() -> None:
    """The emulator restarts while A1 moves at 0.94 rad/s: the desired motion restarts at the
    arm's state and blends into the trajectory. Before the velocity blend the re-entry
    asked the trajectory's velocity of an arm at rest: 176 N m (the limit) and 177 mrad.
    Measured with the filter-aware design (Cp 2086); the stiffer default answers the spring's
    ringing with more torque (next test)."""
    # the first message after the restart runs the counter backwards: the client waits for the
    # next one before trusting it and does not answer, and the lockstep emulator waits for that
    # answer up to its timeout (0.2 s here, to keep the test short; the session's silence limit
    # is always longer than the emulator's wait)
    emu = default_emulator(
        faults=FaultConfig(restart_at_cycles=(1800,)), rearm=True, lockstep_timeout_s=0.2
    )
    r = run_tracking_session(
        "fsf",
        Sinusoid(0.3, 0.5, phase=math.pi / 2, start=0.2),
        link=LinkSettings(emulator=emu, harness=EMULATED),
        duration=5.0,
        controller_options={"design_method": "filter-aware"},
    )
    a = r.active
    rows = np.flatnonzero(a)
    reentry = rows[np.flatnonzero(np.diff(rows) > 1)[0] + 1]
    tau = r.log.tau_d
    after = slice(reentry, reentry + 1500)
    assert np.max(np.abs(tau[after])) < 120.0  # 176 N m before
    # the emulator's stop (braking ramp, then brake) leaves the spring loaded at re-entry
    # (|tau_J| about 40 N m; the previous hold left about 95; the normal tracking peak is about
    # 28 N m): the client never commands more than the larger of the two
    normal = np.max(np.abs(tau[rows[0] + 500 : reentry - 10]))
    ringing = np.max(np.abs(r.log.tau_J[reentry : reentry + 5]))
    assert ringing > normal
    assert np.max(np.abs(tau[after])) <= 1.05 * max(normal, ringing)
    assert np.sum(np.abs(np.diff(tau[after])) >= 9.99) == 0  # never at the slew limit
    err = (r.column("theta_l_des") - r.truth["theta_l_true"])[after]
    assert np.max(np.abs(err)) < 0.04  # 0.177 rad before
    # the desired motion starts at the arm's velocity (its mean rate across the 81 ms gap, as
    # the arm braked), not at the trajectory's 0.9 rad/s
    # (measured: 0.29 rad/s, the arm braking from 0.94 to 0.24 rad/s over the gap)
    w_des = r.log.column("omega_l_des")[reentry]
    assert abs(w_des - r.truth["omega_l_true"][reentry]) < 0.1
    assert abs(w_des) < 0.45


def test_the_default_design_recovers_after_an_emulator_restart() -> None:
    """The same restart with the default (sampled) design: the re-entry check of the design
    sweep (benchmarks/sweep_design.py): 1.2-1.5 s after re-entering commanding the link error
    is below 5 mrad, and the torque stays inside the guard's 176 N m (stiffer candidates ran
    into the limit and away, 0.44 rad)."""
    emu = default_emulator(
        faults=FaultConfig(restart_at_cycles=(1800,)), rearm=True, lockstep_timeout_s=0.2
    )
    r = run_tracking_session(
        "fsf",
        Sinusoid(0.3, 0.5, phase=math.pi / 2, start=0.2),
        link=LinkSettings(emulator=emu, harness=EMULATED),
        duration=5.0,
    )
    rows = np.flatnonzero(r.active)
    reentry = rows[np.flatnonzero(np.diff(rows) > 1)[0] + 1]
    err = r.column("theta_l_des") - r.truth["theta_l_true"]
    assert np.max(np.abs(err[reentry + 1200 : reentry + 1500])) < 5e-3
    assert np.max(np.abs(r.log.tau_d[reentry : reentry + 1500])) < 176.0
    assert r.as_dict()["faults"] == []


def test_a_stalled_process_is_no_gap_on_a_lockstep_link() -> None:
    """The lockstep robot waits for the reply (up to its 2 s timeout), so a 0.3 s stall of the
    client's process, longer than the 0.1 s silence that counts as a gap on a real link, must
    leave the run exactly as it is without the stall: no resync, no re-anchor, the same log."""
    stalled = []

    def stall(client) -> None:
        if not stalled and client.elapsed > 0.5:
            stalled.append(client.t)
            time.sleep(0.3)

    runs = [
        run_tracking_session("fsf", MOVE, on_cycle=hook, handle_sigint=False, link=EMULATED_LINK)
        for hook in (None, stall)
    ]
    assert stalled
    plain, stalled_run = (r.as_dict() for r in runs)
    assert stalled_run["resync_reasons"]["gaps"] == 0 and stalled_run["resyncs"] == plain["resyncs"]
    assert stalled_run["emulator"]["lost_cycles"] == 0
    assert np.array_equal(runs[0].log.tau_d, runs[1].log.tau_d)
