"""ControllerSettings: frozen, validated field by field, and the same controller as before."""

from __future__ import annotations

import dataclasses
import math

import pytest

from lbrtrack.control.runtime import (
    DEFAULT_CONTROLLER_SETTINGS,
    ControllerSettings,
    Feedforward,
    make_controller,
)
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import PAPER_A1


def test_settings_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT_CONTROLLER_SETTINGS.dt = 2e-3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("dt", 0.0),
        ("dt", math.nan),
        ("velocity_cutoff_hz", -50.0),
        ("torque_rate_cutoff_hz", math.inf),
        ("design_cutoff_hz", 0.0),
        ("measurement_delay", -1),
        ("measurement_delay", 1.5),
        ("ripple_delay", True),
        ("limits", None),
        ("pd_gains", (1200.0, 40.0)),
        ("design", "fsf"),
        ("fsf_poles_hz", "7.5"),
        ("recovery", 1),
        ("stuck_link_fraction", 0.0),
    ],
)
def test_a_bad_field_is_refused_naming_it(field, value):
    with pytest.raises(ParameterError, match=rf"ControllerSettings\.{field}: expected"):
        ControllerSettings(**{field: value})


def test_an_unknown_option_is_refused_naming_it():
    with pytest.raises(ParameterError, match=r"unknown controller setting\(s\) \['gain'\]"):
        DEFAULT_CONTROLLER_SETTINGS.updated({"gain": 3.0})
    s = DEFAULT_CONTROLLER_SETTINGS.updated({"measurement_delay": 2})
    assert s.measurement_delay == 2 and s.dt == 1e-3
    assert DEFAULT_CONTROLLER_SETTINGS.updated(None) == DEFAULT_CONTROLLER_SETTINGS


def test_the_settings_build_the_controller_they_describe():
    """Explicit settings equal to the defaults give the very same description; a changed
    field reaches the controller (2 ms sample period, two samples of delay, model feedforward)."""
    s = ControllerSettings(dt=1e-3, measurement_delay=0)
    assert make_controller("fsf", PAPER_A1, s) == make_controller("fsf", PAPER_A1)
    c = make_controller(
        "pd",
        PAPER_A1,
        ControllerSettings(dt=2e-3, measurement_delay=2, feedforward="model"),
    )
    assert (c.dt, c.measurement_delay, c.feedforward) == (2e-3, 2, Feedforward.MODEL)
    with pytest.raises(ParameterError, match="'settings' must be a ControllerSettings"):
        make_controller("pd", PAPER_A1, {"dt": 1e-3})  # type: ignore[arg-type]
