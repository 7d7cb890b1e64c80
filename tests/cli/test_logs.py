"""``--log FILE.mcap`` on run/track/excite/demo, ``--view``, and ``lbrtrack convert``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lbrtrack.cli.main import main
from lbrtrack.recording import read_log
from lbrtrack.recording.mcap_log import read_mcap_extras

RUN = ["run", "--emulate", "--trajectory", "minimum-jerk", "--amplitude", "0.2",
       "--move-time", "0.4", "--start", "0.1", "--quiet"]  # fmt: skip


def test_run_writes_an_mcap_log_with_controller_and_statistics(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run.mcap"
    assert main([*RUN, "--log", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    log = read_log(out)
    assert log.metadata["source"] == "lbrtrack run" and log.metadata["controller"] == "fsf"
    assert len(log) == summary["cycles"]
    assert {"theta_l_est", "theta_l_des", "target", "state", "theta_l_true"} <= set(log.columns)
    extras = read_mcap_extras(out)
    assert extras["controller"]["controller"] == "fsf"
    assert extras["controller"]["gains"] == summary["gains"]  # the gains that ran, exact
    stats = extras["statistics"]
    assert stats["client"]["accepted"] == summary["cycles"]
    assert stats["emulator"]["safety_stops"] == summary["emulator"]["safety_stops"]
    # the same run as CSV (the default) holds the same numbers, to the CSV's 12 digits
    csv = tmp_path / "run.csv"
    assert main([*RUN, "--log", str(csv)]) == 0
    capsys.readouterr()
    other = read_log(csv)
    assert list(other.columns) == list(log.columns)
    np.testing.assert_allclose(other.tau_d, log.tau_d, rtol=1e-11, atol=1e-15)


def test_excite_writes_mcap_by_extension_and_identify_reads_it(tmp_path: Path, capsys) -> None:
    out = tmp_path / "steps.mcap"
    assert main(["excite", "steps", "--levels", "2", "4", "--hold", "0.3", "-o", str(out)]) == 0
    log = read_log(out)
    assert len(log) == 2700 and "tau_exc" in log.columns
    assert log.metadata["source"].startswith("lbrtrack excite")
    # the extra column rides on /log/other and comes back exactly
    assert main(["convert", str(out), str(tmp_path / "steps.csv")]) == 0
    back = read_log(tmp_path / "steps.csv")
    np.testing.assert_allclose(back.column("tau_exc"), log.column("tau_exc"), rtol=1e-11)


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"", "truncated MCAP file (0 bytes"),
        (b"\x89MCAP0\r\n\x01\x02", "truncated MCAP file (10 bytes"),
        (b"t,tau_d,theta_m,tau_J\n", "not an MCAP file"),
    ],
)
def test_convert_and_identify_refuse_a_bad_mcap_in_one_line(
    tmp_path: Path, content: bytes, expected: str
) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    for argv in (["convert", str(bad), str(tmp_path / "x.csv")], ["identify", str(bad)]):
        proc = subprocess.run(
            [sys.executable, "-m", "lbrtrack.cli.main", *argv],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and f"{bad}: {expected}" in lines[0], proc.stderr
        assert not (tmp_path / "x.csv").exists()


def test_convert_needs_one_output_other_than_its_input(tmp_path: Path, capsys) -> None:
    a = tmp_path / "a.csv"
    a.write_text("# k = v\nt,tau_d,theta_m,tau_J\n0,0,0,0\n0.001,1,2,3\n")
    assert main(["convert", str(a)]) == 2
    assert main(["convert", str(a), str(a)]) == 2
    assert "must not be the input" in capsys.readouterr().err
    assert main(["convert", str(a), str(tmp_path / "a.mcap"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out == {
        "input": str(a), "output": str(tmp_path / "a.mcap"), "from": "csv", "to": "mcap",
        "rows": 2, "columns": ["t", "tau_d", "theta_m", "tau_J"], "metadata_keys": 1,
    }  # fmt: skip


def test_run_with_view_serves_and_still_does_its_job(tmp_path: Path, capsys) -> None:
    assert main([*RUN, "--view", "--view-address", "127.0.0.1:0", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["completed"] is True
    assert "live view: ws://127.0.0.1:" in captured.err
    assert main([*RUN, "--view", "--view-address", "127.0.0.1:http"]) == 2
    assert "expected HOST:PORT" in capsys.readouterr().err


def test_the_real_time_modules_do_not_load_mcap_or_foxglove() -> None:
    code = (
        "import sys, lbrtrack.live, lbrtrack.live.session, lbrtrack.recording, lbrtrack.cli.run;"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'mcap', 'foxglove'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "[]"


def test_demo_log_format_mcap_writes_each_session_log_beside_its_csv(tmp_path: Path) -> None:
    from lbrtrack.cli.demo import write_mcap_copies
    from lbrtrack.recording import write_log

    cols = {"t": np.arange(5) * 1e-3, "tau_d": np.arange(5.0), "theta_m": np.ones(5),
            "tau_J": np.zeros(5)}  # fmt: skip
    for name in ("chirp", "hand-fsf", "hand-pd", "steps", "truth-fsf"):
        write_log(tmp_path / f"{name}.csv", cols, {"run": name})
    (tmp_path / "table.csv").write_text("controller,max\nfsf,1.0\n")  # no log: left alone
    written = write_mcap_copies(tmp_path)
    names = [p.name for p in written]
    assert names == ["chirp.mcap", "hand-fsf.mcap", "hand-pd.mcap", "steps.mcap"]
    for p in written:
        log = read_log(p)
        assert log.metadata["run"] == p.stem
        assert log.metadata["date"] == read_log(p.with_suffix(".csv")).metadata["date"]
        np.testing.assert_array_equal(log.tau_d, cols["tau_d"])
    assert not (tmp_path / "truth-fsf.mcap").exists()  # the emulator trace is no session log
    assert not (tmp_path / "table.mcap").exists()


def test_track_writes_an_mcap_log_and_its_target_stream_beside(tmp_path: Path, capsys) -> None:
    out = tmp_path / "track.mcap"
    argv = ["track", "--emulate", "--source", "synthetic:0", "--lockstep-targets"]
    argv += ["--duration", "1.0", "--quiet"]
    assert main([*argv, "--log", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    log = read_log(out, sampling_tolerance=float("inf"))
    assert log.metadata["source"] == "lbrtrack track"
    assert summary["target_stream"] == str(tmp_path / "track.targets.csv")
    assert (tmp_path / "track.targets.csv").is_file()
    active = log.column("active") == 1.0
    assert np.count_nonzero(active) >= 900  # 1 s of COMMANDING_ACTIVE at 1 kHz
    target = read_mcap_extras(out)["statistics"]["target"]
    assert target["counters"] == summary["target"]["counters"]
