"""The demo's hand conditioning and scoring: the tracker's transit predicted away, the tip error
scored while the tracker sees the hand."""

from dataclasses import replace

import numpy as np
import pytest

from lbrtrack.demo.metrics import response_latency
from lbrtrack.demo.pipeline import conditioning_config, hand_target, scored
from lbrtrack.demo.runs import SETTLE_S, DemoConfig
from lbrtrack.errors import ParameterError


def test_the_known_transit_is_the_conditioners_floor():
    config = DemoConfig(quick=True)
    cfg = conditioning_config(config)
    assert cfg.transit_floor == pytest.approx(config.tracker_latency - config.tracker_processing)
    assert cfg.tremor_hz == config.tremor_hz == 10.0
    assert conditioning_config(replace(config, compensate_transit=False)).transit_floor == 0.0


@pytest.mark.parametrize("seed", [1, 4])
def test_the_conditioned_hand_has_no_lag_left_with_the_transit_compensated(seed):
    """12 ms tracker latency, 8 ms of it visible in the stream's timestamps: without the known
    4 ms transit the target trails the hand by it (measured 4.00 / 4.02 ms on seeds 1 / 4),
    with it by less than half a millisecond (0.0001 / 0.03 ms)."""
    lags = {}
    for compensate in (False, True):
        config = DemoConfig(quick=True, seed=seed, compensate_transit=compensate)
        target, true_angle = hand_target(config)
        u = np.arange(0.0, config.hand_seconds, 1e-3)
        keep = scored(u, config)
        lags[compensate] = response_latency(true_angle(u)[keep], target.evaluate(u)[0][keep], 1e-3)
    assert 0.003 < lags[False] < 0.005
    assert abs(lags[True]) < 0.0005


def test_the_tip_error_is_scored_while_the_tracker_sees_the_hand():
    config = DemoConfig(quick=True)
    u = np.arange(0.0, config.hand_seconds + 1.1, 1e-3)
    keep = scored(u, config)
    assert u[keep][0] == pytest.approx(SETTLE_S) and u[keep][-1] <= config.hand_seconds
    assert u[keep][-1] > config.hand_seconds - 2e-3
    tail = scored(u, replace(config, score_tail=True))
    assert tail.sum() == (u >= SETTLE_S).sum()


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_filter_bandwidth_is_refused(value):
    with pytest.raises(ParameterError, match="filter_bandwidth_hz"):
        DemoConfig(filter_bandwidth_hz=value)


def test_the_design_line_names_each_pole_pair_by_frequency_and_damping():
    from lbrtrack.demo.pipeline import _poles_text

    pair = complex(-3.25, 3.799671038392666)  # 5 Hz, zeta 0.65 (the default's slow pair)
    assert _poles_text([pair, pair.conjugate(), -72 + 96j, -72 - 96j]) == (
        "5 Hz zeta 0.65, 120 Hz zeta 0.60"
    )
    assert _poles_text([-9.5, -7.0]) == "9.5 Hz, 7 Hz"


def test_the_sample_noise_is_the_trackers_seen_from_the_nearest_hand():
    from lbrtrack.demo.pipeline import measurement_noise

    config = DemoConfig(quick=True)
    # 0.1 mm per axis at 0.6 m from the A1 axis (the synthetic hand's nearest)
    assert measurement_noise(config) == pytest.approx(1e-4 / 0.6, rel=1e-12)
    assert conditioning_config(config).measurement_noise == pytest.approx(1.6667e-4, rel=1e-4)
    assert conditioning_config(replace(config, measurement_noise=5e-4)).measurement_noise == 5e-4
    assert conditioning_config(config).filter_bandwidth_hz == 4.0


@pytest.mark.parametrize("value", [0.0, -1e-4, float("nan"), float("inf")])
def test_a_bad_measurement_noise_is_refused(value):
    with pytest.raises(ParameterError, match="measurement_noise"):
        DemoConfig(measurement_noise=value)


def _velocity_error_band(config: DemoConfig) -> float:
    """RMS (rad/s) of the target's velocity error against the hand's voluntary (tremor-free)
    velocity, band-passed to 1-6 Hz (the band the loop follows), while the tracker sees it."""
    from lbrtrack.experiments.metrics import band_rms
    from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

    target, _ = hand_target(config)
    run = target.run
    calm = SyntheticHand(
        SyntheticHandConfig(seed=config.seed, duration=config.hand_seconds, tremor_rms=0.0)
    )
    omega = np.gradient(calm.cylindrical(run.t)[:, 0], run.t)
    keep = scored(run.t, config)
    return band_rms(run.omega - omega, 1.0 / run.loop_period, (1.0, 6.0), keep)


@pytest.mark.parametrize("seed", [0, 3])
def test_the_trackers_own_noise_lets_the_estimate_follow_reach_onsets_sooner(seed):
    """The loop follows the target's velocity error at 1-6 Hz (the reach onsets and ends, where
    the estimate lags; docs/targets.md): with the demo's 4 Hz filter on the tracker's own noise
    (1.7e-4 rad) it is 0.78-0.82 of what the conditioner's default noise (5e-4 rad) at 3 Hz
    leaves, seeds 0-9 (measured 11.7 / 6.3 against 14.9 / 7.9 mrad/s on seeds 0 / 3)."""
    demo = DemoConfig(quick=True, seed=seed)
    before = _velocity_error_band(replace(demo, filter_bandwidth_hz=3.0, measurement_noise=5e-4))
    after = _velocity_error_band(demo)
    assert after < 0.85 * before
    assert after < 0.013


def test_the_faster_estimate_costs_a_rougher_target_within_a_bound():
    """The price of following the onsets sooner: the target's 15-32 Hz velocity content (the
    band the arm's resonance sits in) with the demo's conditioning, measured 26.3 mrad/s on
    seed 0 against 14.2 with the conditioner's default noise at 3 Hz (1.85x; docs/targets.md);
    held below twice that and 30 mrad/s."""
    from lbrtrack.experiments.metrics import band_rms

    def band(config: DemoConfig) -> float:
        target, _ = hand_target(config)
        run = target.run
        keep = scored(run.t, config)
        rate = np.gradient(run.theta, run.loop_period)
        return band_rms(rate, 1.0 / run.loop_period, (15.0, 32.0), keep)

    demo = DemoConfig(quick=True, seed=0)
    before = band(replace(demo, filter_bandwidth_hz=3.0, measurement_noise=5e-4))
    after = band(demo)
    assert after < 2.0 * before
    assert after < 0.030
