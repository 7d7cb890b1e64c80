"""The arm joins its live targets at the start of commanding within the reference bounds.

``track --arm --emulate --lockstep-targets --source synthetic --duration 1`` (fsf with the
arm's acceleration feedforward and the model feedforward, as the command runs it): the
synthetic hand rests until 0.5 s, with its tremor, while commanding starts at 0.43 s. The
joint targets then carried the tremor's acceleration at the 12 rad/s^2 clip, stepping each
tick, and the start's re-anchor blend (which cancels the target's acceleration at the
start) added its overshoot: A4's desired acceleration passed the controllers' 15 rad/s^2
plausibility bound at 0.518 s and the watchdog stopped the run. With the conditioner's
jerk-limited follower the desired motion of every joint stays continuous and within the
bounds, on both loops.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from lbrtrack.control.runtime.feedforward import Feedforward
from lbrtrack.control.runtime.limits import IIWA14_LIMITS
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live.arm_session import (
    ArmTargetSettings,
    arm_columns,
    arm_conditioning,
    run_arm_session,
)
from lbrtrack.live.link import LinkSettings
from lbrtrack.live.settings import RunSettings, TargetSettings

DT = 1e-3  # the emulator's send period, s


def _run(native: bool, seed: int, duration: float):
    settings = RunSettings(
        "fsf",
        TargetSettings(source=f"synthetic3d:{seed}"),
        link=LinkSettings(harness=EMULATED),
        duration=duration,
        native=native,
        handle_sigint=False,
        controller_options={"feedforward": Feedforward("model")},
    )
    arm = ArmTargetSettings(conditioning=arm_conditioning("fsf"), lockstep=True)
    return run_arm_session(settings, arm)


@pytest.mark.parametrize("native", [False, True], ids=["python", "native"])
@pytest.mark.parametrize(("seed", "duration"), [(0, 1.0), (1, 1.5)])
def test_the_arm_joins_a_resting_hand_within_the_reference_bounds(
    native: bool, seed: int, duration: float
) -> None:
    from lbrtrack import native as native_core

    if native and native_core._core is None:
        pytest.skip("the native core is not built (no C++ compiler at install)")
    result = _run(native, seed, duration)
    s = result.as_dict()
    assert s["loop"] == ("native" if native else "python")
    assert s["ended"] == "done" and s["active_s"] == pytest.approx(duration, abs=0.01)
    assert s["faults"] == [] and s["faults_other_joints"] == []
    assert s["watchdog"]["trips"] == 0
    _, des = arm_columns(result.log)
    active = result.log.column("active") > 0.5
    first = int(np.argmax(active))
    assert first > 300 and np.all(active[first:])  # commanding starts at about 0.43 s
    d = des[first:]
    vel = np.diff(d, axis=0) / DT
    acc = np.diff(d, n=2, axis=0) / DT**2
    jerk = np.diff(d, n=3, axis=0) / DT**3
    # the desired motion starts at rest where the arm is, continuous in velocity: the largest
    # change of the velocity in one cycle is its acceleration bound times the cycle
    assert np.max(np.abs(vel[0])) < 0.02
    lim = IIWA14_LIMITS[0]
    assert np.max(np.abs(acc)) < 0.8 * lim.acceleration  # 12 of 15 rad/s^2
    assert np.max(np.abs(jerk)) < 0.25 * lim.jerk  # 2500 of 1e4 rad/s^3
    assert np.all(np.max(np.abs(vel), axis=0) < [v.velocity for v in IIWA14_LIMITS])


def test_a_run_shorter_than_the_settling_time_says_it_has_no_flange_figures(capsys) -> None:
    """0.5 s of commanding against a 0.5 s settling time: no row to measure the flange on, so
    the figures are NaN (never a mean of an empty slice) and the printout says why."""
    import warnings

    from lbrtrack.cli.main import main

    argv = ["track", "--arm", "--emulate", "--lockstep-targets", "--source", "synthetic"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert main([*argv, "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "no flange figures: commanding ended within the settling time" in out
    assert "nan" not in out
