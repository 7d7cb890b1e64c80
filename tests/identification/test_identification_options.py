"""``IdentificationOptions``: the defaults ``identify`` has always used, immutable, and every
bad value refused with the field and what was expected before any log is read."""

import dataclasses
import math
import warnings

import pytest

from lbrtrack.errors import ParameterError
from lbrtrack.identification.pipeline import (
    DEFAULT_BAND_HZ,
    IdentificationOptions,
    identify_logs,
)


def test_the_defaults_are_the_command_lines():
    o = IdentificationOptions()
    assert o.band_hz == DEFAULT_BAND_HZ == (0.5, 50.0)
    assert o.fixed_band_hz is None and o.ke is None and o.start is None
    assert o.min_coherence == 0.8
    assert o.added_inertia == 3.09  # kg m^2, the paper's added link inertia
    assert o.greybox and not o.joint and o.greybox_options is None


def test_options_are_immutable():
    o = IdentificationOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.min_coherence = 0.5  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("ke", 0.0, "ke must be a positive stiffness in N m/rad"),
        ("ke", math.nan, "ke must be a positive stiffness in N m/rad"),
        ("ke", -3000.0, "ke must be a positive stiffness in N m/rad"),
        ("band_hz", (50.0, 0.5), r"band_hz must satisfy 0 < f_lo < f_hi \(Hz\)"),
        ("band_hz", (0.0, 50.0), r"band_hz must satisfy 0 < f_lo < f_hi \(Hz\)"),
        ("band_hz", (0.5, math.inf), r"band_hz must satisfy 0 < f_lo < f_hi \(Hz\)"),
        ("band_hz", ("low", "high"), r"band_hz must be two frequencies \(f_lo, f_hi\) in Hz"),
        ("band_hz", (0.5,), r"band_hz must be two frequencies \(f_lo, f_hi\) in Hz"),
        ("fixed_band_hz", (5.0, 5.0), r"fixed_band_hz must satisfy 0 < f_lo < f_hi \(Hz\)"),
        ("min_coherence", 1.0, r"min_coherence must be in \[0, 1\), got 1.0"),
        ("min_coherence", -0.1, r"min_coherence must be in \[0, 1\), got -0.1"),
        ("added_inertia", 0.0, "added_inertia must be a positive inertia in kg m\\^2"),
        ("added_inertia", math.inf, "added_inertia must be a positive inertia in kg m\\^2"),
    ],
)
def test_a_bad_value_names_the_field(field, value, expected):
    with pytest.raises(ParameterError, match=f"^IdentificationOptions: {expected}"):
        IdentificationOptions(**{field: value})


def test_the_band_reaches_the_estimate(off_free_log):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wide = identify_logs(off_free_log, options=IdentificationOptions(greybox=False))
        narrow = identify_logs(
            off_free_log, options=IdentificationOptions(band_hz=(1.0, 40.0), greybox=False)
        )
    assert wide.free.band_hz == (0.5, 50.0) and narrow.free.band_hz == (1.0, 40.0)
    assert wide.greybox is None and not wide.refined
    # fewer bins in the narrower band, all inside it
    assert len(narrow.free.theta.f_hz) < len(wide.free.theta.f_hz)
    assert narrow.free.theta.f_hz.min() >= 1.0
    assert narrow.free.theta.f_hz.max() <= 40.0
