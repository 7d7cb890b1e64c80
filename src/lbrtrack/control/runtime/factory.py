"""Build the named controllers of the experiments (Sec. V) from joint parameters.

FSF pole sets are checked against a stuck link (:func:`fsf_poles_for`): with the link held by
its static friction (or clamped) the FSF loop reduces to the torque-controlled motor against
the spring, whose static stiffness is ``Cp + (1 + Ct) K``. The paper's pole set (9.5, 9, 7.5,
7 Hz) was chosen for A1, whose torque loop resonates at 23 Hz. On a stiffer, lighter joint
(sim-A7: 41 Hz, ``Jl = 0.056 < Jc = 0.155 kg m^2``) pulling the resonance down to 9 Hz takes
positive torque feedback ``Ct = -1.58``, i.e. ``1 + Ct < 0``: the free joint is well damped,
but once the link sticks the loop has a negative stiffness (-1545 N m/rad, a real closed-loop
pole at +16 rad/s), the motor runs away until the link breaks free, and the joint hunts at rest
(stick-slip, +-10 mrad). Such a pole set is scaled up in 1 % steps until the stuck-link
stiffness is at least :data:`STUCK_LINK_STIFFNESS_FRACTION` of ``K`` (A1..A6 keep the paper's
poles; sim-A7 gets them scaled by 1.127, see ``docs/controllers.md``).
"""

from __future__ import annotations

from collections.abc import Sequence

from lbrtrack.control.design import place_fsf_poles
from lbrtrack.control.gains import (
    PAPER_DERIVATIVE_CUTOFF_HZ,
    PAPER_FSF_AGGRESSIVE_POLES_HZ,
    PAPER_FSF_POLES_HZ,
    PAPER_PD,
    FSFGains,
    PDGains,
)
from lbrtrack.control.runtime.controller import TrackingController
from lbrtrack.control.runtime.friction import LinkFriction
from lbrtrack.control.runtime.laws import FullStateFeedback, ModelBased, PDInertial, PDStiffness
from lbrtrack.control.runtime.limits import A1_LIMITS, JointLimits
from lbrtrack.errors import DesignError, ParameterError
from lbrtrack.model.params import JointParams

#: Names accepted by :func:`make_controller`, in the order of Fig. 8 (+ the model-based one).
CONTROLLER_NAMES = ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based")

#: Least static stiffness ``Cp + (1 + Ct) K`` of the FSF loop with the link stuck, as a
#: fraction of the joint stiffness ``K`` (A1: 1.38, sim-A5: 0.83, sim-A6: 0.48).
STUCK_LINK_STIFFNESS_FRACTION = 0.25

#: Largest factor :func:`fsf_poles_for` may scale a pole set by: at 1.4 the 1 kHz loop of sim-A7
#: with one sample of delay and the 50 Hz derivative filters is unstable (|z| = 1.041).
MAX_POLE_SCALE = 1.3

_POLE_SCALE_STEP = 1.01


def stuck_link_stiffness(params: JointParams, gains: FSFGains) -> float:
    """``Cp + (1 + Ct) K`` (N m/rad): static stiffness of the FSF loop with the link held.

    With ``theta_l`` fixed, ``tau_J = K theta_m`` and the loop ``tau_d = -Cp theta_m - Ct tau_J
    + ...`` acts on the torque-controlled motor ``Jc s^2 + bc s + K`` (Table I, both plant
    models); the constant coefficient of its characteristic polynomial is this stiffness. It
    must be > 0 or the motor runs away whenever the link sticks.
    """
    return gains.Cp + (1.0 + gains.Ct) * params.K


def fsf_poles_for(
    params: JointParams,
    poles_hz: Sequence[float | complex],
    *,
    model: str = "table1",
    stiffness_fraction: float = STUCK_LINK_STIFFNESS_FRACTION,
) -> tuple[float | complex, ...]:
    """``poles_hz`` (Hz), scaled up just enough that the stuck link stays stable.

    Returns ``poles_hz`` unchanged when :func:`stuck_link_stiffness` of the placed gains is at
    least ``stiffness_fraction * K``; otherwise the smallest factor ``1.01^n`` (at most
    :data:`MAX_POLE_SCALE`) times every pole that satisfies it. Raises ``DesignError`` if no
    factor up to the cap does.
    """
    poles = tuple(poles_hz)
    need = stiffness_fraction * params.K
    scale = 1.0
    while scale <= MAX_POLE_SCALE * (1.0 + 1e-12):
        scaled = poles if scale == 1.0 else tuple(scale * p for p in poles)
        gains = place_fsf_poles(params, scaled, model=model)
        if stuck_link_stiffness(params, gains) >= need:
            return scaled
        scale *= _POLE_SCALE_STEP
    gains = place_fsf_poles(params, poles, model=model)
    raise DesignError(
        f"{params.name}: FSF poles {poles} Hz leave the stuck-link stiffness Cp + (1 + Ct) K ="
        f" {stuck_link_stiffness(params, gains):.4g} N m/rad below {need:.4g}"
        f" ({stiffness_fraction:g} K) even scaled by {MAX_POLE_SCALE:g}"
    )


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
    stuck_link_fraction: float | None = STUCK_LINK_STIFFNESS_FRACTION,
) -> TrackingController:
    """The controller ``name`` (one of :data:`CONTROLLER_NAMES`) for the joint ``params``.

    FSF gains come from :func:`lbrtrack.control.design.place_fsf_poles` (``design_model``) on
    the pole set returned by :func:`fsf_poles_for` (unchanged for A1..A6; ``stuck_link_fraction
    =None`` places the given poles as they are);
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

    def fsf_gains(poles_hz: tuple[float, ...]) -> FSFGains:
        if stuck_link_fraction is not None:
            poles_hz = fsf_poles_for(
                params, poles_hz, model=design_model, stiffness_fraction=stuck_link_fraction
            )
        return place_fsf_poles(params, poles_hz, model=design_model)

    if name == "fsf":
        gains = fsf_gains(fsf_poles_hz)
        return FullStateFeedback(gains=gains, label="fsf", **common)
    if name == "fsf-aggressive":
        gains = fsf_gains(aggressive_poles_hz)
        return FullStateFeedback(gains=gains, label="fsf-aggressive", **common)
    if name == "model-based":
        gains = fsf_gains(fsf_poles_hz)
        return ModelBased(
            gains=gains, friction=friction, measurement_delay=measurement_delay, **common
        )
    raise ParameterError(f"unknown controller {name!r}; expected one of {list(CONTROLLER_NAMES)}")
