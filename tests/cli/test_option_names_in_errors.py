"""A bad value that reaches the run settings, the target settings or a trajectory is reported
under the option the user typed, never the Python class (exit 2, one line)."""

import json

import pytest

from lbrtrack.cli.main import main
from lbrtrack.errors import FieldError, ParameterError
from lbrtrack.live.settings import RunSettings, TargetSettings
from lbrtrack.trajectories import MinimumJerk

CLASS_NAMES = ("RunSettings", "TargetSettings", "PathSource", "ArmConditioningConfig",
               "CoupledArmConfig", "trajectory parameter", "payload:")  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["track", "--latency", "-1"], "--latency: must be a finite number >= 0 s, got -1.0"),
        (["track", "--latency", "nan"], "--latency: must be finite, got nan"),
        (["track", "--arm", "--latency", "-1"], "--latency: must be a finite number >= 0 s"),
        (["track", "--source", "udp:0", "--local", "no.such.host.invalid"], "--local: cannot open"),
        (["track", "--arm", "--load-error", "-2"], "--load-error: expected a fraction > -1"),
        (["track", "--arm", "--payload-mass", "-1"], "--payload-mass: expected a finite"),
        (["track", "--arm", "--offset", "nan", "0", "0"], "--offset: expected a finite number"),
        (["run", "--cycles", "0"], "--cycles: must be an integer >= 1, got 0"),
        (["run", "--rise-time", "5"], "--rise-time: must be in [0, half_period=0.5] s"),
        (["run", "--amplitude", "nan"], "--amplitude: must be finite, got nan"),
        (["run", "--trajectory", "minimum-jerk", "--amplitude", "inf"], "--amplitude: must be"),
        (["run", "--start", "-1"], "--start: expected a finite number >= 0"),
        (["run", "--duration", "-1"], "--duration: expected a finite number > 0, got -1"),
    ],
)  # fmt: skip
def test_the_error_names_the_option(argv, expected, capsys):
    assert main([*argv, "--emulate", "--json"]) == 2
    error = json.loads(capsys.readouterr().out)["error"]
    assert expected in error
    assert not any(name in error for name in CLASS_NAMES), error


def test_the_python_api_still_names_the_field():
    with pytest.raises(FieldError, match="RunSettings: 'duration' must be > 0 s, got -1") as info:
        RunSettings("fsf", MinimumJerk(0.0, 0.1, 1.0), duration=-1)
    assert (info.value.field, info.value.problem) == ("duration", "must be > 0 s, got -1")
    assert isinstance(info.value, ParameterError)
    with pytest.raises(FieldError, match="TargetSettings: 'latency'"):
        TargetSettings(latency=-0.1)
    with pytest.raises(FieldError, match="'ripple_compensation' 'spatial' needs a 'ripple'"):
        RunSettings("fsf", MinimumJerk(0.0, 0.1, 1.0), ripple_compensation="spatial")
