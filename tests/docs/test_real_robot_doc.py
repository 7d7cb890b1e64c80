"""docs/real-robot.md is a procedure that runs: every ``lbrtrack`` command in its code blocks
runs against the emulator (``--robot emulator`` in place of the robot, a synthetic hand in place
of the tracker) and succeeds, in order; every row of its troubleshooting table is reproduced
with the ``lbrtrack emulate`` options it gives (lockstep, on a thread of the test) and
``lbrtrack doctor`` prints what the row says and exits 1; KLI and KONI are named right."""

from __future__ import annotations

import importlib.util
import re
import shlex
from pathlib import Path

import pytest

from lbrtrack.cli.emulate import build_config
from lbrtrack.cli.main import build_parser, main
from lbrtrack.emulator import Emulator
from tests.cli.robot_emulator import free_port

DOC = Path(__file__).resolve().parents[2] / "docs" / "real-robot.md"
TEXT = DOC.read_text()
ROBOT = "--robot 192.170.10.2"
#: What stands in for the robot and the tracker when the procedure runs here: the synthetic
#: hand on the robot clock (``--lockstep-targets``), so the run is the same on a loaded machine.
STAND_INS = {
    ROBOT: "--robot emulator",
    "--source natnet:192.168.1.20 --body hand": "--source synthetic --lockstep-targets",
}


def procedure_commands() -> list[str]:
    """The ``lbrtrack`` commands of the doc's ``bash`` blocks, in order (continuations joined)."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", TEXT, flags=re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("#", 1)[0].strip()
            if line.startswith("lbrtrack "):
                commands.append(line)
    return commands


def table_rows() -> list[tuple[str, str, str, str]]:
    """``(failure, emulate command, doctor command, printed)`` of the troubleshooting table."""
    section = TEXT[TEXT.index("## Troubleshooting") :]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 4 or cells[0] in ("failure", "---"):
            continue
        spans = re.findall(r"`([^`]+)`", cells[1])
        emulate = [s for s in spans if s.startswith("lbrtrack emulate")]
        doctor = [s for s in spans if s.startswith("lbrtrack doctor")]
        printed = re.findall(r"`([^`]+)`", cells[2])
        assert len(emulate) == len(doctor) == len(printed) == 1, line
        rows.append((cells[0], emulate[0], doctor[0], printed[0]))
    return rows


def test_the_doc_names_kli_and_koni_right():
    kli = next(line for line in TEXT.splitlines() if line.startswith("| **KLI**"))
    koni = next(line for line in TEXT.splitlines() if line.startswith("| **KONI**"))
    assert "X66" in kli and "172.31.1.147" in kli and "Workbench" in kli
    assert "X66" not in koni and "192.170.10.2" in koni and "255.255.255.0" in koni
    assert "FRI" in koni and "does **not** run here" in kli


def test_the_procedure_covers_the_bring_up_steps():
    names = [c.split()[1] for c in procedure_commands()]
    assert names == ["monitor", "doctor", "excite", "excite", "identify", "analyze", "run", "track"]
    for command in procedure_commands():
        if command.split()[1] in ("monitor", "doctor", "excite", "run", "track"):
            assert ROBOT in command, command


def test_every_procedure_command_runs_against_the_emulator(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for command in procedure_commands():
        for real, stand_in in STAND_INS.items():
            command = command.replace(real, stand_in)
        argv = shlex.split(command)[1:]
        status = main(argv)
        out, err = capsys.readouterr()
        assert status == 0, f"{command}: exit {status}\n{out[-2000:]}\n{err[-2000:]}"
        if argv[0] == "doctor":
            assert "0 failed" in out
        if argv[0] in ("run", "track"):
            assert "ended: done" in out and "faults: none" in out
    assert (tmp_path / "a1.toml").is_file() and (tmp_path / "a1-track.csv").is_file()


def _ports(emulate: list[str], doctor: list[str]) -> tuple[list[str], list[str]]:
    """The row's commands on free ports: the doc's defaults made explicit (the emulator on
    30200 sending to 127.0.0.1:30201, doctor's robot 127.0.0.1:30200 and local port 30201),
    then every port number 302xx replaced by a free port, the same number by the same port."""
    if "--port" not in emulate:
        emulate += ["--port", "30200"]
    if "--client" not in emulate:
        emulate += ["--client", "127.0.0.1:30201"]
    i = doctor.index("--robot")
    if ":" not in doctor[i + 1]:
        doctor[i + 1] += ":30200"
    if "--port" not in doctor:
        doctor += ["--port", "30201"]
    mapping: dict[str, str] = {}

    def sub(arg: str) -> str:
        return re.sub(r"\b302\d\d\b", lambda m: mapping.setdefault(m[0], str(free_port())), arg)

    return [sub(a) for a in emulate], [sub(a) for a in doctor]


ROWS = table_rows()


def test_the_table_has_a_row_per_first_day_failure():
    failures = " ".join(r[0] for r in ROWS).lower()
    for word in ("version", "firewall", "netmask", "vm or container", "send period",
                 "receive multiplier", "load data", "torque sign"):  # fmt: skip
        assert word in failures, word


@pytest.mark.parametrize(
    ("failure", "emulate", "doctor", "printed"), ROWS, ids=[r[0] for r in ROWS]
)
def test_each_troubleshooting_row_is_what_doctor_prints(failure, emulate, doctor, printed, capsys):
    emu_argv, doc_argv = _ports(shlex.split(emulate)[2:], shlex.split(doctor)[2:])
    if "coupled" in emu_argv and importlib.util.find_spec("pinocchio") is None:
        pytest.skip("the coupled arm needs pinocchio")
    # lockstep: robot time waits for doctor; a short reply timeout for the rows that drop them
    args = build_parser(["emulate"]).parse_args(
        ["emulate", *emu_argv, "--bind", "127.0.0.1", "--lockstep", "--lockstep-timeout", "0.02"]
    )
    emulator = Emulator(build_config(args)).start()
    try:
        status = main(["doctor", *doc_argv, "--cycles", "200", "--connect-timeout", "3"])
    finally:
        emulator.stop()
    out, err = capsys.readouterr()
    assert status == 1, out
    assert printed in out, f"{failure}: {printed!r} not in\n{out}"
    assert "failed: " in err and "check: " in out
