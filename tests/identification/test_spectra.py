"""H1 estimates converge to the ZOH-sampled plant; bad logs and bands fail with clear messages."""

import numpy as np
import pytest

from lbrtrack.errors import LogError
from lbrtrack.identification.excitation import ChirpSpec, SafetyBounds, WeakPositionLoop
from lbrtrack.identification.response import continuous_response, zoh_response
from lbrtrack.identification.spectra import LowCoherenceWarning, estimate_responses
from lbrtrack.model import PAPER_A1
from lbrtrack.recording import make_log

from .linear_sim import LinearJoint, record

DT = 1e-3


def _ideal_log(delay=1, chirp=None, loop=True, noise=0.0):
    chirp = chirp or ChirpSpec(duration=8.0, repeats=3, amplitude=10.0)
    joint = LinearJoint(PAPER_A1, encoder_resolution=0.0, torque_noise=noise, delay=delay)
    bounds = SafetyBounds(max_position=10.0)
    log, _ = record(
        joint, chirp.signal(DT), loop=WeakPositionLoop() if loop else None, bounds=bounds
    )
    return log


def test_periodic_estimate_equals_the_zoh_sampled_plant():
    rs = estimate_responses(_ideal_log(delay=1), (0.5, 50.0), period=8.0)
    assert rs.window == "boxcar" and rs.reference == "tau_exc"
    assert rs.theta.n_segments == 2  # 3 periods, the first dropped as the transient
    tau = zoh_response(PAPER_A1, rs.tau.f_hz, DT, delay=1)[1]
    np.testing.assert_allclose(rs.tau.H, tau, rtol=1e-4)
    # theta_m: the weak loop's slow mode (-0.63 rad/s) leaves ~0.7 % of its start-up transient
    # after the dropped first period; it leaks visibly only into the antiresonance bins
    theta = zoh_response(PAPER_A1, rs.theta.f_hz, DT, delay=1)[0]
    rel = np.abs(rs.theta.H / theta - 1.0)
    assert np.median(rel) < 2e-3 and rel.max() < 0.1
    assert rs.tau.coherence.min() > 0.9999


def test_zoh_and_delay_matter_at_high_frequency():
    f = np.array([10.0, 40.0])
    zoh = zoh_response(PAPER_A1, f, DT, delay=1)
    cont = continuous_response(PAPER_A1, f)
    # hold (half a sample) + one sample of delay: phase lag 2 pi f dt * 1.5
    lag = np.angle(cont / zoh)
    np.testing.assert_allclose(lag[1], 2 * np.pi * f * DT * 1.5, rtol=0.02)
    assert np.degrees(lag[1, 1]) == pytest.approx(21.6, abs=0.5)


def test_hann_welch_without_period_metadata_is_close():
    log = _ideal_log(chirp=ChirpSpec(duration=30.0, amplitude=10.0, fade=1.0), loop=False)
    rs = estimate_responses(log, (1.0, 40.0), min_coherence=0.0)
    assert rs.window == "hann"
    model = zoh_response(PAPER_A1, rs.tau.f_hz, DT, delay=1)[1]
    rel = np.abs(rs.tau.H / model - 1.0)
    assert np.median(rel) < 0.01  # a single sweep leaks a little, tau_J stays within 1 %


def test_period_read_from_metadata():
    log = _ideal_log()
    tagged = make_log(log.columns, metadata={"excitation_period": "8"}, source="tagged.csv")
    assert estimate_responses(tagged, (0.5, 50.0)).window == "boxcar"
    bad = make_log(log.columns, metadata={"excitation_period": "four"}, source="bad.csv")
    with pytest.raises(LogError, match=r"bad\.csv.*excitation_period.*'four'"):
        estimate_responses(bad, (0.5, 50.0))


def test_low_coherence_bins_excluded_with_a_warning():
    chirp = ChirpSpec(f0_hz=0.5, f1_hz=20.0, duration=4.0, repeats=9, amplitude=10.0)
    log = _ideal_log(chirp=chirp, noise=0.05, loop=False)
    with pytest.warns(LowCoherenceWarning, match=r"tau_J: \d+ of \d+ bins below coherence"):
        rs = estimate_responses(log, (0.5, 60.0), period=4.0, min_coherence=0.9)
    assert rs.tau.n_segments == 8
    assert rs.tau.f_hz.max() < 60.0
    above = np.count_nonzero(rs.tau.f_hz > 25.0)
    assert above < 0.1 * np.count_nonzero(rs.tau.excluded_hz > 25.0)  # unexcited bins: dropped
    assert rs.tau.excluded_hz.min() > 15.0  # the excited band is kept


def test_band_with_no_coherent_data_is_an_error():
    chirp = ChirpSpec(f0_hz=0.5, f1_hz=5.0, duration=4.0, repeats=3, amplitude=10.0)
    log = _ideal_log(chirp=chirp, noise=0.05)
    with pytest.raises(LogError, match=r"sim\.csv: no coherent data .* 100-200 Hz"):
        estimate_responses(log, (100.0, 200.0), period=4.0)


def test_log_too_short_for_the_band():
    log = _ideal_log(chirp=ChirpSpec(duration=2.0, amplitude=5.0, f0_hz=2.0))
    with pytest.raises(LogError, match=r"sim\.csv: log lasts 2 s .* from 0.1 Hz needs at least 20"):
        estimate_responses(log, (0.1, 10.0))
    with pytest.raises(LogError, match="at least 2 excitation periods"):
        estimate_responses(log, (1.0, 10.0), period=2.0)


def test_bad_band_and_flat_command():
    log = _ideal_log()
    with pytest.raises(LogError, match="Nyquist"):
        estimate_responses(log, (1.0, 600.0))
    with pytest.raises(LogError, match="0 < f_lo < f_hi"):
        estimate_responses(log, (10.0, 5.0))
    cols = dict(log.columns)
    cols["tau_d"] = np.zeros(len(log))
    del cols["tau_exc"]
    with pytest.raises(LogError, match="'tau_d' is constant"):
        estimate_responses(make_log(cols, source="flat.csv"), (1.0, 10.0))
