"""Target conditioning: latency, prediction, limits, jump/NaN rejection, watchdog hold."""

import math

import numpy as np
import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.targets.conditioning import ConditioningConfig, TargetConditioner
from lbrtrack.targets.latency import LatencyEstimator
from lbrtrack.targets.mapping import A1PointingMapping
from lbrtrack.targets.sample import TargetSample
from lbrtrack.targets.sources.paced import PathSource
from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

from .helpers import run_lockstep

R = 0.8  # tip radius used throughout, m


class ArcPath:
    """A hand on a circle about the A1 axis at azimuth ``azimuth(t)`` (rad)."""

    def __init__(self, azimuth, duration, distance=0.9, height=0.3):
        self.azimuth, self.duration, self.d, self.h = azimuth, duration, distance, height

    def positions(self, times):
        a = self.azimuth(np.asarray(times, float))
        return np.column_stack((self.d * np.cos(a), self.d * np.sin(a), np.full(a.shape, self.h)))


def hand_source(path, latency=0.02, rate=120.0, **kw):
    return PathSource(path, rate_hz=rate, latency=latency, processing=latency, **kw).start(0.0)


def conditioner(theta0=0.0, **cfg):
    return TargetConditioner(
        A1PointingMapping(tip_radius=R), ConditioningConfig(**cfg), theta0=theta0
    )


V_TOL = 1.0 + 1e-4  # the jerk-aware velocity guard is exact to 0.01 % between ticks


# -- latency --------------------------------------------------------------------------------
def test_latency_is_measured_from_the_stream_timestamps():
    """Sender clock 12345 s ahead; 6 ms tracker processing; 0.3 ms + jitter on the wire."""
    rng = np.random.default_rng(1)
    est = LatencyEstimator(window=5.0, transit_floor=0.0003)
    lat = []
    for i in range(1200):
        t_cap = i / 120.0
        wire = 0.0003 + rng.exponential(0.001)
        s = TargetSample(i, t_cap + 12345.0, t_cap + 12345.006, t_cap + 0.006 + wire, 0, 0, 0)
        t_local, latency = est.update(s)
        lat.append((latency, 0.006 + wire, t_local - t_cap))
    lat = np.array(lat[120:])
    # after the first second the floor has met a near-minimal delivery
    assert np.max(np.abs(lat[:, 0] - lat[:, 1])) < 2e-4
    assert np.max(np.abs(lat[:, 2])) < 2e-4
    stats = est.stats()
    assert stats.median == pytest.approx(0.006 + 0.0003 + 0.001 * math.log(2), abs=3e-4)
    assert stats.p95 > stats.median


def test_latency_without_send_time_is_the_part_above_the_fastest_delivery():
    est = LatencyEstimator(window=5.0, transit_floor=0.004)
    for i in range(100):
        jitter = 0.002 if i % 2 else 0.0
        est.update(TargetSample(i, i / 100.0 - 50.0, None, i / 100.0 + 0.01 + jitter, 0, 0, 0))
    assert est.stats().maximum == pytest.approx(0.006, abs=1e-9)  # 4 ms floor + 2 ms jitter
    assert est.stats().median == pytest.approx(0.006, abs=1e-9)


# -- prediction -----------------------------------------------------------------------------
def test_prediction_compensates_latency_on_a_synthetic_hand():
    hand = SyntheticHand(SyntheticHandConfig(seed=4, duration=12.0))
    truth = lambda t: hand.cylindrical(t)[:, 0]  # noqa: E731 - voluntary motion, no tremor
    errors = {}
    for predict in (True, False):
        src = hand_source(hand, latency=0.025, noise=1e-4, seed=2)
        cond = TargetConditioner(
            A1PointingMapping(tip_radius=R), ConditioningConfig(predict=predict), theta0=0.0
        )
        out = run_lockstep(src.pending, cond, 12.0)
        keep = out["t"] > 2.0
        e = out["theta"][keep] - truth(out["t"][keep])
        errors[predict] = (np.sqrt(np.mean(e**2)), np.max(np.abs(e)))
        assert cond.stats()["latency"]["median"] == pytest.approx(0.025, abs=1e-6)
    rms_pred, max_pred = errors[True]
    rms_lag, max_lag = errors[False]
    assert rms_lag > 8.0 * rms_pred
    assert rms_pred * R < 1.0e-3  # < 1 mm RMS at the tip despite 25 ms latency and tremor
    assert max_pred * R < 4.0e-3
    assert max_lag * R > 1.0e-2  # without prediction the lag alone costs over 1 cm


def test_target_is_smooth_and_consistent_while_tracking():
    hand = SyntheticHand(SyntheticHandConfig(seed=7, duration=8.0))
    cond = conditioner()
    out = run_lockstep(hand_source(hand, noise=1e-4, seed=3).pending, cond, 8.0)
    th, om, al, je, t = (out[k] for k in ("theta", "omega", "alpha", "jerk", "t"))
    assert set(out["status"][2000:]) == {"ok"}
    keep = t[1:] > 2.0
    dt = 0.001
    # between frames the target is a cubic; at each 120 Hz frame the filter's correction steps it
    step = (th[1:] - (th[:-1] + dt * (om[:-1] + dt * (0.5 * al[:-1] + dt * je[:-1] / 6.0))))[keep]
    frames = np.abs(step) > 1e-9
    assert 100 * 5.5 < frames.sum() <= 120 * 6 + 1
    assert np.sqrt(np.mean(step[frames] ** 2)) < 0.6e-3  # 0.5 mm at the tip
    assert np.max(np.abs(step)) < 2.0e-3
    # the velocity feedforward integrates to the angle's motion (0.25 s windows): the frame
    # corrections add up to a few percent of the path (the filter's velocity lags reach onsets)
    win = 250
    moved = th[win::win] - th[:-win:win]
    integral = np.add.reduceat(om[:-1] * dt, np.arange(0, len(om) - win, win))[: len(moved)]
    mismatch = np.abs(moved - integral)[8:]
    assert mismatch.sum() < 0.08 * np.abs(moved[8:]).sum()
    assert mismatch.max() < 8e-3
    # jerk stays at human-reach levels despite the tremor that passes (docs/targets.md)
    assert np.max(np.abs(je[1:][keep])) < 60.0


# -- limits ---------------------------------------------------------------------------------
def test_velocity_acceleration_and_jerk_limits_hold_on_a_too_fast_hand():
    fast = ArcPath(lambda t: 1.2 * np.clip((t - 0.5) / 0.4, 0.0, 1.0), duration=4.0)  # 3 rad/s
    cfg = dict(max_velocity=1.0, max_acceleration=6.0, max_jerk=80.0)
    cond = conditioner(**cfg)
    out = run_lockstep(hand_source(fast, latency=0.01).pending, cond, 4.0)
    assert np.max(np.abs(out["omega"])) <= 1.0 * V_TOL
    assert np.max(np.abs(out["alpha"])) <= 6.0 + 1e-9
    assert np.max(np.abs(out["jerk"])) <= 80.0 + 1e-9
    assert "velocity limited" in out["status"]
    assert out["theta"][-1] == pytest.approx(1.2, abs=1e-3)  # arrives, slower
    assert out["status"][-1] == "ok"


def test_joint_limit_clamps_the_target():
    beyond = ArcPath(lambda t: 0.2 + 0.4 * np.clip(t - 0.5, 0.0, 1.0), duration=3.0)
    cond = conditioner(theta0=0.2, theta_max=0.4)
    out = run_lockstep(hand_source(beyond).pending, cond, 3.0)
    assert np.max(out["theta"]) <= 0.4 + 1e-3
    assert out["status"][-1] == "at joint limit"
    assert out["theta"][-1] == pytest.approx(0.4, abs=1e-4)


# -- bad samples ----------------------------------------------------------------------------
def steady_samples(extra):
    """A hand at rest at azimuth 0.3 plus the samples ``extra(i, t)`` may replace."""
    path = ArcPath(lambda t: np.full(np.shape(t), 0.3), duration=6.0)
    src = hand_source(path, latency=0.01)

    def samples_by(t):
        out = []
        for s in src.pending(t):
            out.append(extra(s) or s)
        return out

    return samples_by


def replace(s, **changes):
    fields = {k: getattr(s, k) for k in ("seq", "t_capture", "t_send", "t_receive", "x", "y", "z")}
    fields.update(changes)
    return TargetSample(**fields)


def test_nan_samples_are_rejected_and_said():
    cond = conditioner()
    t_nan = (2.0, 2.1)
    out = run_lockstep(
        steady_samples(
            lambda s: replace(s, x=math.nan) if t_nan[0] < s.seq / 120 < t_nan[1] else None
        ),
        cond,
        3.0,
    )
    assert np.all(np.isfinite(out["theta"]))
    assert cond.counters.nan == 11
    during = [st for t, st in zip(out["t"], out["status"], strict=True) if 2.05 < t < 2.1]
    assert set(during) == {"nan rejected"}
    assert out["status"][-1] == "ok"
    assert np.max(np.abs(out["theta"][out["t"] > 1.5] - 0.3)) < 1e-3


def test_sustained_nan_holds_with_the_reason():
    cond = conditioner()
    out = run_lockstep(
        steady_samples(lambda s: replace(s, y=math.nan) if s.seq / 120 > 2.0 else None), cond, 3.0
    )
    assert out["status"][-1] == "stale: nan rejected"
    assert out["omega"][-1] == 0.0 and out["alpha"][-1] == 0.0
    assert out["theta"][-1] == pytest.approx(0.3, abs=1e-3)


def test_a_jump_across_the_room_is_rejected():
    cond = conditioner()
    away = (-2.0, 1.5, 0.3)  # a reflection seen 3 m away, for two frames
    out = run_lockstep(
        steady_samples(lambda s: replace(s, x=away[0], y=away[1]) if s.seq in (300, 301) else None),
        cond,
        4.0,
    )
    assert cond.counters.jump == 2
    assert "jump rejected" in out["status"]
    assert np.max(np.abs(out["theta"][out["t"] > 1.5] - 0.3)) < 1e-3
    assert out["status"][-1] == "ok"


def test_a_real_relocation_is_reacquired_within_the_limits():
    """The hand is lost and found 1 rad away: after 5 agreeing frames the arm slews there."""
    cond = conditioner()
    moved = 0.9 * np.array([math.cos(1.3), math.sin(1.3)])
    out = run_lockstep(
        steady_samples(lambda s: replace(s, x=moved[0], y=moved[1]) if s.seq >= 240 else None),
        cond,
        6.0,
    )
    assert cond.counters.jump == 4 and cond.counters.reacquired == 1
    assert "reacquired after jump" in out["status"]
    cfg = cond.config
    assert np.max(np.abs(out["omega"])) <= cfg.max_velocity * V_TOL
    assert np.max(np.abs(out["alpha"])) <= cfg.max_acceleration + 1e-9
    assert out["theta"][-1] == pytest.approx(1.3, abs=1e-3)
    assert out["status"][-1] == "ok"


def test_a_far_future_capture_time_is_rejected_not_adopted():
    """One forged sample 1e6 s ahead: counted, and the hand is followed afterwards."""
    path = ArcPath(lambda t: 0.3 + 0.3 * np.clip(t - 2.5, 0.0, 1.0), duration=5.0)
    src = hand_source(path, latency=0.01)

    def samples_by(t):
        return [
            replace(s, t_capture=s.t_capture + 1e6, t_send=s.t_send + 1e6) if s.seq == 240 else s
            for s in src.pending(t)
        ]

    cond = conditioner()
    out = run_lockstep(samples_by, cond, 5.0)
    assert cond.counters.future == 1
    assert cond.counters.out_of_order == 0
    assert "capture time in the future" in out["status"]
    assert out["theta"][-1] == pytest.approx(0.6, abs=1e-3)
    assert out["status"][-1] == "ok"


def test_a_forged_first_stamp_is_outlived_by_the_real_clock():
    """The very first sample (which sets the clock offset) is 1e6 s ahead: after
    ``reacquire_samples`` consistent samples the real clock is adopted again."""
    path = ArcPath(lambda t: 0.3 + 0.3 * np.clip(t - 2.5, 0.0, 1.0), duration=5.0)
    src = hand_source(path, latency=0.01)

    def samples_by(t):
        return [
            replace(s, t_capture=s.t_capture + 1e6, t_send=s.t_send + 1e6) if s.seq == 0 else s
            for s in src.pending(t)
        ]

    cond = conditioner(theta0=0.3)
    out = run_lockstep(samples_by, cond, 5.0)
    assert cond.counters.clock_resyncs == 1
    assert cond.counters.out_of_order == cond.config.reacquire_samples - 1
    assert out["theta"][-1] == pytest.approx(0.6, abs=1e-3)
    assert out["status"][-1] == "ok"


def test_repeated_capture_times_never_resync_the_clock():
    cond = conditioner()
    run_lockstep(
        steady_samples(lambda s: replace(s, t_capture=5.0) if s.seq >= 240 else None), cond, 3.0
    )
    assert cond.counters.clock_resyncs == 0
    assert cond.counters.out_of_order > 100


def test_a_capture_time_within_the_clock_lead_is_accepted():
    cond = conditioner(max_clock_lead=0.05)
    out = run_lockstep(
        steady_samples(
            lambda s: (
                replace(s, t_capture=s.t_capture + 0.012, t_send=s.t_send + 0.012)
                if s.seq == 240
                else None
            )
        ),
        cond,
        3.0,
    )
    assert cond.counters.future == 0
    assert out["status"][-1] == "ok"


def test_a_hand_that_circled_behind_the_robot_is_followed_when_it_comes_back():
    """Azimuth 2.6 -> 2 pi - 0.5 the long way round (past +170 deg), then it stays there."""
    lap = ArcPath(
        lambda t: 2.6 + (2.0 * math.pi - 3.1) * np.clip((t - 1.0) / 4.0, 0.0, 1.0),
        duration=12.0,
    )
    cond = conditioner(theta0=2.6)
    out = run_lockstep(hand_source(lap).pending, cond, 12.0)
    cfg = cond.config
    assert np.max(out["theta"]) <= cfg.theta_max + 1e-3
    assert "at joint limit" in out["status"]
    # the hand at -0.5 rad is reachable: the arm slews there instead of staying pinned
    assert out["theta"][-1] == pytest.approx(-0.5, abs=1e-3)
    assert out["status"][-1] == "ok"
    assert np.max(np.abs(out["omega"])) <= cfg.max_velocity * V_TOL


# -- watchdog -------------------------------------------------------------------------------
def test_watchdog_holds_a_moving_target_when_the_stream_stops():
    moving = ArcPath(lambda t: 0.8 * np.sin(0.8 * t), duration=6.0)  # up to 0.64 rad/s
    src = hand_source(moving, latency=0.01)
    cut = 2.0
    cond = conditioner()
    out = run_lockstep(
        lambda t: src.pending(t) if t < cut else [],
        cond,
        4.0,
        source_status=lambda t: "ok" if t < cut else "unknown NatNet version 9.0",
    )
    t = out["t"]
    cfg = cond.config
    assert out["status"][-1] == "stale: unknown NatNet version 9.0"
    first_stale = t[out["status"].index("stale: unknown NatNet version 9.0")]
    assert cut + cfg.stale_after - 0.02 < first_stale < cut + cfg.stale_after + 0.03
    after = t > first_stale
    # ramps to a stop within the limits, then holds still
    assert np.max(np.abs(out["alpha"][after])) <= cfg.max_acceleration + 1e-9
    assert np.max(np.abs(out["jerk"][after])) <= cfg.max_jerk + 1e-9
    assert out["omega"][-1] == 0.0
    assert np.ptp(out["theta"][t > 3.5]) == 0.0
    # stopping distance: the speed at cut-off, braked within the limits, not a runaway
    speed = abs(0.64 * math.cos(0.8 * cut))
    assert abs(out["theta"][-1] - 0.8 * math.sin(0.8 * cut)) < speed * 0.4


def test_stale_reason_without_a_source_reason():
    cond = conditioner()
    src = hand_source(ArcPath(lambda t: 0.1 + 0 * t, duration=1.0))
    out = run_lockstep(src.pending, cond, 1.6)
    assert out["status"][0] == "stale: no sample yet"
    assert out["status"][-1].startswith("stale: no sample for 0.")


def test_stream_returning_after_a_hold_is_reacquired_smoothly():
    path = ArcPath(lambda t: 0.5 * np.sin(t), duration=8.0)
    src = hand_source(path, latency=0.01)
    cond = conditioner()
    out = run_lockstep(
        lambda t: [s for s in src.pending(t) if not 2.0 < s.seq / 120 < 3.0], cond, 8.0
    )
    assert "reacquiring" in out["status"]
    dv = np.abs(np.diff(out["omega"][out["t"] > 1.0]))
    assert np.max(dv) < 0.02  # no velocity steps through hold and reacquisition
    assert out["status"][-1] == "ok"
    assert out["theta"][-1] == pytest.approx(0.5 * math.sin(out["t"][-1]), abs=2e-3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tick_period": 0.0}, "tick_period"),
        ({"max_velocity": -1.0}, "max_velocity"),
        ({"stale_after": 0.001}, "stale_after"),
        ({"theta_min": 1.0, "theta_max": 0.5}, "theta_min"),
        ({"reacquire_samples": 0}, "reacquire_samples"),
        ({"filter_bandwidth_hz": math.inf}, "filter_bandwidth_hz"),
    ],
)
def test_bad_config_is_rejected(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ConditioningConfig(**kwargs)


def test_a_falling_delivery_floor_does_not_disturb_the_filter():
    """The first frames arrive 30 ms late, later ones 2 ms: the clock offset drops by more
    than a frame interval, which must move only the prediction horizon, not the filter."""
    az = lambda t: 0.2 + 0.3 * t  # noqa: E731 - a steady 0.3 rad/s turn
    samples = []
    for i in range(480):
        t = i / 120
        late = 0.030 if i < 24 else 0.002
        a = az(t)
        samples.append(
            TargetSample(
                i, 500.0 + t, 500.0 + t + 0.001, t + late, 0.9 * math.cos(a), 0.9 * math.sin(a), 0.3
            )
        )
    queue = iter(samples)
    pending = [next(queue)]

    def samples_by(now):
        out = []
        while pending and pending[0].t_receive <= now:
            out.append(pending.pop())
            nxt = next(queue, None)
            if nxt is not None:
                pending.append(nxt)
        return out

    cond = conditioner(theta0=0.2)
    out = run_lockstep(samples_by, cond, 4.0)
    assert np.all(np.isfinite(out["theta"]))
    late = out["t"] > 2.5
    assert np.max(np.abs(out["theta"][late] - az(out["t"][late]))) < 1e-3
    # 1 ms tracker processing is measured; the 1 ms fastest transit is the unobservable floor
    assert cond.stats()["latency"]["median"] == pytest.approx(0.001, abs=1e-6)


def _sine_response(f, predict, latency=0.02, amplitude=1e-3):
    path = ArcPath(lambda t: 0.3 + amplitude * np.sin(2 * np.pi * f * t), duration=6.0)
    out = run_lockstep(
        hand_source(path, latency=latency).pending, conditioner(0.3, predict=predict), 6.0
    )
    t = out["t"]
    keep = t > 2.0
    M = np.column_stack(
        (np.sin(2 * np.pi * f * t[keep]), np.cos(2 * np.pi * f * t[keep]), np.ones(keep.sum()))
    )
    c, *_ = np.linalg.lstsq(M, out["theta"][keep], rcond=None)
    return np.hypot(c[0], c[1]) / amplitude, np.degrees(np.arctan2(c[1], c[0]))


@pytest.mark.parametrize("f", [0.5, 1.0])
def test_voluntary_frequencies_pass_without_lag_after_prediction(f):
    gain, phase = _sine_response(f, predict=True)
    assert gain == pytest.approx(1.0, abs=0.03)
    assert abs(phase) < 3.0
    _, lag = _sine_response(f, predict=False)
    assert lag < -360 * f * 0.02 * 0.8  # without prediction: at least most of the 20 ms delay


# -- tremor and the jerk estimate -------------------------------------------------------------
def _synthetic_run(seed, duration=6.0, **cfg):
    """The conditioned synthetic hand (12 ms latency, 8 ms of it the tracker's processing, the
    4 ms transit given as the floor, 0.1 mm noise) and the hand's true A1 angle, at 1 kHz."""
    hand = SyntheticHand(SyntheticHandConfig(seed=seed, duration=duration))
    mapping = A1PointingMapping(tip_radius=R)
    src = PathSource(hand, latency=0.012, processing=0.008, noise=1e-4, seed=seed + 1)
    theta0 = float(hand.cylindrical(np.array([0.0]))[0, 0])
    cond = TargetConditioner(mapping, ConditioningConfig(transit_floor=0.004, **cfg), theta0=theta0)
    out = run_lockstep(src.start(0.0).pending, cond, duration)
    truth = np.empty(out["t"].size)
    previous = theta0
    for i, p in enumerate(hand.positions(out["t"])):
        previous = mapping.angle(p, previous)
        truth[i] = previous
    return out, truth


def _band_rms(x, lo=7.5, hi=12.5, dt=1e-3):
    """RMS of ``x``'s content in ``lo..hi`` Hz (FFT mask)."""
    spectrum = np.fft.rfft(x - np.mean(x))
    f = np.fft.rfftfreq(x.size, dt)
    spectrum[(f < lo) | (f > hi)] = 0.0
    return float(np.sqrt(np.mean(np.fft.irfft(spectrum, x.size) ** 2)))


@pytest.mark.parametrize("seed", [3, 4])
def test_a_tremor_resonator_halves_the_prediction_error(seed):
    """The tremor (0.3 mm RMS at 8-12 Hz) estimated beside the voluntary motion and left out of
    the target: tip error against the hand (tremor included) RMS 0.81 -> 0.46 mm (seed 3),
    0.73 -> 0.40 mm (seed 4); the target's 7.5-12.5 Hz content against the voluntary motion
    halves, 0.93 -> 0.47 mrad (seed 3; the tremor's own: 0.39 mrad, which the constant-jerk
    filter alone amplifies 2.4x at its 3-8 Hz gain peak)."""
    calm = SyntheticHand(SyntheticHandConfig(seed=seed, duration=6.0, tremor_rms=0.0))
    figures = {}
    for tremor in (None, 10.0):
        out, truth = _synthetic_run(seed, filter_bandwidth_hz=3.0, tremor_hz=tremor)
        keep = out["t"] >= 0.5
        voluntary = np.unwrap(np.arctan2(*calm.positions(out["t"])[:, 1::-1].T))
        voluntary += truth[0] - voluntary[0]
        e = R * (out["theta"] - truth)[keep]
        figures[tremor] = (
            float(np.sqrt(np.mean(e * e))),
            _band_rms((out["theta"] - voluntary)[keep]),
            _band_rms((truth - voluntary)[keep]),
        )
        assert all(s == "ok" for s in out["status"][100:])
    (rms_off, band_off, tremor_band), (rms_on, band_on, _) = figures[None], figures[10.0]
    assert rms_on < 0.65 * rms_off
    assert rms_on < 0.6e-3
    assert band_on < 0.6 * band_off and band_on < 1.3 * tremor_band < band_off


def test_a_noisy_jerk_estimate_does_not_hand_the_target_to_the_follower():
    """Synthetic hand seed 2 sits still for its first 0.5 s; the filter's first jerk estimates
    (beyond max_jerk from noise) once handed the target to the follower, which swung it by
    0.107 rad. Clamped, the target stays on the hand and never leaves "ok"."""
    out, truth = _synthetic_run(2, duration=1.0, filter_bandwidth_hz=3.0)
    t = out["t"]
    assert all(s == "ok" for s, ti in zip(out["status"], t, strict=True) if 0.02 <= ti < 0.99)
    still = (t >= 0.02) & (t < 0.5)
    assert np.max(np.abs(out["theta"] - truth)[still]) < 6e-3  # measured 4.2 mrad at 0.17 s
    assert np.max(np.abs(out["jerk"])) <= ConditioningConfig().max_jerk


@pytest.mark.parametrize(
    ("field", "value"),
    [("tremor_hz", 0.0), ("tremor_hz", math.nan), ("tremor_rms", -1e-4), ("tremor_damping", 1.0)],
)
def test_bad_tremor_settings_are_refused(field, value):
    with pytest.raises(ParameterError, match=f"ConditioningConfig.{field}"):
        ConditioningConfig(**{"tremor_hz": 10.0, field: value})
