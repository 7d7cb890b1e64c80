"""Honest outcomes: run/track/excite exit 0 only when the job was done, and say why not."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

import lbrtrack.harness.emulated as emulated
from lbrtrack.cli.main import main
from lbrtrack.control.runtime.watchdog import WatchdogReason
from lbrtrack.core.vocabulary import EndReason, Fault
from lbrtrack.live.result import (
    EmulatorFigures,
    ErrorStats,
    ResyncReasons,
    SessionSummary,
    TargetFigures,
    WatchdogFigures,
)
from lbrtrack.live.verdict import Verdict, session_failures, target_failures

EMULATOR = EmulatorFigures(1000, 1000, 1000, 0, 0, 0, {}, 0)
DONE = SessionSummary(
    ended=EndReason.DONE, ended_text="done", wall_s=11.0, cycles=10400, active_cycles=10200,
    active_s=10.2, left_commanding_s=None, late=0, late_fraction=0.0, missed=0, resyncs=2,
    measurement_held=0, resync_reasons=ResyncReasons(1, 1, 0), anchors=1,
    quality_seen={"EXCELLENT": 10400}, state_seen={"COMMANDING_ACTIVE": 10200},
    response_p50_s=1e-5, response_p99_s=1e-4, period_p99_s=1.1e-3,
    tracking_error_est=ErrorStats(0.01, 0.005), peak_tau_d=30.0, peak_tau_sent=30.0,
    fault=Fault.NONE, fault_other_joints=Fault.NONE, client_errors=0, hook_errors=0,
    log_rows_dropped=0, target_status_share={"ok": 1.0}, emulator=EMULATOR,
)  # fmt: skip


def _watchdog(**changes) -> WatchdogFigures:
    base = WatchdogFigures(0, 0, 0, WatchdogReason.NONE, None, None, 0.05, 0.2)
    return replace(base, **changes)


def test_a_complete_session_has_no_failures():
    assert session_failures(DONE, planned_s=10.2) == []


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ({"emulator": replace(EMULATOR, safety_stops=1)}, "emulator safety stops: 1"),
        ({"emulator": replace(EMULATOR, rejected=3)}, "commands rejected by the robot: 3"),
        (
            {"emulator": replace(EMULATOR, rejected=3, rejected_reasons={"jump": 1, "late": 2})},
            "commands rejected by the robot: 3 (late 2, jump 1)",
        ),
        ({"left_commanding_s": 3.47}, "robot left COMMANDING_ACTIVE 3.47 s after"),
        ({"active_s": 3.47}, "commanded 3.47 s of the planned 10.20 s"),
        ({"fault": Fault.REF_NONFINITE}, "controller faults: reference-nonfinite"),
        ({"fault_other_joints": Fault.MEASUREMENT}, "A2-A7 controller faults"),
        ({"client_errors": 2}, "2 errors in the client"),
        (
            {"ended": EndReason.SILENT, "ended_text": "robot silent for 1.0 s"},
            "session ended: robot silent for 1.0 s",
        ),
    ],
)
def test_each_reason_a_session_did_not_complete_is_named(changes, expected):
    failures = session_failures(replace(DONE, **changes), planned_s=10.2)
    assert len(failures) == 1 and failures[0].startswith(expected)


def test_a_tripped_watchdog_and_an_error_beyond_its_bound_fail_the_run():
    wd = _watchdog(reason=WatchdogReason.SATURATION, value=0.051, t_trip=1.061,
                   saturated_cycles=57, trips=1)  # fmt: skip
    tripped = replace(DONE, ended=EndReason.WATCHDOG, ended_text="watchdog", watchdog=wd)
    failures = session_failures(tripped, planned_s=10.2)
    assert failures[0] == "session ended: watchdog"
    assert failures[1].startswith("watchdog tripped (saturation, 0.051 at t = 1.061 s)")
    assert "57 saturated cycles" in failures[1]
    # the summary's error beyond the watchdog's bound (rad), or beyond one given
    far = replace(DONE, tracking_error_est=ErrorStats(0.25, 0.1), watchdog=_watchdog())
    assert session_failures(far, planned_s=10.2) == [
        "tracking error 0.2500 rad beyond its bound 0.2000 rad"
    ]
    near = replace(DONE, tracking_error_est=ErrorStats(0.15, 0.1), watchdog=_watchdog())
    assert session_failures(near, planned_s=10.2) == []
    assert len(session_failures(near, planned_s=10.2, error_bound=0.1)) == 1
    verdict = Verdict.of(near, planned_s=10.2)
    assert verdict.completed and verdict.failures == ()


def test_a_dead_target_pump_fails_the_run():
    dead = replace(DONE, target=TargetFigures("ok", {}, {"accepted": 40}, "OSError: source closed"))
    assert target_failures(dead) == ["target pump died: OSError: source closed"]
    verdict = Verdict.of(dead, planned_s=10.2, target=True)
    assert not verdict.completed and verdict.failures == (
        "target pump died: OSError: source closed",
    )


def test_a_track_run_that_never_accepted_a_target_failed():
    never = replace(DONE, target=TargetFigures("stale: no sample yet", None, {"accepted": 0}, None))
    assert "no valid target: no sample was ever accepted" in target_failures(never)[0]
    seen = replace(DONE, target=TargetFigures("ok", None, {"accepted": 40}, None))
    assert target_failures(seen) == []


@pytest.fixture
def motion_ends_early(monkeypatch):
    """The emulated robot program ends its motion after 0.5 s of COMMANDING_ACTIVE."""
    original = emulated.default_emulator

    def short(**kwargs):
        return replace(original(**kwargs), motion_cycles=500)

    monkeypatch.setattr(emulated, "default_emulator", short)


def test_run_that_lost_commanding_exits_1_and_says_why(motion_ends_early, capsys):
    code = main(
        ["run", "--emulate", "--trajectory", "minimum-jerk", "--move-time", "1.0", "--json"]
    )
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert code == 1
    assert out["completed"] is False and out["failures"]
    assert "lbrtrack run: failed:" in captured.err
    assert "COMMANDING_ACTIVE" in captured.err or "session ended" in captured.err


def test_track_without_any_target_exits_1(tmp_path, capsys):
    code = main(
        ["track", "--emulate", "--source", "udp:127.0.0.1:0", "--duration", "0.3", "--quiet"]
    )
    captured = capsys.readouterr()
    assert code == 1
    assert "lbrtrack track: failed: no valid target: no sample was ever accepted" in captured.err


def test_a_complete_run_reports_completed(capsys):
    code = main(
        ["run", "--emulate", "--trajectory", "minimum-jerk", "--move-time", "1.0", "--json"]
    )
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["completed"] is True and out["failures"] == []


def test_a_path_beyond_the_velocity_limit_is_refused_before_the_session(capsys):
    code = main(
        [
            "run",
            "--emulate",
            "--controller",
            "position-mode",
            "--trajectory",
            "minimum-jerk",
            "--move-time",
            "0.5",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "exceeds the A1 velocity limit 1.484 rad/s" in err and "at t = 0.3" in err


def test_a_path_beyond_the_joint_range_is_refused_with_its_time():
    from lbrtrack.errors import ParameterError
    from lbrtrack.trajectories import MinimumJerk
    from lbrtrack.trajectories.feasibility import check_trajectory_limits

    with pytest.raises(ParameterError, match=r"A1 position limit .* at t = 9\.396 s"):
        check_trajectory_limits(MinimumJerk(0.0, 6.5, 12.0, start=0.2))
    check_trajectory_limits(MinimumJerk(0.0, 5.5, 12.0, start=0.2))  # fits the 340 deg range


def test_a_chirp_that_stopped_exits_1_and_says_why(tmp_path, capsys):
    args = ["excite", "chirp", "--duration", "2", "--period", "1", "--max-position", "0.0001"]
    code = main([*args, "-o", str(tmp_path / "chirp.csv"), "--json"])
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert code == 1 and out["completed"] is False
    assert out["failures"][0].startswith("the chirp did not complete: position")
    assert "lbrtrack excite: failed: the chirp did not complete" in captured.err


def test_a_logged_command_at_its_limits_for_50_ms_is_saturated():
    from lbrtrack.live.verdict import command_saturation

    t = [k * 1e-3 for k in range(200)]
    ramp = [min(2.0 * k, 100.0) for k in range(200)]  # 2 N m/ms for 50 ms, then held
    figures, failures = command_saturation(t, ramp, 176.0, 2000.0)
    assert figures == {"saturated_cycles": 50, "longest_saturation_s": pytest.approx(0.05)}
    assert failures[0].startswith("command saturated for 50 ms in a row")
    short = [min(2.0 * k, 98.0) for k in range(200)]  # 49 ms: fine
    assert command_saturation(t, short, 176.0, 2000.0)[1] == []
    pinned = [0.0] * 100 + [176.0] * 100  # at the clamp for 100 ms
    assert command_saturation(t, pinned, 176.0, 2000.0)[0]["saturated_cycles"] == 100


def test_excite_fails_when_its_command_sits_at_the_torque_limit(tmp_path, capsys):
    out = tmp_path / "steps.csv"
    code = main(
        ["excite", "steps", "--levels", "200", "--max-torque", "400", "-o", str(out), "--json"]
    )
    assert code == 1
    summary = json.loads(capsys.readouterr().out)
    assert any(f.startswith("command saturated for") for f in summary["failures"])
    assert summary["longest_saturation_s"] > 0.05
