"""Build the named controllers of the experiments (Sec. V) from joint parameters."""

from __future__ import annotations

from lbrtrack.control.design import place_fsf_poles
from lbrtrack.control.gains import (
    PAPER_DERIVATIVE_CUTOFF_HZ,
    PAPER_FSF_AGGRESSIVE_POLES_HZ,
    PAPER_FSF_POLES_HZ,
    PAPER_PD,
    PDGains,
)
from lbrtrack.control.runtime.controller import TrackingController
from lbrtrack.control.runtime.friction import LinkFriction
from lbrtrack.control.runtime.laws import FullStateFeedback, ModelBased, PDInertial, PDStiffness
from lbrtrack.control.runtime.limits import A1_LIMITS, JointLimits
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import JointParams

#: Names accepted by :func:`make_controller`, in the order of Fig. 8 (+ the model-based one).
CONTROLLER_NAMES = ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based")


def make_controller(
    name: str,
    params: JointParams,
    *,
    dt: float = 1e-3,
    limits: JointLimits = A1_LIMITS,
    pd_gains: PDGains = PAPER_PD,
    fsf_poles_hz: tuple[float, ...] = PAPER_FSF_POLES_HZ,
    aggressive_poles_hz: tuple[float, ...] = PAPER_FSF_AGGRESSIVE_POLES_HZ,
    design_model: str = "table1",
    friction: LinkFriction | None = None,
    velocity_cutoff_hz: float = PAPER_DERIVATIVE_CUTOFF_HZ,
    torque_rate_cutoff_hz: float = PAPER_DERIVATIVE_CUTOFF_HZ,
    measurement_delay: int = 0,
) -> TrackingController:
    """The controller ``name`` (one of :data:`CONTROLLER_NAMES`) for the joint ``params``.

    FSF gains come from :func:`lbrtrack.control.design.place_fsf_poles` (``design_model``);
    the model-based controller uses the default FSF gains for its feedback and ``friction``
    (default: the linear ``bl``) in its feedforward and compensates ``measurement_delay``
    samples of sensor delay (the paper's controllers do not).
    """
    common = {
        "params": params,
        "dt": dt,
        "limits": limits,
        "velocity_cutoff_hz": velocity_cutoff_hz,
        "torque_rate_cutoff_hz": torque_rate_cutoff_hz,
    }
    if name == "pd":
        return PDInertial(gains=pd_gains, **common)
    if name == "pd-stiffness":
        return PDStiffness(gains=pd_gains, **common)
    if name == "fsf":
        gains = place_fsf_poles(params, fsf_poles_hz, model=design_model)
        return FullStateFeedback(gains=gains, label="fsf", **common)
    if name == "fsf-aggressive":
        gains = place_fsf_poles(params, aggressive_poles_hz, model=design_model)
        return FullStateFeedback(gains=gains, label="fsf-aggressive", **common)
    if name == "model-based":
        gains = place_fsf_poles(params, fsf_poles_hz, model=design_model)
        return ModelBased(
            gains=gains, friction=friction, measurement_delay=measurement_delay, **common
        )
    raise ParameterError(f"unknown controller {name!r}; expected one of {list(CONTROLLER_NAMES)}")
