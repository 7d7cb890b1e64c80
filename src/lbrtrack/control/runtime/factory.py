"""Build the named controllers of the experiments (Sec. V) from joint parameters.

FSF gains come from one design (:func:`lbrtrack.control.fsf.fsf_design`: stuck-link check,
then exact placement accounting for the 50 Hz derivative filters by default); a design made
elsewhere (``lbrtrack design fsf -o FILE``, the demo) is handed in as ``design`` and used as it
is. :func:`fsf_poles_for` and :func:`stuck_link_stiffness` are re-exported from
:mod:`lbrtrack.control.fsf` (see there and ``docs/controllers.md``).
"""

from __future__ import annotations

from typing import Any

from lbrtrack.control.design import FSFDesign
from lbrtrack.control.fsf import (
    MAX_FILTERED_POLE_SCALE,
    MAX_POLE_SCALE,
    STUCK_LINK_STIFFNESS_FRACTION,
    fsf_design,
    fsf_poles_for,
    stuck_link_stiffness,
)
from lbrtrack.control.gains import (
    PAPER_PD,
    FSFGains,
    PDGains,
)
from lbrtrack.control.runtime.controller import TrackingController
from lbrtrack.control.runtime.feedforward import Feedforward
from lbrtrack.control.runtime.laws import FullStateFeedback, ModelBased, PDInertial, PDStiffness
from lbrtrack.control.runtime.own import own_law
from lbrtrack.control.runtime.settings import DEFAULT_CONTROLLER_SETTINGS, ControllerSettings
from lbrtrack.core.modes import BUILTIN_CONTROLLERS
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import PAPER_A1, JointParams

__all__ = [
    "CONTROLLER_NAMES",
    "DEFAULT_CONTROLLER_SETTINGS",
    "DESIGN_CONTROLLERS",
    "FSF_CONTROLLERS",
    "MAX_FILTERED_POLE_SCALE",
    "MAX_POLE_SCALE",
    "STUCK_LINK_STIFFNESS_FRACTION",
    "ControllerSettings",
    "fsf_poles_for",
    "joint_pd_gains",
    "make_controller",
    "stuck_link_stiffness",
]

#: Names accepted by :func:`make_controller`, in the order of Fig. 8 (+ the model-based one).
CONTROLLER_NAMES = BUILTIN_CONTROLLERS

#: The controllers whose feedback is an FSF design.
FSF_CONTROLLERS = ("fsf", "fsf-aggressive", "model-based")

#: The controllers a ``design`` argument applies to (``fsf-aggressive`` is its own pole set).
DESIGN_CONTROLLERS = ("fsf", "model-based")


def joint_pd_gains(
    params: JointParams, gains: PDGains = PAPER_PD, tuned_on: JointParams = PAPER_A1
) -> PDGains:
    """The PD gains (eq. 11-12) ``gains``, tuned on the joint ``tuned_on``, carried over to
    the joint ``params``: ``Cp`` and ``Cd`` scaled by the ratio of the controlled motor
    inertias ``Jc / Jc_tuned`` (eq. 8).

    The PD acts on the motor side (``Jc theta_m'' + bc theta_m' = tau_d - tau_J``, eq. 6), so
    with ``Cp / Jc`` and ``Cd / Jc`` kept the motor loop has the bandwidth and damping it had
    on the joint the gains were tuned for (the iiwa's smaller drives scale ``Jc``, ``bc`` and
    ``K`` together). The paper's A1 gains on a lighter drive are not: on the emulated arm's
    A7 (``Jc`` 0.155 kg m²) the sampled loop with the sensors' sample of delay
    (:func:`lbrtrack.control.sampled.sampled_closed_loop_poles`, ``delay_samples=1``) has two
    pole pairs at 34 and 165 Hz with damping ratio 0.047, and one more sample of delay makes
    it unstable (``|z|`` 1.12 at 114 Hz); A5 and A6 are left at 0.16 and 0.13. With the scaled
    gains (A7: 300 N m/rad, 21 N m s/rad) the least damped pair of every joint has at least
    0.2 (A7: 39 Hz, 0.22) and two samples of delay keep it stable.
    """
    scale = params.Jc / tuned_on.Jc  # both > 0 (JointParams)
    return PDGains(Cp=gains.Cp * scale, Cd=gains.Cd * scale)


def _fsf_gains(
    name: str,
    params: JointParams,
    design: FSFDesign | None,
    poles_hz: tuple[float | complex, ...] | None,
    design_model: str,
    design_cutoff_hz: float | None,
    stuck_link_fraction: float | None,
    design_method: str | None = None,
) -> FSFGains:
    """The FSF gains of ``name``: the ``design``'s (when given and the controller takes one),
    else :func:`~lbrtrack.control.fsf.fsf_design` of ``poles_hz`` (Hz; None: the named
    design's defaults) on ``params`` with ``design_method``."""
    if design is not None and name in DESIGN_CONTROLLERS:
        if not isinstance(design, FSFDesign):
            raise ParameterError(f"{name}: 'design' must be an FSFDesign, got {design!r}")
        return design.gains
    return fsf_design(
        params,
        poles_hz,
        model=design_model,
        derivative_cutoff_hz=design_cutoff_hz,
        stuck_link_fraction=stuck_link_fraction,
        method=design_method,
        aggressive=name == "fsf-aggressive",
    ).gains


def make_controller(
    name: str,
    params: JointParams,
    settings: ControllerSettings = DEFAULT_CONTROLLER_SETTINGS,
) -> TrackingController:
    """The controller ``name`` (one of :data:`CONTROLLER_NAMES`) for the joint ``params``
    (Table I parameters), built as ``settings`` (:class:`ControllerSettings`) say.

    FSF gains: ``settings.design``'s when given (``fsf`` and ``model-based`` run its gains
    unchanged; ``fsf-aggressive`` keeps its own pole set), else
    :func:`~lbrtrack.control.fsf.fsf_design` of ``fsf_poles_hz`` (``aggressive_poles_hz``
    for ``fsf-aggressive``) with ``design_method``, ``design_model``, ``design_cutoff_hz``
    (Hz) and ``stuck_link_fraction``. The PD laws take ``pd_gains`` (eq. 11-12); every law
    takes the sample period, limits, derivative filters, friction, measurement delay, ripple
    compensation, recovery and ``feedforward`` (None: the law's own).

    Returns a :class:`TrackingController` whose ``gains`` are those the 1 kHz loop uses.
    """
    if not isinstance(settings, ControllerSettings):
        raise ParameterError(f"{name}: 'settings' must be a ControllerSettings, got {settings!r}")
    s = settings
    common: dict[str, Any] = {
        **{"params": params, "dt": s.dt, "limits": s.limits, "friction": s.friction},
        **{"velocity_cutoff_hz": s.velocity_cutoff_hz},
        **{"torque_rate_cutoff_hz": s.torque_rate_cutoff_hz},
        **{"ripple": s.ripple, "ripple_compensation": s.ripple_compensation},
        **{"ripple_delay": s.ripple_delay, "notch_bandwidth_hz": s.notch_bandwidth_hz},
        **{"recovery": s.recovery, "recovery_bandwidth_hz": s.recovery_bandwidth_hz},
        **{"measurement_delay": s.measurement_delay},
        **{"following_poles_hz": s.following_poles_hz},
    }
    if s.feedforward is not None:
        common["feedforward"] = Feedforward.parse(s.feedforward, name)
    own = own_law(name)  # a user's law (register_law), on the Python path, with any feedforward
    if own is not None:
        return own(**common)
    if name == "pd":
        return PDInertial(gains=s.pd_gains, **common)
    if name == "pd-stiffness":
        return PDStiffness(gains=s.pd_gains, **common)
    if name not in FSF_CONTROLLERS:
        raise ParameterError(
            f"unknown controller {name!r}; expected one of {list(CONTROLLER_NAMES)}"
        )
    poles = s.aggressive_poles_hz if name == "fsf-aggressive" else s.fsf_poles_hz
    gains = _fsf_gains(name, params, s.design, poles, s.design_model, s.design_cutoff_hz,
                       s.stuck_link_fraction, s.design_method)  # fmt: skip
    if name == "model-based":
        return ModelBased(gains=gains, **common)
    return FullStateFeedback(gains=gains, label=name, **common)
