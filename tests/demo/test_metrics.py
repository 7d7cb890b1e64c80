"""Endpoint error and latency estimation on signals with known answers."""

import numpy as np
import pytest

from lbrtrack.demo.metrics import endpoint_error, response_latency
from lbrtrack.errors import ParameterError


def test_endpoint_error_is_the_chord_at_the_tip():
    hand = np.array([0.0, 0.1, 0.2])
    link = np.array([0.0, 0.09, 0.2])
    e, summary = endpoint_error(hand, link, tip_radius=1.0)
    assert e[1] == pytest.approx(2.0 * np.sin(0.005))
    assert summary.max == pytest.approx(e[1])
    assert summary.rms == pytest.approx(e[1] / np.sqrt(3.0))


@pytest.mark.parametrize("delay", [0.0, 0.0123, 0.040])
def test_latency_of_a_delayed_random_smooth_motion(delay):
    dt = 1e-3
    t = np.arange(0.0, 6.0, dt)
    rng = np.random.default_rng(1)
    freqs = rng.uniform(0.2, 3.0, 8)
    phases = rng.uniform(0, 2 * np.pi, 8)
    ref = sum(np.sin(2 * np.pi * f * t + p) / f for f, p in zip(freqs, phases, strict=True))
    resp = sum(
        np.sin(2 * np.pi * f * (t - delay) + p) / f for f, p in zip(freqs, phases, strict=True)
    )
    assert response_latency(ref, resp, dt) == pytest.approx(delay, abs=0.5e-3)


def test_bad_inputs_are_refused():
    with pytest.raises(ParameterError):
        endpoint_error(np.zeros(3), np.zeros(4), 1.0)
    with pytest.raises(ParameterError):
        endpoint_error(np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(ParameterError):
        response_latency(np.zeros(5), np.zeros(5), 1e-3)
