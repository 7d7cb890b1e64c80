"""``experiment tracking`` and ``sim link``: a reference beyond the joint's limits is refused
before anything runs (exit 2, one line naming the option and the limit, the JSON error object),
and a law whose run faulted is shown and makes the command exit 1 (its table and logs written).
The limits are the data-sheet table's (``IIWA14_LIMITS``), per joint."""

from __future__ import annotations

import json
import math

import pytest

from lbrtrack.cli.main import main
from lbrtrack.control.runtime.limits import IIWA14_LIMITS

TRACK = ["experiment", "tracking"]


def _one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    ("args", "option", "quantity", "value", "limit"),
    [
        # the lead's case: 1.2 rad at 0.5 Hz is 3.77 rad/s against A1's 85 deg/s
        (
            ["--trajectory", "sinusoid", "--amplitude", "1.2"],
            "--amplitude 1.2 rad at --frequency 0.5 Hz",
            "velocity",
            1.2 * math.pi,
            IIWA14_LIMITS[0].velocity,
        ),
        # the same on A7 (135 deg/s)
        (
            ["--trajectory", "sinusoid", "--amplitude", "1.2", "--joint", "A7"],
            "--amplitude 1.2 rad at --frequency 0.5 Hz",
            "velocity",
            1.2 * math.pi,
            IIWA14_LIMITS[6].velocity,
        ),
        # A T^2 = 30 x 0.25 = 7.5 rad against A1's 170 deg
        (
            ["--amplitude", "30"],
            "--amplitude 30 rad/s^2 at --half-period 0.5 s",
            "position",
            7.5,
            IIWA14_LIMITS[0].position,
        ),
        # 1.2 rad/s^2 reached over 10 us: 1.2e5 rad/s^3 x2 at a reversal, against 1e4
        (
            ["--rise-time", "1e-5"],
            "--rise-time 1e-05 s at --amplitude 1.2 rad/s^2",
            "jerk",
            2.4e5,
            IIWA14_LIMITS[0].jerk,
        ),
    ],
)
def test_a_reference_beyond_the_joints_limits_is_refused(
    capsys, args, option, quantity, value, limit
):
    assert main([*TRACK, *args]) == 2
    cap = capsys.readouterr()
    line = _one_line(cap.err)
    assert cap.out == ""  # nothing ran: no table
    assert option in line and f"peak {quantity}" in line and f"limit {limit:.4g}" in line
    assert main([*TRACK, *args, "--json"]) == 2
    obj = json.loads(capsys.readouterr().out)
    assert obj["exit"] == 2 and option in obj["error"]
    bad = obj["infeasible"]
    assert bad["quantity"] == quantity
    assert bad["value"] == pytest.approx(value, rel=2e-3)
    assert bad["limit"] == pytest.approx(limit, rel=1e-12)


def test_a_csv_path_too_fast_is_refused_naming_the_file_and_line(tmp_path, capsys):
    """A recorded path that turns to 3 rad/s at t = 1.5 s (its 152nd data row, line 153)."""
    path = tmp_path / "fast.csv"
    rows = ["t,theta_l_des"]
    for k in range(201):
        t = k * 0.01
        p = 0.3 * math.sin(math.pi * min(t, 1.5)) + 3.0 * max(t - 1.5, 0.0)
        rows.append(f"{t:.3f},{p:.6f}")
    path.write_text("\n".join(rows) + "\n")
    assert main([*TRACK, "--trajectory", "csv", "--csv", str(path)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"--csv {path}: line 15" in line and "peak velocity" in line
    row = int(line.split("line ")[1].split(":")[0])
    assert 152 <= row <= 154  # the kink, +-1 row of the spline's overshoot
    assert "A1's limit 1.484 rad/s" in line


def test_sim_link_refuses_a_wave_beyond_a1s_speed(capsys, tmp_path):
    """5 rad/s^2 for 0.72 s is 3.6 rad/s; the default (2 rad/s^2: 1.44 rad/s) runs clean."""
    out = str(tmp_path / "link.png")
    assert main(["sim", "link", "-o", out, "--acceleration", "5", "--json"]) == 2
    obj = json.loads(capsys.readouterr().out)
    assert "--acceleration 5 rad/s^2 at --half-period 0.72 s" in obj["error"]
    assert obj["infeasible"]["value"] == pytest.approx(3.6, rel=1e-3)
    assert main(["sim", "link", "-o", out, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["faulted"] == []


def test_a_faulted_law_is_shown_and_the_command_exits_1(tmp_path, capsys):
    """pd on sim-A7 with A1's gains (``--feedforward law``: not the per-law defaults, which
    carry the gains over by motor inertia), its own feedforward and the ripple uncompensated on
    the 0.1 rad sinusoid goes unstable (a feasible reference: the loop, not the input): its
    command sits at A7's 40 N m (not A1's 320), the
    watchdog would have tripped on the saturation and the link leaves its range. The table and
    the JSON name it, the logs are written, the command exits 1 naming pd; fsf on the same run
    stays clean."""
    args = ["--joint", "A7", "--trajectory", "sinusoid", "--amplitude", "0.1"]
    args += ["--controllers", "pd,fsf", "--feedforward", "law", "--ripple-compensation", "none"]
    assert main([*TRACK, *args, "--json", "-o", str(tmp_path)]) == 1
    cap = capsys.readouterr()
    obj = json.loads(cap.out)
    assert obj["faulted"] == {"pd": ["watchdog-saturation", "position-limit"]}
    pd, fsf = obj["controllers"]["pd"], obj["controllers"]["fsf"]
    assert pd["peak_torque"] == pytest.approx(IIWA14_LIMITS[6].torque)  # 40 N m
    assert pd["description"]["torque_limit"] == 40.0
    assert pd["watchdog"]["reason"] == "saturation"
    assert pd["max_error"] > IIWA14_LIMITS[6].position  # rad: the link ran off
    assert fsf["outcome"] == [] and fsf["max_error"] < 0.01
    assert (tmp_path / "tracking-pd.csv").is_file() and (tmp_path / "tracking-fsf.csv").is_file()
    line = _one_line(cap.err)
    assert line == "lbrtrack experiment tracking: failed: pd: watchdog-saturation, position-limit"
    assert obj["completed"] is False and obj["failures"] == [line.split("failed: ")[1]]
    assert main([*TRACK, *args]) == 1
    cap = capsys.readouterr()
    table = {r.split()[0]: r for r in cap.out.splitlines() if r.split()[:1] in (["pd"], ["fsf"])}
    assert table["pd"].endswith("watchdog-saturation, position-limit")
    assert table["fsf"].endswith("  -")
    assert "failed: pd: watchdog-saturation" in _one_line(cap.err)


def test_the_sinusoids_default_amplitude_is_in_rad_and_feasible(capsys):
    """The sinusoid's own default (0.2 rad at 0.5 Hz: 0.63 rad/s, 2.0 rad/s^2), not the square
    wave's 1.2: it runs clean and exits 0 (docs/controllers.md)."""
    args = ["--trajectory", "sinusoid", "--controllers", "fsf,position-mode", "--json"]
    assert main([*TRACK, *args]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["trajectory"]["amplitude"] == 0.2
    assert obj["demand"]["velocity"] == pytest.approx(0.2 * math.pi, rel=1e-4)
    assert obj["demand"]["acceleration"] == pytest.approx(0.2 * math.pi**2, rel=1e-4)
    assert obj["faulted"] == {}
    c = obj["controllers"]
    assert c["fsf"]["max_error"] <= 0.33 * c["position-mode"]["max_error"]


@pytest.mark.parametrize(
    ("args", "named", "torque"),
    [
        (["friction", "--max-torque", "400"], "--max-torque 400", 400.0),
        (["ripple", "--rate", "100"], "--rate 100 N m/s for --ramp-time 3.5 s", 350.0),
        (["ramp", "--rates", "2", "200"], "--rates 200 N m/s for --duration 3 s", 600.0),
    ],
)
def test_sim_refuses_a_command_beyond_a1s_torque_limit(capsys, tmp_path, args, named, torque):
    out = str(tmp_path / "x.png")
    assert main(["sim", *args, "-o", out]) == 2
    line = _one_line(capsys.readouterr().err)
    assert named in line and f"{torque:g} N m beyond A1's torque limit 320 N m" in line
    assert not (tmp_path / "x.png").exists()


def test_a_sim_run_beyond_a1s_limits_exits_1_after_its_figure(capsys, tmp_path):
    """60 N m held spins the free joint to about 3 rad/s ((60 - Fc) / b_v), past 1.1x A1's
    1.484 rad/s; a 40 N m/s ramp for 3.5 s drives the link past its 170 deg range. Both write
    their figure, say what they passed in the JSON and exit 1; the defaults run clean."""
    png = tmp_path / "f.png"
    args = ["sim", "friction", "--max-torque", "60", "--points", "2", "--settle", "1.5"]
    assert main([*args, "-o", str(png), "--json"]) == 1
    cap = capsys.readouterr()
    obj = json.loads(cap.out)
    assert obj["faulted"] == ["velocity-limit"] and png.is_file()
    assert max(abs(v) for v in obj["velocity"]) > 1.1 * IIWA14_LIMITS[0].velocity
    assert "beyond A1's limits: velocity-limit" in _one_line(cap.err)
    png = tmp_path / "r.png"
    assert main(["sim", "ripple", "--rate", "40", "-o", str(png), "--json"]) == 1
    cap = capsys.readouterr()
    assert json.loads(cap.out)["faulted"] == ["position-limit"] and png.is_file()
    assert main(["sim", "ripple", "-o", str(png), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["faulted"] == []


def test_a_motion_needing_more_torque_than_the_joint_has_is_refused(tmp_path, capsys):
    """A 40 kg m^2 link at 6 rad/s^2 for 0.2 s (--ideal: viscous bl only) needs
    (Jl + Jc) A + bl A T = 41.03 x 6 + 20 x 1.2 = 270 N m, past 80 % of A1's 320 N m; the
    refusal comes before the design or the ripple identification, and 3 rad/s^2 (135 N m) runs."""
    params = tmp_path / "heavy.toml"
    params.write_text("[joint]\nJc = 1.03\nbc = 56.5\nJl = 40.0\nbl = 20.0\nK = 18500.0\n")
    args = [*TRACK, "--params", str(params), "--ideal", "--half-period", "0.2", "--json"]
    assert main([*args, "--amplitude", "6"]) == 2
    obj = json.loads(capsys.readouterr().out)
    assert obj["error"].startswith("--amplitude 6 rad/s^2: torque needed 270")
    assert obj["infeasible"]["value"] == pytest.approx(41.03 * 6 + 20.0 * 6 * 0.2, rel=2e-3)
    assert obj["infeasible"]["limit"] == pytest.approx(256.0)
    assert main([*args, "--amplitude", "3", "--controllers", "position-mode"]) == 0
    assert json.loads(capsys.readouterr().out)["demand"]["torque"] == pytest.approx(135, rel=2e-3)
