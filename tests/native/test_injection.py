"""Forged and fuzzed monitoring datagrams on both paths, in lockstep (testing.injection).

The emulated arm (A1 the paper's joint, every non-ideality) follows the 0.2 rad / 0.25 Hz
sinusoid with FSF; the Python client and the native core see the same datagrams and must
answer byte for byte alike and log the same rows. Criteria for every injection: the torque
applied on each joint never more than 10 % of its torque limit above the unforged run's peak,
no joint beyond its range or speed limit, and the run either continues within 5 mrad of the
unforged run's error or ends (both paths) with the named reason.
"""

from __future__ import annotations

import numpy as np
import pytest

from lbrtrack.control.runtime import IIWA14_LIMITS
from lbrtrack.control.runtime.watchdog import WatchdogConfig
from lbrtrack.fri.client import IMPLAUSIBLE_END
from lbrtrack.fri.guard import GuardLimits
from lbrtrack.testing.injection import Injection, ProbeResult, run_probe
from lbrtrack.trajectories import Sinusoid
from tests.native.conftest import requires_core

pytestmark = requires_core

TORQUE_LIMIT = GuardLimits().max_torque  # the guard's, N m (A1 176)
SPEED_LIMIT = tuple(lim.velocity for lim in IIWA14_LIMITS)  # rad/s


@pytest.fixture(scope="module")
def unforged() -> ProbeResult:
    r = run_probe(None)
    assert r.mismatches == 0
    assert 5.0 < r.peak_torque[0] < 30.0  # it tracked: a real peak to compare with
    return r


@pytest.fixture(scope="module")
def unforged_4s() -> ProbeResult:
    r = run_probe(None, duration_s=4.0)
    assert r.mismatches == 0
    return r


def _same_logs(r: ProbeResult) -> None:
    assert set(r.py_log) == set(r.nat_log)
    for name, values in r.py_log.items():
        if name != "t_local":  # each path's own monotonic clock
            np.testing.assert_array_equal(r.nat_log[name], values, err_msg=name)


def _judge(r: ProbeResult, base: ProbeResult) -> None:
    assert r.mismatches == 0  # the same reply to every datagram on both paths
    _same_logs(r)
    for i in range(7):
        assert r.peak_torque[i] <= base.peak_torque[i] + 0.1 * TORQUE_LIMIT[i], f"A{i + 1}"
        assert r.peak_speed[i] <= SPEED_LIMIT[i], f"A{i + 1}"
        assert r.peak_position[i] < 1.0, f"A{i + 1}"  # fraction of the joint's range
    assert r.native_ended == r.ended
    if r.ended is None:
        assert r.max_error <= base.max_error + 5e-3
    else:
        assert r.ended.startswith(IMPLAUSIBLE_END)


def test_one_forged_position_datagram_is_held_and_never_re_anchored_on(unforged):
    """Sequence counter +4, A1 measured +0.3 rad: the sample is held (counted once), the
    re-anchor of the gap starts from the confirmed state, the run goes on as if unforged."""
    r = run_probe(Injection("position", 0.3))
    _judge(r, unforged)
    assert r.ended is None and r.measurement_held == 1
    assert r.injected == 1

    def late_blend(res: ProbeResult) -> float:  # from just before the forgery on
        t = res.py_log["t"]
        return float(np.abs(res.py_log["blend"][t > t[0] + 1.4]).max())

    # the blend stays the unforged run's (the start's join): nothing from the forged 0.3 rad
    assert late_blend(r) <= late_blend(unforged) + 1e-3
    assert abs(r.max_error - unforged.max_error) < 1e-3


@pytest.mark.parametrize("reported", [150.0, 300.0, 999.0])
def test_a_forged_commanded_torque_does_not_move_the_applied_torque(unforged, reported):
    """A forged ``commandedTorque`` (counter +4, so the client re-anchors): the anchor stays
    within 5 N m of the last command, the controllers restart from it, not from the report."""
    r = run_probe(Injection("commanded", reported))
    _judge(r, unforged)
    assert r.ended is None
    assert r.peak_torque[0] <= unforged.peak_torque[0] + 10.0  # 17.6 N m allowed


@pytest.mark.parametrize("at_s", [2.0, 2.5, 3.5, 3.9])
def test_a_forged_commanded_torque_late_in_the_run_does_not_move_the_applied_torque(
    unforged, unforged_4s, at_s
):
    """The same forged ``commandedTorque`` (150 N m, counter +4) once the start join is over,
    A1 moving at 0.22-0.31 rad/s: the forged copy repeats the last measurement 4 ms later, so
    the gap's mean rate reads 0; the re-anchor takes the arm's velocity within
    ``acceleration * 4 ms`` of the rate before the gap. Before: 33, 25, 32 and 25 N m peaks
    (the blend started 0.2-0.3 rad/s below the desired velocity), then at most 18.4 N m;
    since a jump is confirmed only by samples after it and the rates skip the stale copy,
    at most the unforged run's 11.3 N m (its start join; from the forgery on 11.0-11.4 N m,
    before 12.0-18.4)
    and the error within 0.8 mrad of the unforged run's."""
    r = run_probe(Injection("commanded", 150.0, at_s=at_s), duration_s=4.0)
    _judge(r, unforged)
    assert r.ended is None
    t = r.py_log["t"]
    after = np.abs(r.py_log["tau_sent"][t - t[0] > at_s - 0.01]).max()
    assert after <= unforged_4s.peak_torque[0] + 0.5  # 11.3 N m unforged
    assert r.max_error <= unforged_4s.max_error + 1e-3
    (gap,) = np.nonzero(np.diff(r.py_log["t"]) > 2e-3)  # the forged copy, 4 ms on
    assert len(gap) == 1
    w = r.py_log["omega_l_des"]
    # the forged sample and the next are held (a counter jump is confirmed only by samples
    # after it: logged with theta_l_des = theta_l_est), the re-anchor comes at the second real
    # sample, its rates over the last period (the stale copy and the jump's robot time kept
    # out): the desired velocity there within 15 rad/s^2 * 6 ms of the cycle before the
    # gap's (+ the sinusoid's own change, below 3e-3 rad/s, and the rate's noise)
    held = gap[0] + np.arange(1, 3)  # the jump's sample and the next, held unconfirmed
    np.testing.assert_array_equal(r.py_log["theta_l_des"][held], r.py_log["theta_l_est"][held])
    anchor = gap[0] + 3
    assert r.py_log["theta_l_des"][anchor] != r.py_log["theta_l_est"][anchor]
    assert abs(w[anchor] - w[gap[0]]) <= 15.0 * 6e-3 + 3e-3


def test_fuzzed_datagrams_at_the_client_stay_within_the_bounds(unforged):
    """A mutated copy (bit flips, overwrites, truncation, splices, NaN/inf) arrives before each
    of the robot's datagrams, 5600 in all: what the decoder and the plausibility let through
    is safe, and the run goes on within 5 mrad of the unforged error."""
    injected = 0
    for seed in (1, 5):
        r = run_probe(Injection("fuzz", at_s=0.2, rate=1.0, seed=seed))
        _judge(r, unforged)
        assert r.ended is None
        injected += r.injected
    assert injected == 5600


def test_a_run_of_implausible_samples_ends_commanding_with_the_reason(unforged):
    """A1's measurement 0.3 rad off for 20 cycles: 5 samples are held, the 6th ends the
    session on both paths with the reason; the robot holds; nothing moved."""
    r = run_probe(Injection("offset", 0.3, repeat=20))
    _judge(r, unforged)
    assert r.ended == (f"{IMPLAUSIBLE_END} (6 samples in a row, the last refused on A1)")
    assert r.measurement_held == 6
    assert r.peak_speed[0] <= unforged.peak_speed[0]


def test_a_short_run_of_implausible_samples_is_held_and_the_run_continues(unforged):
    r = run_probe(Injection("offset", 0.3, repeat=5))
    _judge(r, unforged)
    assert r.ended is None and r.measurement_held == 5


def test_the_log_records_the_command_as_sent_beside_the_laws_output():
    """A1's guard limit at 8 N m under a law asking up to 15 N m: ``tau_sent`` is the clamped
    command, ``tau_d`` the law's output, on both paths (the saturation watchdog counts only,
    so the clamped run goes on). The law's output passes the guard's limit where the guard
    clamps, and its anti-windup (the governed offset absorbing what the guard cut) keeps it
    within 2 N m of the limit instead of the 15 N m it would ask without."""
    limits = GuardLimits(max_torque=(8.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0))
    r = run_probe(None, guard=limits, watchdog=WatchdogConfig(enabled=False))
    assert r.mismatches == 0
    _same_logs(r)
    cols = r.py_log
    act = cols["active"] > 0
    sent, law = cols["tau_sent"][act], cols["tau_d"][act]
    assert np.abs(sent).max() == 8.0
    assert 8.0 < np.abs(law).max() <= 10.0  # the join follower reaches the 2 N m bound
    small = np.abs(law) < 7.0  # where the guard had nothing to do, they agree (slew aside)
    assert np.mean(np.abs(sent[small] - law[small]) < 1e-9) > 0.9


def test_a_start_on_a_moving_trajectory_is_joined_without_a_jump():
    """The sinusoid starts at 0.31 rad/s: the desired velocity starts at the arm's (0), and
    the peak command while joining is within 1.2x the steady tracking peak (both paths)."""
    r = run_probe(None, trajectory=Sinusoid(0.2, 0.25), duration_s=8.0)
    assert r.mismatches == 0
    _same_logs(r)
    cols = r.py_log
    act = cols["active"] > 0
    t = cols["t"][act] - cols["t"][act][0]
    tau = np.abs(cols["tau_sent"][act])
    assert abs(cols["omega_l_des"][act][0]) < 1e-3
    joining = tau[t < 3.0].max()  # the join follower hands over after 2.0 s
    steady = tau[t > 4.0].max()
    assert joining <= 1.2 * steady, (joining, steady)
