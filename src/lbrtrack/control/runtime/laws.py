"""The tracking controllers of Sec. V (eq. 11-14) and a model-based extension.

Each class only says how the desired motor/torque states and the feedforward follow from the
desired link motion ``q = theta_l,des`` (derivatives ``q', q'', q''', q''''``); the feedback,
filters, safety and limits are those of :class:`~.controller.TrackingController`.

========================  ==================================================================
controller                desired states and feedforward
========================  ==================================================================
``PDInertial`` (eq. 11)   theta_m,des = q, omega_m,des = q', tau_ff = Jl q''
``PDStiffness`` (12-13)   tau_J,des = Jl q'' + bl q', theta_m,des = q + tau_J,des/K,
                          omega_m,des = q' + tau_J_dot,des/K, tau_ff = Jl q''
``FullStateFeedback``     as ``PDStiffness`` plus the torque states tau_J,des, tau_J_dot,des
(eq. 14)                  fed back through Ct, Cu; tau_ff = Jl q'' (``feedforward="inertial"``)
                          or 0 (``"none"``, eq. 14 as printed)
``ModelBased``            tau_J,des = Jl q'' + f(q') with the nonlinear friction f of Fig. 4,
                          theta_m,des = q + tau_J,des/K and its two derivatives, and the exact
                          inverse of eq. 6: tau_ff = tau_J,des + Jc K/(bc s + K) theta_m,des''
========================  ==================================================================

Every law takes every reference feedforward of :mod:`.feedforward` (``feedforward=``:
``none``, ``inertial``, ``model``, ``model-following``); the table gives each law's default
(``inertial`` for the paper's three, ``model`` for ``ModelBased``, whose gains are FSF's).
With ``model`` or ``model-following`` the desired states above are replaced by the
feedforward's and the law only contributes its gains.

Eq. 14 as printed has no feedforward term; with ``Cp`` near the PD's and no inertial
feedforward the constant-acceleration error would be ~6x the PD's, contradicting "performance
approximately equals the original PD" (Sec. V.C), so the default keeps the inertial feedforward
of eq. 11-12 (``feedforward="none"`` gives the literal form).

The model-based feedforward follows from eq. 6 with eq. 3 substituted:
``Jc theta_m'' = (bc s + K)(tau_d - tau_J)/K``, i.e. ``tau_d = tau_J + Jc K/(bc s + K) theta_m''``:
the commanded torque that makes the identified joint follow the desired states exactly. The
first-order lag ``K/(bc s + K)`` (time constant bc/K, 3 ms for A1) is a filter state in the run
state. The command is held over the coming sample (zero-order hold), so the feedforward is
evaluated half a sample ahead (first-order Taylor step with the available derivatives). The
feedback (FSF gains) then only corrects model errors and disturbances.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lbrtrack.control.gains import PAPER_PD, FSFGains, PDGains
from lbrtrack.control.runtime.controller import ControllerState, TrackingController
from lbrtrack.control.runtime.feedforward import Feedforward, following_desired, model_desired
from lbrtrack.core.reference import Reference
from lbrtrack.core.vocabulary import Law

__all__ = [
    "FullStateFeedback",
    "ModelBased",
    "PDInertial",
    "PDStiffness",
]

#: The model feedforwards by code (``Feedforward.code`` >= 2).
_MODEL_DESIRED = {2: model_desired, 3: following_desired}


@dataclass(frozen=True, slots=True, kw_only=True)
class PDInertial(TrackingController):
    """PD on motor position with inertial feedforward (eq. 11)."""

    gains: PDGains = PAPER_PD
    name = "pd"
    law = Law.PD_INERTIAL

    def __post_init__(self) -> None:
        TrackingController.__post_init__(self)
        self._take_gains(PDGains)

    def _desired(self, state: ControllerState, ref: Reference) -> None:
        if self._ff_code >= 2:
            _MODEL_DESIRED[self._ff_code](self, state, ref)
            return
        state.theta_m_des = ref.pos
        state.omega_m_des = ref.vel
        state.tau_J_des = 0.0
        state.tau_J_dot_des = 0.0
        state.tau_ff = state.jl * ref.acc if self._ff_code else 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PDStiffness(TrackingController):
    """PD with the stiffness feedforward theta_m,des = theta_l,des + tau_J,des/K (eq. 12-13)."""

    gains: PDGains = PAPER_PD
    name = "pd-stiffness"
    law = Law.PD_STIFFNESS

    def __post_init__(self) -> None:
        TrackingController.__post_init__(self)
        self._take_gains(PDGains)

    def _desired(self, state: ControllerState, ref: Reference) -> None:
        if self._ff_code >= 2:
            _MODEL_DESIRED[self._ff_code](self, state, ref)
            return
        p = self.params
        tau = state.jl * ref.acc + p.bl * ref.vel
        tau_dot = state.jl * ref.jerk + p.bl * ref.acc
        state.tau_J_des = tau
        state.tau_J_dot_des = tau_dot
        state.theta_m_des = ref.pos + tau * self._inv_K
        state.omega_m_des = ref.vel + tau_dot * self._inv_K
        state.tau_ff = state.jl * ref.acc if self._ff_code else 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class FullStateFeedback(TrackingController):
    """Full-state feedback of motor position/velocity and joint torque/rate (eq. 14).

    ``feedforward``: ``"inertial"`` (default, tau_ff = Jl q''), ``"none"`` (eq. 14 as printed)
    or a model feedforward (:mod:`.feedforward`). ``label`` names the variant in reports
    (e.g. ``"fsf-aggressive"``).
    """

    gains: FSFGains
    label: str = "fsf"
    _ff_gain: float = field(init=False, repr=False, default=0.0)
    law = Law.FSF

    @property
    def name(self) -> str:  # type: ignore[override]
        return self.label

    def __post_init__(self) -> None:
        TrackingController.__post_init__(self)
        self._take_gains(FSFGains)
        object.__setattr__(self, "_ff_gain", self.params.Jl if self._ff_code == 1 else 0.0)

    def _desired(self, state: ControllerState, ref: Reference) -> None:
        if self._ff_code >= 2:
            _MODEL_DESIRED[self._ff_code](self, state, ref)
            return
        p = self.params
        tau = state.jl * ref.acc + p.bl * ref.vel
        tau_dot = state.jl * ref.jerk + p.bl * ref.acc
        state.tau_J_des = tau
        state.tau_J_dot_des = tau_dot
        state.theta_m_des = ref.pos + tau * self._inv_K
        state.omega_m_des = ref.vel + tau_dot * self._inv_K
        state.tau_ff = state.ff_gain * ref.acc

    def _design_ff_gain(self) -> float:
        return self._ff_gain

    def native_fields(self) -> dict[str, object]:
        """The base fields and the inertial feedforward's gain (kg m^2)."""
        return {**TrackingController.native_fields(self), "ff_gain": self._ff_gain}


@dataclass(frozen=True, slots=True, kw_only=True)
class ModelBased(FullStateFeedback):
    """Feedforward through the inverse of the identified joint, FSF feedback on the errors.

    The FSF law with the ``model`` feedforward by default (:mod:`.feedforward`): ``friction``
    is the nonlinear link friction (default: the linear ``bl`` of ``params``),
    ``measurement_delay`` (whole samples) the known transport delay of the sensed signals
    (FRI): the feedback compares the measurements with the desired states of that many cycles
    ago (a ring buffer in the run state), while the feedforward acts now. The ``*_des`` fields
    of the run state are therefore the delayed desired states. The desired motor velocity and
    torque rate pass through the same lag as the measured ones (the low-pass and the backward
    difference's half sample), so that the filter's lag does not turn exact tracking into a
    feedback torque (the paper's controllers compare the analytic desired rates with the
    lagging filtered measurements, which costs ``Cd * acceleration * 3 ms`` of torque).
    """

    feedforward: Feedforward = Feedforward.MODEL
    label: str = "model-based"
    law = Law.MODEL_BASED

    def describe(self) -> dict[str, object]:
        out = TrackingController.describe(self)
        fr = self.friction
        assert fr is not None
        out["friction"] = {
            "coulomb": fr.coulomb,
            "static": fr.static,
            "stribeck_velocity": fr.stribeck_velocity,
            "viscous": fr.viscous,
            "smoothing": fr.smoothing,
        }
        return out
