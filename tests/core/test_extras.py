"""Every optional extra of pyproject.toml, missing, is named with its install line by the code
that needs it (one line, exit status 2 on the command line); the table mirrors pyproject.toml."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from lbrtrack.cli.main import main
from lbrtrack.core.extras import EXTRAS, Extra, MissingExtraError, install_line, require_extra
from lbrtrack.errors import LogError, ParameterError

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def _missing(monkeypatch: pytest.MonkeyPatch, top: str) -> None:
    """Make ``import top`` (and its cached submodules) raise ImportError."""
    for name in [n for n in sys.modules if n == top or n.startswith(top + ".")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, top, None)


def _says_install(exc: BaseException, extra: Extra) -> str:
    text = str(exc)
    assert "\n" not in text
    assert f"needs the '{extra.value}' extra" in text
    assert f"pip install 'lbrtrack[{extra.value}]'" in text
    return text


def test_the_table_mirrors_pyproject():
    extras = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"][
        "optional-dependencies"
    ]
    extras.pop("dev")  # the test tools, not an extra a command needs
    assert {e.value for e in EXTRAS} == set(extras)
    for extra, spec in EXTRAS.items():
        assert list(spec.requirements) == extras[extra.value]
    assert install_line(Extra.LOGS) == "pip install 'lbrtrack[logs]'"


@pytest.mark.parametrize(
    ("extra", "module"),
    [(extra, module) for extra, spec in EXTRAS.items() for module in spec.modules],
)
def test_every_module_of_every_extra_missing_names_the_extra(monkeypatch, extra, module):
    _missing(monkeypatch, module)
    with pytest.raises(MissingExtraError) as caught:
        require_extra(module, extra, "this feature")
    text = _says_install(caught.value, extra)
    assert text.startswith(f"this feature needs the '{extra.value}' extra ({module})")
    assert f"(or pip install '{EXTRAS[extra].requirement_of(module)}')" in text
    assert caught.value.extra is extra and caught.value.module == module
    assert isinstance(caught.value, ParameterError) and isinstance(caught.value, LogError)


def test_a_present_module_is_returned():
    assert require_extra("json", Extra.LOGS, "x") is json


def test_arm_track_arm_and_the_rigid_model(monkeypatch, capsys):
    from lbrtrack.model.rigid import ArmDynamics
    from lbrtrack.model.robot import load_robot_model

    _missing(monkeypatch, "pinocchio")
    with pytest.raises(MissingExtraError) as caught:
        ArmDynamics(load_robot_model("iiwa14"))
    _says_install(caught.value, Extra.ARM)
    assert main(["track", "--arm", "--emulate", "--duration", "1", "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert "track --arm needs the 'arm' extra (pinocchio)" in out["error"]


def test_dynamics_the_coupled_arm(monkeypatch):
    from lbrtrack.simulation.coupled import CoupledArmConfig, CoupledArmSimulator

    _missing(monkeypatch, "pinocchio")
    with pytest.raises(MissingExtraError) as caught:
        CoupledArmSimulator(CoupledArmConfig())
    assert "--arm-dynamics coupled" in _says_install(caught.value, Extra.DYNAMICS)


def test_the_monitor_skips_its_torque_sign_check_saying_why(monkeypatch):
    from lbrtrack.live.monitor import torque_sign_check

    _missing(monkeypatch, "pinocchio")
    out = torque_sign_check([0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.0], [0.0] * 7)
    assert out["result"] == "skipped"
    assert "pip install 'lbrtrack[arm]'" in out["reason"]


def test_natnet_source_and_receiver(monkeypatch):
    from lbrtrack.targets.sources import natnet_receiver
    from lbrtrack.targets.sources.natnet_source import import_natnet

    _missing(monkeypatch, "natnet")
    for call in (import_natnet, natnet_receiver._natnet):
        with pytest.raises(MissingExtraError) as caught:
            call()
        _says_install(caught.value, Extra.NATNET)


def test_mocap_source(monkeypatch):
    from lbrtrack.targets.sources.mocap_source import import_motioncapture

    _missing(monkeypatch, "motioncapture")
    with pytest.raises(MissingExtraError) as caught:
        import_motioncapture()
    assert "Vicon/Qualisys" in _says_install(caught.value, Extra.MOCAP)


def _small_log(path: Path) -> None:
    from lbrtrack.recording import write_log

    t = np.arange(50) * 1e-3
    zero = np.zeros_like(t)
    write_log(path, {"t": t, "tau_d": zero, "theta_m": zero, "tau_J": zero})


@pytest.mark.parametrize(("module", "what"), [("mcap", "an MCAP log"), ("mcap_ros2", "ROS 2")])
def test_logs_an_mcap_log_without_mcap_or_its_ros_support(
    monkeypatch, tmp_path, capsys, module, what
):
    pytest.importorskip("mcap")
    pytest.importorskip("mcap_ros2")
    csv = tmp_path / "a.csv"
    _small_log(csv)
    _missing(monkeypatch, module)
    target = tmp_path / "a.mcap"
    assert main(["convert", str(csv), str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    assert what in err[0] and "pip install 'lbrtrack[logs]'" in err[0]
    assert not target.exists()


def test_logs_the_live_view_without_foxglove(monkeypatch):
    from lbrtrack.recording.view import LiveView

    _missing(monkeypatch, "foxglove")
    with pytest.raises(MissingExtraError) as caught:
        LiveView(("t", "tau_d", "theta_m", "tau_J"), port=0).start()
    assert caught.value.module == "foxglove"
    assert _says_install(caught.value, Extra.LOGS).startswith("--view needs")


@pytest.mark.parametrize(
    ("argv", "module", "extra", "what"),
    [
        (["emulate", "--arm-dynamics", "coupled", "--duration", "1", "--lockstep"], "pinocchio",
         Extra.DYNAMICS, "the coupled arm (--arm-dynamics coupled)"),
        (["track", "--emulate", "--source", "natnet:127.0.0.1", "--body", "hand", "--duration",
          "1"], "natnet", Extra.NATNET, "the NatNet source"),
    ],
)  # fmt: skip
def test_the_command_line_names_the_extra_in_one_line(
    argv, module, extra, what, monkeypatch, capsys
):
    _missing(monkeypatch, module)
    assert main([*argv, "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["error"].startswith(f"{what} needs the '{extra.value}' extra ({module})")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and install_line(extra) in err[0]
