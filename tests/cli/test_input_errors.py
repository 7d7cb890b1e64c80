"""Bad input files end in one error line and exit status 2, never a traceback."""

import pytest

from lbrtrack.cli.main import main
from lbrtrack.errors import LogError, ParameterError
from lbrtrack.model import load_params
from lbrtrack.recording import read_log
from lbrtrack.recording.log import check_sampling_tolerance

HUGE = "9" * (1 << 20)  # a 1 MiB field: far over csv.field_size_limit() (128 KiB)


def test_a_log_with_a_huge_field_names_the_file_and_line(tmp_path, capsys):
    path = tmp_path / "huge.csv"
    path.write_text(f"# source = test\nt,tau_d,theta_m,tau_J\n0,0,0,0\n0.001,{HUGE},0,0\n")
    with pytest.raises(LogError, match=r"huge\.csv: line 4: not valid CSV \(field larger"):
        read_log(path)
    assert main(["identify", str(path)]) == 2
    err = capsys.readouterr().err
    assert "line 4: not valid CSV" in err and len(err.strip().splitlines()) == 1


def test_a_trajectory_csv_with_a_huge_field_is_refused(tmp_path, capsys):
    path = tmp_path / "path.csv"
    path.write_text(f"t,theta\n0,0\n0.5,{HUGE}\n")
    assert main(["run", "--emulate", "--trajectory", f"csv:{path}"]) == 2
    assert "line 3: not valid CSV" in capsys.readouterr().err


def test_a_hand_path_with_a_huge_field_is_refused(tmp_path):
    from lbrtrack.targets.sources.csv_source import load_path_csv

    path = tmp_path / "hand.csv"
    path.write_text(f"t,x,y,z\n0,1,0,0\n0.5,{HUGE},0,0\n")
    with pytest.raises(LogError, match="line 3: not valid CSV"):
        load_path_csv(path)


@pytest.mark.parametrize(
    ("key", "value"),
    [("K", "1e300"), ("Jc", "1e-30"), ("Jl", "5e9"), ("bc", "1e12"), ("Ke", "1e300")],
)
def test_absurd_finite_parameters_are_refused_naming_the_key(tmp_path, key, value, capsys):
    table = {"Jc": "1.03", "bc": "56.5", "Jl": "5.6", "bl": "20.0", "K": "18500.0"}
    table[key] = value
    path = tmp_path / "p.toml"
    path.write_text("[joint]\n" + "".join(f"{k} = {v}\n" for k, v in table.items()))
    with pytest.raises(ParameterError, match=f"key '{key}' = .* is not physically plausible"):
        load_params(path)
    assert main(["analyze", "--params", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"key '{key}'" in err and "plausible" in err and str(path) in err


def test_a_nan_sampling_tolerance_is_refused():
    with pytest.raises(LogError, match="must be a number >= 0"):
        check_sampling_tolerance(float("nan"))
    assert check_sampling_tolerance(float("inf")) == float("inf")


def test_an_absurd_friction_table_is_refused_naming_the_key(tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text(
        "[joint]\nJc = 1.03\nbc = 56.5\nJl = 5.6\nbl = 20.0\nK = 18500.0\n"
        "[friction]\ncoulomb = 1e200\nstatic = 1e201\nviscous = 1.0\n"
    )
    assert main(["analyze", "--params", str(path)]) == 2
    err = capsys.readouterr().err
    assert "[friction]: key 'coulomb'" in err and "plausible" in err


def test_track_refuses_allow_for_a_source_that_is_not_udp(capsys):
    code = main(["track", "--emulate", "--source", "synthetic:0", "--allow", "127.0.0.1"])
    assert code == 2
    assert "--allow applies to a udp: source" in capsys.readouterr().err
