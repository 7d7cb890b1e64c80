"""A design's predicted max error (the linear sampled loop behind the FRI guard's slew limit)
against what the loop that runs measures: the lockstep emulator through FRI (docs/design.md)."""

from __future__ import annotations

import numpy as np
import pytest

from lbrtrack.control.fsf import DEFAULT_AGGRESSIVE_POLES_HZ, DEFAULT_POLES_HZ, fsf_design
from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.prediction import predicted_tracking, sec5_reference
from lbrtrack.experiments.runner import friction_from_simulation
from lbrtrack.harness import EMULATED
from lbrtrack.live import LinkSettings, run_tracking_session
from lbrtrack.model.params import PAPER_A1
from lbrtrack.simulation.config import JointSimConfig

GUARD_RATE = 2000.0  # N m/s, lbrtrack.fri.guard's default and the drive's own


@pytest.mark.parametrize("bad", [0.0, -1.0, "2000", float("nan")])
def test_a_slew_rate_that_is_not_a_positive_number_is_refused(bad):
    law = make_controller("fsf", PAPER_A1)
    with pytest.raises(ParameterError, match="slew_rate"):
        predicted_tracking(law, slew_rate=bad)


def test_a_slew_limit_the_law_never_reaches_changes_nothing():
    law = make_controller("fsf", PAPER_A1)
    free = predicted_tracking(law).max_error
    assert predicted_tracking(law, slew_rate=1e12).max_error == pytest.approx(free, rel=1e-9)
    # the default design's corners ask for more than 2 N m per sample: behind the guard the
    # law's governed offset absorbs the difference, 1.049 against 1.092 mrad without it
    guarded = predicted_tracking(law, slew_rate=GUARD_RATE).max_error
    assert guarded == pytest.approx(1.049e-3, rel=0.01)
    assert free == pytest.approx(1.092e-3, rel=0.01)


@pytest.mark.parametrize(
    ("poles", "measured_mrad"),
    [(DEFAULT_POLES_HZ, 1.051), (DEFAULT_AGGRESSIVE_POLES_HZ, 0.631)],
    ids=["default", "aggressive"],
)
def test_the_prediction_and_the_emulator_agree_within_15_percent(poles, measured_mrad):
    """``fsf`` (its own feedforward) on the Sec. V reference through FRI on the lockstep
    emulator (true link error) against the design's prediction with the simulated joint's link
    friction (what identification gives) behind the guard's 2000 N m/s."""
    params = JointSimConfig().observable_params()
    design = fsf_design(params, poles)
    result = run_tracking_session(
        "fsf", sec5_reference(), link=LinkSettings(harness=EMULATED), design=design,
        handle_sigint=False,
    )  # fmt: skip
    measured = result.summary.truth.tracking_error.max
    friction = friction_from_simulation(JointSimConfig())
    law = make_controller("fsf", params, ControllerSettings(design=design))
    predicted = predicted_tracking(law, friction=friction, slew_rate=GUARD_RATE).max_error
    assert 0.85 <= measured / predicted <= 1.15, (measured, predicted)
    if measured_mrad is not None:
        assert measured == pytest.approx(measured_mrad * 1e-3, rel=0.05)
    assert np.isfinite(predicted) and predicted > 0.0
