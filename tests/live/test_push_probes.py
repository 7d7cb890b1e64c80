"""A push on A1's link during a run through FRI (the in-process lockstep emulator), on every
torque-mode law and both loops: by default the watchdog ends commanding (no reply after the
trip, the run fails with the reason); with the watchdog relaxed the law itself recovers.

The push is the emulator's own (``EmulatorConfig.pushes``, what ``run --emulate --push`` sets):
a :class:`~lbrtrack.simulation.disturbance.PushSchedule` on its robot time."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.control.runtime.watchdog import WatchdogConfig
from lbrtrack.experiments.recovery import TORQUE_LAWS
from lbrtrack.harness.emulated import EMULATED, default_emulator
from lbrtrack.live import LinkSettings, run_tracking_session
from lbrtrack.live.verdict import session_failures
from lbrtrack.native import why_not
from lbrtrack.simulation.disturbance import Push, PushSchedule
from lbrtrack.trajectories import Sinusoid

#: The push starts once the run tracks its path: the sinusoid is already moving at the first
#: sample, and the start join (its acceleration within the blend's ``start_acceleration``)
#: takes about a second to reach it.
START = 1.6
RUN_S = 3.5
LOCKSTEP = LinkSettings(gap_timeout_s=30.0, harness=EMULATED)
PATHS = [pytest.param(False, id="python"), pytest.param(True, id="native")]


def pushed_link(torque: float, duration: float) -> LinkSettings:
    """The lockstep emulated link whose emulator pushes A1's link by ``torque`` N m for
    ``duration`` s from START s of its own time (``run --emulate --push``)."""
    pushes = PushSchedule((Push(torque, START, duration),))
    return replace(LOCKSTEP, emulator=default_emulator(pushes=pushes))


def _run(link, law, native, watchdog=None, duration=RUN_S):
    if native and why_not():
        pytest.skip(why_not())
    kw = {} if watchdog is None else {"watchdog": watchdog}
    return run_tracking_session(
        law,
        Sinusoid(0.2, 0.25),
        link=link,
        duration=duration,
        handle_sigint=False,
        native=native,
        **kw,
    )


def _recovered_s(r, end):
    """Seconds after ``end`` until A1 is back within 5 mrad of its path and the command below
    60 N m for good (None: not by the end of the run)."""
    a = r.active
    t = r.log.t[a]
    tau = r.log.tau_d[a]
    err = (r.column("theta_l_des") - r.truth["theta_l_true"])[a]
    bad = np.flatnonzero((t >= end) & ((np.abs(err) > 5e-3) | (np.abs(tau) > 60.0)))
    if bad.size and bad[-1] == t.size - 1:
        return None
    return float(t[bad[-1]] - end) if bad.size else 0.0


#: What the default watchdog does with each probe: the PD laws ride out 150 N m x 100 ms
#: (their command is limited for less than 50 ms in a row) and recover; every other case ends
#: commanding.
RIDES_OUT = {("pd", 150.0), ("pd-stiffness", 150.0)}


@pytest.mark.parametrize("native", PATHS)
@pytest.mark.parametrize("law", TORQUE_LAWS)
@pytest.mark.parametrize(("torque", "length"), [(150.0, 0.1), (300.0, 0.2)])
def test_a_push_is_recovered_or_ends_commanding_safely(law, native, torque, length):
    r = _run(pushed_link(torque, length), law, native)
    s = r.as_dict()
    failures = session_failures(r.summary, planned_s=RUN_S)
    if (law, torque) in RIDES_OUT:
        assert s["ended"] == "done" and failures == [] and s["watchdog"]["trips"] == 0
        assert s["saturated_cycles"] > 0 and s["watchdog"]["longest_saturation_cycles"] < 50
        recovered = _recovered_s(r, START + length)
        assert recovered is not None and recovered < 1.0
        return
    assert s["ended"] == "watchdog" and s["watchdog"]["reason"] == "saturation"
    # the command was limited for the watchdog's 50 ms, no longer: then no reply
    t = r.log.t[r.active]
    assert START < s["watchdog"]["t_trip"] < START + 0.15
    assert t[-1] == pytest.approx(s["watchdog"]["t_trip"], abs=1.5e-3)
    assert s["saturated_cycles"] < 80 and s["watchdog"]["trips"] == 1
    assert failures[0] == "session ended: watchdog"
    assert any(f.startswith("watchdog tripped (saturation") for f in failures)


@pytest.mark.parametrize("native", PATHS)
@pytest.mark.parametrize("law", ["pd", "fsf", "model-based"])
def test_with_the_watchdog_relaxed_the_law_recovers_from_the_push(law, native):
    """150 N m x 100 ms (the guard's A1 limit is 176 N m): back within 5 mrad of the path and
    the command below 60 N m 0.2-0.22 s after the push's end, no cycle; the run completes."""
    r = _run(
        pushed_link(150.0, 0.1), law, native, WatchdogConfig(saturation_time=2.0, error_bound=2.0)
    )
    s = r.as_dict()
    assert s["ended"] == "done" and session_failures(r.summary, planned_s=RUN_S) == []
    assert s["watchdog"]["saturated_cycles"] > 50  # it did saturate
    recovered = _recovered_s(r, START + 0.1)
    assert recovered is not None and 0.15 < recovered < 0.3
    a = r.active
    assert np.max(np.abs(r.log.tau_d[a][r.log.t[a] > START + 1.1])) < 30.0


def test_without_the_offset_the_same_push_through_fri_never_recovers():
    """The literal law (``recovery=False``) and the relaxed watchdog: a 200 N m x 150 ms push
    (one the governed law rides out, tests above and docs/controllers.md) starts the
    full-torque cycle at the guard's 176 N m, to the end of the run."""
    r = run_tracking_session(
        "fsf",
        Sinusoid(0.2, 0.25),
        link=pushed_link(200.0, 0.15),
        duration=RUN_S,
        handle_sigint=False,
        native=False,
        controller_options={"recovery": False},
        watchdog=WatchdogConfig(saturation_time=5.0, error_bound=5.0),
    )
    assert _recovered_s(r, START + 0.1) is None
    a = r.active
    late = r.log.tau_d[a][r.log.t[a] > START + 1.1]
    assert np.max(late) == pytest.approx(176.0) and np.min(late) == pytest.approx(-176.0)
