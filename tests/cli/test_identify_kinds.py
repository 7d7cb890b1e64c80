"""``identify`` checks each log's kind before fitting.

A torque-step log given as the chirp (before: exit 0; the default ``excite steps`` log gave
bc 2.9e8 N m s/rad and K 7.5e9 N m/rad for the paper's 56.5 and 18500) and a chirp given to
--steps are refused with exit 2, one line naming the file, the kind found, the kind needed and
the command to run instead; the same as a JSON error object."""

from __future__ import annotations

import json

import pytest

from lbrtrack.cli.main import main


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("kinds")
    chirp, steps = d / "chirp.csv", d / "steps.csv"
    assert main(["excite", "chirp", "--duration", "16", "-o", str(chirp)]) == 0
    assert main(["excite", "steps", "--levels", "3", "4", "6", "8", "-o", str(steps)]) == 0
    return chirp, steps


def _refused(argv, capsys, found, needed, instead):
    assert main([*argv, "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["exit"] == 2 and out["command"] == "identify"
    assert out["kind_found"] == found and out["kind_needed"] == [needed]
    assert instead in out["instead"] and instead in out["error"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    text = "of no recognised kind" if found == "unknown" else f"a {found} log"
    assert text in err[0] and f"not a {needed} log" in err[0]
    return out, err[0]


def test_a_step_log_as_the_chirp_is_refused(logs, capsys, tmp_path):
    _, steps = logs
    params = tmp_path / "p.toml"
    out, line = _refused(
        ["identify", str(steps), "-o", str(params)],
        capsys,
        "step",
        "chirp",
        f"--steps {steps}",
    )
    assert out["file"] == str(steps) and line.startswith(f"lbrtrack identify: error: {steps}")
    assert "lbrtrack excite chirp" in line
    assert not params.exists()  # nothing written


@pytest.mark.parametrize("option", ["--fixed", "--added"])
def test_a_step_log_as_the_clamped_or_added_chirp_is_refused(logs, capsys, option):
    chirp, steps = logs
    _refused(["identify", str(chirp), option, str(steps)], capsys, "step", "chirp", str(steps))


def test_a_chirp_as_the_steps_log_is_refused(logs, capsys):
    chirp, _ = logs
    _, line = _refused(
        ["identify", str(chirp), "--steps", str(chirp), "--no-greybox"],
        capsys,
        "chirp",
        "step",
        f"lbrtrack identify {chirp}",
    )
    assert "(--steps)" in line and "lbrtrack excite steps" in line


def test_the_right_kinds_are_fitted_and_reported(logs, capsys):
    chirp, steps = logs
    argv = ["identify", str(chirp), "--steps", str(steps), "--no-greybox", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["log_kind"]["free"]["kind"] == "chirp"
    assert out["log_kind"]["steps"]["kind"] == "step"
    # the paper's joint through the simulator's sensors and friction: bc within 10 %
    assert out["bc"] == pytest.approx(56.5, rel=0.1)


def test_the_ripple_fit_takes_a_step_log(logs, capsys):
    """--ripple reads steps (the constant-torque holds), ramps and tracking logs alike."""
    _, steps = logs
    assert main(["identify", "--ripple", str(steps), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["amplitude"][0] > 0.0


def test_a_log_of_no_known_kind_is_refused_unless_any_kind(tmp_path, capsys):
    """A sinusoid tracking log given as the chirp fitted to bc 1.2e-7 N m s/rad with exit 0."""
    log = tmp_path / "sine.csv"
    argv = ["run", "--emulate", "--trajectory", "sinusoid", "--frequency", "0.5", "--cycles", "4"]
    assert main([*argv, "--log", str(log), "--quiet"]) == 0
    capsys.readouterr()
    _refused(["identify", str(log)], capsys, "unknown", "chirp", "--any-kind")
    assert main(["identify", str(log), "--any-kind", "--no-greybox", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["log_kind"]["free"]["kind"] == "unknown"
