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
