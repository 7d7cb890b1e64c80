"""Run-time (1 kHz) tracking controllers of Sec. V: description/state split, safety, limits.

    ctrl = make_controller("fsf", PAPER_A1)        # immutable description (gains, filters, limits)
    state = ctrl.new_state()                       # mutable run state (filters, fault flag)
    ref = Reference()                              # preallocated desired sample
    trajectory.sample(t, ref)
    tau_d = ctrl.step(state, t, theta_m, tau_J, ref)

Modules: :mod:`.controller` (the common step), :mod:`.laws` (PD eq. 11,
PD-stiffness eq. 12-13, FSF eq. 14, model-based), :mod:`.settings`
(:class:`ControllerSettings`, what :func:`make_controller` builds with),
:mod:`.feedforward` (the reference
feedforward every law takes: none, inertial, model, model-following), :mod:`.factory`
(by name; FSF pole sets checked against a stuck link, :func:`fsf_poles_for`),
:mod:`.limits` (joint limits, fault
codes), :mod:`.friction` (re-export of :class:`lbrtrack.model.friction.LinkFriction`),
``Reference`` (re-export of :class:`lbrtrack.core.reference.Reference`). The seven joints run
behind FRI's session in :class:`lbrtrack.live.client.TrackingClient`.
"""

from lbrtrack.control.runtime.controller import ControllerState, TrackingController
from lbrtrack.control.runtime.factory import (
    CONTROLLER_NAMES,
    DEFAULT_CONTROLLER_SETTINGS,
    STUCK_LINK_STIFFNESS_FRACTION,
    ControllerSettings,
    fsf_poles_for,
    joint_pd_gains,
    make_controller,
    stuck_link_stiffness,
)
from lbrtrack.control.runtime.feedforward import DEFAULT_FOLLOWING_POLES_HZ, Feedforward
from lbrtrack.control.runtime.friction import LinkFriction
from lbrtrack.control.runtime.laws import FullStateFeedback, ModelBased, PDInertial, PDStiffness
from lbrtrack.control.runtime.limits import (
    A1_LIMITS,
    FAULT_MEASUREMENT,
    FAULT_NONE,
    FAULT_REF_ACCELERATION,
    FAULT_REF_NONFINITE,
    FAULT_REF_POSITION,
    FAULT_REF_VELOCITY,
    IIWA14_LIMITS,
    JointLimits,
    describe_fault,
)
from lbrtrack.core.reference import Reference

__all__ = [
    "A1_LIMITS",
    "CONTROLLER_NAMES",
    "DEFAULT_CONTROLLER_SETTINGS",
    "DEFAULT_FOLLOWING_POLES_HZ",
    "FAULT_MEASUREMENT",
    "FAULT_NONE",
    "FAULT_REF_ACCELERATION",
    "FAULT_REF_NONFINITE",
    "FAULT_REF_POSITION",
    "FAULT_REF_VELOCITY",
    "IIWA14_LIMITS",
    "STUCK_LINK_STIFFNESS_FRACTION",
    "ControllerSettings",
    "ControllerState",
    "Feedforward",
    "FullStateFeedback",
    "JointLimits",
    "LinkFriction",
    "ModelBased",
    "PDInertial",
    "PDStiffness",
    "Reference",
    "TrackingController",
    "describe_fault",
    "fsf_poles_for",
    "joint_pd_gains",
    "make_controller",
    "stuck_link_stiffness",
]
