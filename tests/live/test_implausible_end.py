"""A run whose measurements turn implausible ends safely, with the reason, on both paths.

The lockstep emulator is honest, so the plausibility bound is made too tight for the motion
(0.05 rad/s, no sensor allowance): once A1 moves faster, its samples are held, and the sixth in
a row ends the session; the verdict names it (``run`` and ``track`` exit 1).
"""

from __future__ import annotations

import pytest

from lbrtrack.fri.client import IMPLAUSIBLE_END
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.harness.emulated import EMULATED
from lbrtrack.live import LinkSettings, run_tracking_session
from lbrtrack.live.verdict import session_failures
from lbrtrack.trajectories import Sinusoid
from tests.native.conftest import requires_core

TIGHT = GuardLimits(max_measured_velocity=0.05, measured_position_noise=1e-6)


@pytest.mark.parametrize("native", [False, pytest.param(True, marks=requires_core)])
def test_implausible_measurements_end_the_run_with_the_reason(native):
    link = LinkSettings(gap_timeout_s=30.0, guard=TIGHT, harness=EMULATED)
    result = run_tracking_session(
        "fsf", Sinusoid(0.2, 0.25, duration=2.0), link=link, handle_sigint=False, native=native
    )
    s = result.as_dict()
    reason = f"{IMPLAUSIBLE_END} (6 samples in a row, the last refused on A1)"
    assert s["ended"] == reason
    assert s["measurement_held"] == 6
    assert s["active_s"] < 1.0  # commanding ended early: the robot's own hold took over
    assert f"session ended: {reason}" in session_failures(result.summary, 2.0)
    assert s["emulator"]["safety_stops"] == 0
