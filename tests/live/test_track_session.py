"""Live ``track`` sessions: the target pipeline in a thread, a lockstep emulator paced to the
wall clock.

A live target lives on the local (wall) clock, so how closely a paced session tracks depends on
whether the machine keeps the loop at 1 kHz. The paced tests check what does not depend on it
(the chain runs, statuses, logs, counters) always, and the figures that do only when the log
shows the loop kept pace (:func:`_pace_lag`); otherwise they skip that part and say why. The same
claims are checked in simulated time, where the outcome cannot depend on the load: the tracking
accuracy of the chain (synthetic hand, tracker latency, conditioner, FSF, emulated arm) and the
watchdog's hold (source and conditioner on the schedule of :mod:`lbrtrack.targets.lockstep`, the
conditioned target played to the lockstep emulator), and the whole live chain with lockstep
targets (``TargetSettings(lockstep=True)``: source and conditioner driven from the loop on robot
time, the join and the NaN hold on both loops).
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from lbrtrack.cli.main import main
from lbrtrack.control.fsf import fsf_design
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live import TARGET_CODES, LinkSettings, TargetSettings, run_tracking_session
from lbrtrack.live.status import StatusPrinter
from lbrtrack.model import PAPER_A1
from lbrtrack.recording import read_log
from lbrtrack.targets import A1PointingMapping, ConditioningConfig, TargetConditioner
from lbrtrack.targets.lockstep import condition_lockstep
from lbrtrack.targets.sources.csv_source import load_path_csv
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

RADIUS = 0.8
#: The lockstep emulator without wall-clock gap detection (as in test_run_session).
LOCKSTEP = LinkSettings(gap_timeout_s=30.0, harness=EMULATED)
EMULATED_LINK = LinkSettings(harness=EMULATED)
#: Lag of robot time behind the local clock (s) above which a paced run did not keep pace: at
#: the hand's speed (up to about 1 rad/s) 5 ms of lag is up to 4 mm at the tip.
MAX_PACE_LAG = 0.005


def _pace_lag(log) -> float:
    """The largest lag of robot time behind the local clock over the active rows of a paced run
    (s; the loop catches up after a stall, so the lag at the end says little)."""
    active = log.column("active") > 0.5
    t_local = log.column("t_local")[active]
    t_robot = log.t[active]
    return float(np.max((t_local - t_local[0]) - (t_robot - t_robot[0])))


def _require_pace(log) -> None:
    lag = _pace_lag(log)
    if lag > MAX_PACE_LAG:
        pytest.skip(
            f"the loop fell {lag * 1e3:.1f} ms behind the wall clock (loaded machine): the paced"
            " run's timing-dependent figures are not meaningful; the simulated-time test checks"
            " them"
        )


class ReachThenNaN:
    """A hand 0.9 m from the A1 axis that reaches 0.3 rad in azimuth (minimum jerk, 0.2-1.0 s),
    rests, and from ``t_nan`` on is reported as NaN (the tracker lost it)."""

    duration = 4.0

    def __init__(self, t_nan: float) -> None:
        self.t_nan = t_nan

    def positions(self, times: np.ndarray) -> np.ndarray:
        u = np.clip((times - 0.2) / 0.8, 0.0, 1.0)
        az = 0.3 * (10 * u**3 - 15 * u**4 + 6 * u**5)
        xyz = np.column_stack([0.9 * np.cos(az), 0.9 * np.sin(az), np.full(times.size, 0.3)])
        xyz[times >= self.t_nan] = np.nan
        return xyz


def test_track_cli_synthetic_hand_on_the_emulator(tmp_path, capsys, monkeypatch) -> None:
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)  # the status line is for a terminal
    path = tmp_path / "track.csv"
    code = main(
        [
            "track",
            "--emulate",
            "--source",
            "synthetic:0",
            "--duration",
            "2.5",
            "--log",
            str(path),
            "--design-cutoff-hz",
            "0",
            "--json",
        ]
    )
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert code == 0 and summary["ended"] == "done" and summary["faults"] == []
    # the ideal-derivative placement ran (the stiffer FSF; the default filter-aware one, with
    # its poles at 7-9.5 Hz, measured 24 mm here)
    assert summary["gains"] == fsf_design(PAPER_A1, derivative_cutoff_hz=None).gains.as_dict()
    # the status line: about 5 per second, with timing, quality, error and target status
    lines = [ln for ln in captured.err.replace("\r", "\n").splitlines() if ln.startswith("t ")]
    assert len(lines) >= 8
    assert all("resp" in ln and "err" in ln and "target" in ln for ln in lines)
    assert any("ACTIVE" in ln and "EXCELLENT" in ln for ln in lines)
    # the response time while commanding (not "resp -": the native loop's running totals)
    assert all("resp -" not in ln for ln in lines if "ACTIVE" in ln)
    log = read_log(path)  # paced lockstep: uniform robot time
    assert {"theta_l_true", "target", "t_local"} <= set(log.columns)
    stream = load_path_csv(tmp_path / "track.targets.csv")  # replayable target stream
    assert stream.times.size > 100  # 120 Hz hand for ~2.7 s
    assert summary["emulator"]["rejected"] == 0 and summary["emulator"]["safety_stops"] == 0
    # the conditioned target was tracked: the goal for the best controller at the tip is max
    # < 1 cm; this short run includes the start-up slew onto the hand
    _require_pace(log)
    assert summary["tip_error_true_m"]["max"] < 0.01


def test_synthetic_hand_conditioned_in_simulated_time_is_tracked_within_a_centimetre() -> None:
    # the chain of `track --source synthetic:0` with every clock simulated: the tracker's samples
    # and the conditioner on the lockstep schedule of :mod:`lbrtrack.targets.lockstep`, the
    # conditioned target played to the FSF controller on the lockstep emulator
    duration = 2.5
    hand = SyntheticHand(SyntheticHandConfig(seed=0, duration=duration + 5.0))
    source = PathSource(hand, latency=0.012, processing=0.004).start(0.0)
    mapping = A1PointingMapping(tip_radius=RADIUS)
    theta0 = float(hand.cylindrical(np.array([0.0]))[0, 0])
    conditioner = TargetConditioner(mapping, ConditioningConfig(), theta0=theta0)
    run = condition_lockstep(source.pending, conditioner, duration + 0.6)
    assert np.ptp(run.theta) > 0.5  # the hand sweeps, rad
    result = run_tracking_session(
        "fsf", run.as_trajectory(), duration=duration, link=LOCKSTEP, handle_sigint=False
    )
    s = result.as_dict()
    assert s["ended"] == "done" and s["faults"] == []
    assert s["emulator"]["rejected"] == 0 and s["emulator"]["safety_stops"] == 0
    # the goal for the best controller: the tip within 1 cm of the conditioned target
    e = s["tracking_error_true"]["max"]
    assert 2.0 * RADIUS * math.sin(0.5 * e) < 0.01


def _nan_hold_session(lockstep: bool, python: bool = False):
    """``ReachThenNaN`` tracked by FSF through the live target pipeline: paced (the pump on
    the wall clock) or with lockstep targets (source and conditioner on robot time)."""
    source = PathSource(ReachThenNaN(NAN_AT), rate_hz=120.0, latency=0.012)
    settings = TargetSettings(
        source=source, mapping=A1PointingMapping(tip_radius=RADIUS), lockstep=lockstep
    )
    out = io.StringIO()
    printer = StatusPrinter(out, tip_radius=RADIUS)
    result = run_tracking_session(
        "fsf", settings, duration=2.6, status=printer, handle_sigint=False,
        link=LOCKSTEP if lockstep else EMULATED_LINK, native=False if python else None,
    )  # fmt: skip
    return source, out, result


#: When the tracker loses the hand of :class:`ReachThenNaN` (s of its path).
NAN_AT = 1.4


def test_nan_target_holds_and_the_status_says_why() -> None:
    """Paced: what does not depend on the machine keeping pace always; the hold's figures
    when the log shows it kept pace (the lockstep test below checks them always)."""
    source, out, result = _nan_hold_session(lockstep=False)
    _check_nan_hold(source, out, result, paced=True)


@pytest.mark.parametrize("python", [False, True], ids=["native", "python"])
def test_nan_target_holds_with_lockstep_targets(python: bool) -> None:
    """The same chain and the same goals with every clock the robot's: the join from the arm
    at rest onto the moving hand, the hold after the dropout within 1e-4 rad (measured 28-30
    urad on both loops; before the join started at the target's acceleration: 1.8-2.0 mrad
    here, 0.45-4.5 mrad paced, as the hand stopped it swung 44 mrad below)."""
    source, out, result = _nan_hold_session(lockstep=True, python=python)
    assert result.as_dict()["loop"] == ("python" if python else "native")
    _check_nan_hold(source, out, result, paced=False)


def _check_nan_hold(source, out, result, *, paced: bool) -> None:
    t_nan = NAN_AT
    s = result.as_dict()
    assert s["ended"] == "done" and s["faults"] == []  # the NaN never reached the controller
    if paced:  # the status line is printed on the wall clock (a lockstep run may outrun it)
        assert "stale: nan rejected" in out.getvalue()
    assert s["target"]["counters"]["nan"] > 100  # every NaN sample was seen and rejected
    # the session log keeps everything up to the end; the stream keeps the NaN samples' verdicts
    assert result.log.column("state")[-1] == 4.0  # COMMANDING_ACTIVE to the last row
    results = [r for _, r in result.target_stream._rows]
    assert results.count("nan rejected") == s["target"]["counters"]["nan"]
    assert math.isfinite(s["tracking_error_true"]["max"])
    log = result.log
    if paced:
        _require_pace(log)
    active = result.active
    code = log.column("target")[active]
    des = log.column("theta_l_des")[active]
    t_local = log.column("t_local")[active]
    t_hand = t_local - source.t_start  # hand-path time of each row
    stale = code == TARGET_CODES["stale"]
    # tracking before the dropout, holding after the watchdog's 0.1 s (+ latency)
    assert not np.any(stale[t_hand < t_nan])
    assert np.all(stale[t_hand > t_nan + 0.2])
    held = des[t_hand > t_nan + 0.2]
    # the watchdog brings the target's residual rate to zero within the limits (a few tens of
    # urad here), then freezes it ...
    assert np.ptp(held) < 1e-4
    assert np.ptp(des[t_hand > t_nan + 0.6]) < 1e-12
    assert abs(held[0] - 0.3) < 2e-3  # ... where the hand was (it had come to rest at 0.3 rad)
    assert abs(log.column("omega_l_true")[active][-1]) < 5e-3  # the link is at rest
    assert abs(log.column("theta_l_true")[active][-1] - held[0]) < 2e-3


def test_nan_target_holds_in_simulated_time() -> None:
    # the claims of the paced test above with every clock simulated
    t_nan = 1.4
    source = PathSource(ReachThenNaN(t_nan), rate_hz=120.0, latency=0.012).start(0.0)
    conditioner = TargetConditioner(
        A1PointingMapping(tip_radius=RADIUS), ConditioningConfig(), theta0=0.0
    )
    run = condition_lockstep(source.pending, conditioner, 2.6)
    stale = np.array([status.startswith("stale") for status in run.status])
    # tracking from the first sample until the dropout, holding after the watchdog's 0.1 s
    assert not np.any(stale[(run.t > 0.05) & (run.t < t_nan)])
    assert np.all(stale[run.t > t_nan + 0.2])
    assert "stale: nan rejected" in run.status
    assert conditioner.counters.nan > 100
    held = run.theta[run.t > t_nan + 0.2]
    assert np.ptp(held) < 1e-4
    assert np.ptp(run.theta[run.t > t_nan + 0.6]) < 1e-12
    assert abs(held[0] - 0.3) < 2e-3  # where the hand came to rest
    # played to the lockstep emulator (relative to where A1 starts): the link ends at rest there
    result = run_tracking_session(
        "fsf", run.as_trajectory(), duration=2.6, link=LOCKSTEP, handle_sigint=False
    )
    assert result.as_dict()["ended"] == "done" and result.as_dict()["faults"] == []
    link = result.column("theta_l_true")[result.active]
    assert abs(result.column("omega_l_true")[result.active][-1]) < 5e-3
    assert abs((link[-1] - link[0]) - held[0]) < 2e-3


class _DiesAfter(PathSource):
    """A tracker whose connection breaks after ``n`` reads (the pump's thread then dies)."""

    def __init__(self, *args, n: int, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._left = n

    def read(self, timeout):
        self._left -= 1
        if self._left < 0:
            raise OSError("tracker connection lost")
        return super().read(timeout)


def test_a_dead_target_pump_fails_the_run() -> None:
    from lbrtrack.live.verdict import session_failures, target_failures

    source = _DiesAfter(ReachThenNaN(10.0), rate_hz=120.0, latency=0.012, n=60)
    settings = TargetSettings(source=source, mapping=A1PointingMapping(tip_radius=RADIUS))
    result = run_tracking_session(
        "fsf", settings, duration=1.2, handle_sigint=False, link=EMULATED_LINK
    )
    s = result.as_dict()
    assert s["target"]["pump_error"] == "OSError: tracker connection lost"
    assert target_failures(result.summary) == ["target pump died: OSError: tracker connection lost"]
    assert (
        session_failures(result.summary, planned_s=1.2) == []
    )  # the arm itself held: only the target


def test_lockstep_targets_are_a_bool_and_need_an_emulated_link() -> None:
    from lbrtrack.errors import FieldError, ParameterError
    from lbrtrack.live import run_session
    from lbrtrack.live.settings import RunSettings

    with pytest.raises(FieldError, match="TargetSettings: 'lockstep'"):
        TargetSettings(lockstep=1)  # type: ignore[arg-type]
    robot = LinkSettings(robot="192.0.2.1")
    with pytest.raises(ParameterError, match="lockstep targets need the emulated link"):
        run_session(RunSettings("fsf", TargetSettings(lockstep=True), link=robot))
