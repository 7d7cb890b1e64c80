"""``lbrtrack design fsf``: gains and achieved poles; --json is one object; errors exit 2."""

import json
import math

import pytest

from lbrtrack.cli.designargs import parse_pole_tokens
from lbrtrack.cli.main import main
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.gains import PAPER_FSF_AGGRESSIVE_POLES_HZ, PAPER_FSF_PUBLISHED
from lbrtrack.errors import DesignError
from lbrtrack.model import PAPER_A1
from lbrtrack.model.paramfile import read_param_file

POLES = ["9.5", "9.0", "7.5", "7.0"]


def test_paper_model_json_reproduces_published_gains(capsys):
    args = ["--model", "paper", "--design-cutoff-hz", "0", "--json"]
    assert main(["design", "fsf", "--poles-hz", *POLES, *args]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("Cp", "Cd", "Ct", "Cu"):
        assert data[key] == pytest.approx(getattr(PAPER_FSF_PUBLISHED, key), rel=0.01)
    hz = sorted(p["hz"] for p in data["poles"])
    assert hz == pytest.approx([7.0, 7.5, 9.0, 9.5], rel=1e-9)
    assert all(p["zeta"] == pytest.approx(1.0) for p in data["poles"])
    assert data["check"]["stable"] and data["check"]["sampled_stable"]


def test_default_model_places_table1_poles_and_text_output(capsys):
    assert main(["design", "fsf", "--poles-hz", *POLES]) == 0
    out = capsys.readouterr().out
    assert "Table I plant" in out and "Cp =" in out
    ideal = ["--design-cutoff-hz", "0", "--json"]
    assert main(["design", "fsf", "--poles-hz", *POLES, *ideal]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == "table1"
    assert data["design_cutoff_hz"] is None
    assert data["Cp"] > 1.5 * PAPER_FSF_PUBLISHED.Cp
    assert sorted(p["hz"] for p in data["poles"]) == pytest.approx([7.0, 7.5, 9.0, 9.5])


def test_pair_and_complex_tokens():
    poles = parse_pole_tokens(["12@0.7", "(-3+4j)", "(-3-4j)"])
    assert len(poles) == 4
    assert abs(poles[0]) == pytest.approx(12.0)
    assert poles[2] == complex(-3, 4)
    assert parse_pole_tokens(["9.5"]) == [9.5]
    with pytest.raises(DesignError, match="cannot read"):
        parse_pole_tokens(["fast"])


def test_filter_aware_design_places_poles_with_filter(capsys):
    args = ["design", "fsf", "--poles-hz", *POLES, "--design", "filter-aware", "--json"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["name"] == "filter-aware"
    hz = sorted(p["hz"] for p in data["check"]["poles"])
    # the four targets are exact on the filtered Table I loop, the fifth is the filter's
    assert hz[:4] == pytest.approx([7.0, 7.5, 9.0, 9.5], rel=1e-6)
    assert hz[4] > 20.0


def test_default_design_reports_the_sampled_loop(capsys):
    assert main(["design", "fsf", "--poles-hz", "9.5", "9", "7.5", "7", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["name"] == "sampled"
    for key in ("sampled_poles_hz", "gain_margin_db", "phase_margin_deg", "delay_margin_samples"):
        assert key in data
    # every pole of the sampled loop (plant 4 + filter 1 + delay 1), the asked four within 1 %
    hz = sorted(p["hz"] for p in data["sampled_poles_hz"])
    assert len(hz) == 6
    assert hz[:4] == pytest.approx([7.0, 7.5, 9.0, 9.5], rel=0.01)
    assert all(p["zeta"] == pytest.approx(1.0) for p in data["sampled_poles_hz"][:4])
    # the paper's poles placed in z leave too little gain margin (5.16 dB < 6): reported as is
    assert data["gain_margin_db"] == pytest.approx(5.16, abs=0.01)
    assert data["phase_margin_deg"] == pytest.approx(37.0, abs=0.1)
    assert data["delay_margin_samples"] == pytest.approx(12.95, abs=0.01)
    assert data["sensitivity_peak"] == pytest.approx(2.294, abs=0.001)
    # the prediction: the fsf law on the linear sampled joint, Sec. V reference
    assert data["predicted_max_error"] == pytest.approx(5.93e-3, rel=0.01)


def test_default_swept_design_meets_the_margins(capsys):
    args = ["design", "fsf", "--poles-hz", "5@0.65", "120@0.6", "--json"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["gain_margin_db"] >= 6.0 and data["phase_margin_deg"] >= 35.0
    assert data["delay_margin_samples"] >= 2.0
    assert data["Cp"] == pytest.approx(6537.88, rel=1e-5)
    # the linear loop behind the guard's 2000 N m/s: 1.049 mrad (1.092 without the slew
    # limit); the lockstep emulator (run --emulate --feedforward law) measures 1.051
    assert data["predicted_max_error"] == pytest.approx(1.049e-3, rel=0.01)
    assert data["prediction"]["slew_rate"] == 2000.0


@pytest.mark.parametrize(
    ("poles", "message"),
    [
        (["9.5", "9.0", "7.5"], "exactly 4 poles"),
        (["9.5", "9.0", "7.5", "(1+0j)"], "right half plane"),
        (["9.5", "9.0", "7.5", "(-1+2j)"], "conjugate"),
    ],
)
def test_impossible_requests_exit_2_with_stderr(poles, message, capsys):
    assert main(["design", "fsf", "--poles-hz", *poles, "--json"]) == 2
    captured = capsys.readouterr()
    assert json.loads(captured.out)["exit"] == 2  # --json: the error object on stdout
    assert message in captured.err


def test_bad_cutoff_and_params(tmp_path, capsys):
    assert main(["design", "fsf", "--poles-hz", *POLES, "--design-cutoff-hz", "-1"]) == 2
    assert "--design-cutoff-hz" in capsys.readouterr().err
    bad = tmp_path / "j.toml"
    bad.write_text("[joint]\nJc = 1.0\nbc = 50.0\nJl = 5.0\nbl = 20.0\nK = 'stiff'\n")
    assert main(["design", "fsf", "--poles-hz", *POLES, "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "'K'" in err
    assert math.isfinite(1.0)


def test_output_file_has_a_design_table_that_run_uses(tmp_path, capsys):
    out = tmp_path / "a1.toml"
    assert main(["design", "fsf", "--poles-hz", "10", "9", "8", "7", "-o", str(out), "--json"]) == 0
    written = json.loads(capsys.readouterr().out)
    text = out.read_text()
    assert "[joint]" in text and "[design]" in text and "[design.gains]" in text
    source = read_param_file(out)
    assert source.design.poles_hz == (10.0, 9.0, 8.0, 7.0)
    assert source.design.derivative_cutoff_hz == 50.0 and source.design.model == "table1"
    assert source.design.method == "sampled"
    assert source.design.gains == {k: written[k] for k in ("Cp", "Cd", "Ct", "Cu")}
    args = ["run", "--emulate", "--trajectory", "minimum-jerk", "--move-time", "1.0"]
    assert main([*args, "--params", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    # the gains read back from the A1 controller that ran are those written, bit for bit
    assert summary["gains"] == source.design.gains
    assert summary["design"]["poles_hz"] == [10.0, 9.0, 8.0, 7.0]
    # --poles-hz on the command line wins over the file's [design]
    assert main([*args, "--params", str(out), "--poles-hz", "9.5", "9", "7.5", "7", "--json"]) == 0
    other = json.loads(capsys.readouterr().out)
    assert other["gains"]["Cp"] == pytest.approx(1690.61, rel=1e-5)  # sampled placement
    assert other["design"]["name"] == "sampled"
    assert other["design"]["sampled_loop"]["gain_margin_db"] == pytest.approx(5.16, abs=0.01)


def test_a_bad_design_table_names_the_key(tmp_path, capsys):
    out = tmp_path / "a1.toml"
    assert main(["design", "fsf", "--poles-hz", *POLES, "-o", str(out), "--json"]) == 0
    capsys.readouterr()
    good = out.read_text()
    out.write_text(good.replace('model = "table1"', 'model = "fancy"'))
    assert main(["run", "--emulate", "--params", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "[design]" in err and "'model'" in err
    # edited gains no longer match the poles on this [joint]
    start = good.index("Cp = ")
    line = good[start : good.index("\n", start)]
    out.write_text(good.replace(line, "Cp = 2500.0"))
    assert main(["experiment", "tracking", "--controllers", "fsf", "--params", str(out)]) == 2
    err = capsys.readouterr().err
    assert "[design]" in err and "'gains.Cp'" in err


def test_design_options_reach_fsf_aggressive(capsys):
    args = ["run", "--emulate", "--controller", "fsf-aggressive", "--design-cutoff-hz", "0"]
    assert main([*args, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    ideal = fsf_design(PAPER_A1, PAPER_FSF_AGGRESSIVE_POLES_HZ, derivative_cutoff_hz=None)
    assert summary["gains"] == ideal.gains.as_dict()  # Cp 7223.7, Ct 0.558 (docs/design.md)
    assert summary["design"] is None  # fsf-aggressive is its own pole set
    assert main(["run", "--emulate", "--controller", "pd", "--poles-hz", *POLES]) == 2
    assert "--poles-hz applies to" in capsys.readouterr().err


def test_a_design_the_sampled_loop_cannot_run_is_refused_and_nothing_is_written(tmp_path, capsys):
    """Exact in continuous time, but with ideal derivatives these gains make the 1 kHz loop with
    one sample of delay unstable (largest |z| 1.36): refused, exit 2, no file."""
    out = tmp_path / "fast.toml"
    fast = ["20", "18", "15", "12", "--design-cutoff-hz", "0", "-o", str(out)]
    assert main(["design", "fsf", "--poles-hz", *fast]) == 2
    err = capsys.readouterr().err
    assert "unstable when sampled at 1 ms with 1 sample(s) of delay" in err
    assert "largest |z| = 1.3" in err
    assert not out.exists()
    assert main(["design", "fsf", "--poles-hz", "5000", "9", "8", "7"]) == 2
    assert "above the loop's Nyquist frequency (500 Hz" in capsys.readouterr().err


def test_run_refuses_a_stored_design_whose_sampled_loop_is_unstable(tmp_path, capsys):
    """A [design] table written elsewhere (or by an older version) with such gains never
    reaches the robot: the run stops before the session, exit 2."""
    from lbrtrack.model.paramfile import write_param_file

    design = fsf_design(PAPER_A1, [20.0, 18.0, 15.0, 12.0], derivative_cutoff_hz=None)
    path = write_param_file(tmp_path / "bad.toml", PAPER_A1, {"design": design.as_table()})
    args = ["run", "--emulate", "--controller", "fsf", "--params", str(path), "--duration", "1"]
    assert main(args) == 2
    assert "unstable when sampled" in capsys.readouterr().err
