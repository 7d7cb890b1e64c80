"""The immutable settings a controller is built with
(:func:`~lbrtrack.control.runtime.make_controller`).

    settings = ControllerSettings(dt=1e-3, measurement_delay=1)
    ctrl = make_controller("model-based", PAPER_A1, settings)
    stiff = make_controller("fsf", PAPER_A1, replace(settings, design_cutoff_hz=None))

Every field is checked in ``__post_init__`` (a :class:`~lbrtrack.errors.ParameterError`
naming the field and what was expected); the controller itself checks what depends on the
joint (gains, poles, filters against the sample rate).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from lbrtrack.control.design import FSFDesign
from lbrtrack.control.fsf import DEFAULT_DESIGN_CUTOFF_HZ, STUCK_LINK_STIFFNESS_FRACTION
from lbrtrack.control.gains import PAPER_DERIVATIVE_CUTOFF_HZ, PAPER_PD, PDGains
from lbrtrack.control.runtime.feedforward import DEFAULT_FOLLOWING_POLES_HZ, Feedforward
from lbrtrack.control.runtime.limits import A1_LIMITS, JointLimits
from lbrtrack.errors import ParameterError
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.ripple import RippleModel

__all__ = ["DEFAULT_CONTROLLER_SETTINGS", "ControllerSettings"]


def _fail(name: str, expected: str, value: object) -> None:
    raise ParameterError(f"ControllerSettings.{name}: expected {expected}, got {value!r}")


def _positive(name: str, value: object, *, optional: bool = False) -> None:
    if optional and value is None:
        return
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0:  # type: ignore[arg-type]
        _fail(name, "a finite number > 0" + (" or None" if optional else ""), value)


def _instance(name: str, value: object, kind: type, *, optional: bool = True) -> None:
    if not (isinstance(value, kind) or (optional and value is None)):
        _fail(name, f"a {kind.__name__}" + (" or None" if optional else ""), value)


def _poles(name: str, value: object) -> None:
    if value is None:
        return
    if not isinstance(value, tuple | list) or not all(
        isinstance(p, int | float | complex) and not isinstance(p, bool) for p in value
    ):
        _fail(name, "a sequence of poles (Hz, real or complex) or None", value)


@dataclass(frozen=True)
class ControllerSettings:
    """How a named controller is built, apart from the joint it runs on (SI units).

    Attributes
    ----------
    dt : float
        Sample period, s (1e-3: FRI's 1 kHz).
    limits : JointLimits
        The joint's limits (position, velocity, torque, torque rate).
    pd_gains : PDGains
        The PD gains of ``pd`` and ``pd-stiffness`` (eq. 11-12; N m/rad, N m s/rad).
    fsf_poles_hz, aggressive_poles_hz : tuple of Hz, optional
        The closed-loop poles of ``fsf``/``model-based`` and of ``fsf-aggressive`` (eq. 14;
        real or complex, Hz); None: the named design's defaults.
    design_model : str
        The plant model the FSF design is placed on (``"table1"``, ...).
    design_cutoff_hz : float or None
        The derivative filters' cutoff the design accounts for, Hz (None: ideal derivative).
    design : FSFDesign, optional
        A design made elsewhere; ``fsf`` and ``model-based`` run its gains unchanged.
    design_method : str, optional
        The named design (:class:`~lbrtrack.control.design.DesignMethod`); None: ``sampled``,
        or ``ideal-derivative`` when ``design_cutoff_hz`` is None.
    stuck_link_fraction : float or None
        The stuck-link stiffness check's fraction (None: poles placed as given).
    friction : LinkFriction, optional
        The link friction the model feedforwards invert (None: the linear ``bl``).
    velocity_cutoff_hz, torque_rate_cutoff_hz : float
        The run-time derivative filters' cutoffs, Hz.
    measurement_delay : int
        Samples of sensor delay the model feedforwards compensate (>= 0).
    ripple : RippleModel, optional
        The identified torque ripple (referred to ``tau_d``).
    ripple_compensation : str
        ``"none"``, ``"feedforward"`` or ``"spatial"``
        (:mod:`lbrtrack.control.runtime.controller`).
    ripple_delay : int
        Samples the ripple compensation looks ahead (>= 0).
    notch_bandwidth_hz : float
        The ripple notch's bandwidth, Hz.
    recovery : bool
        The rate-saturation-aware governed offset on or off.
    recovery_bandwidth_hz : float or None
        Its return bandwidth, Hz (None: half the loop's rigid-body bandwidth).
    feedforward : Feedforward or str, optional
        The reference feedforward (:mod:`lbrtrack.control.runtime.feedforward`); None: the
        law's own (``inertial`` for the paper's laws, ``model`` for ``model-based``).
    following_poles_hz : tuple of Hz
        The ``model-following`` internal loop's four poles, Hz.
    """

    dt: float = 1e-3
    limits: JointLimits = A1_LIMITS
    pd_gains: PDGains = PAPER_PD
    fsf_poles_hz: tuple[float | complex, ...] | None = None
    aggressive_poles_hz: tuple[float | complex, ...] | None = None
    design_model: str = "table1"
    design_cutoff_hz: float | None = DEFAULT_DESIGN_CUTOFF_HZ
    design: FSFDesign | None = None
    design_method: str | None = None
    stuck_link_fraction: float | None = STUCK_LINK_STIFFNESS_FRACTION
    friction: LinkFriction | None = None
    velocity_cutoff_hz: float = PAPER_DERIVATIVE_CUTOFF_HZ
    torque_rate_cutoff_hz: float = PAPER_DERIVATIVE_CUTOFF_HZ
    measurement_delay: int = 0
    ripple: RippleModel | None = None
    ripple_compensation: str = "none"
    ripple_delay: int = 1
    notch_bandwidth_hz: float = 2.0
    recovery: bool = True
    recovery_bandwidth_hz: float | None = None
    feedforward: Feedforward | str | None = None
    following_poles_hz: tuple[float, ...] = DEFAULT_FOLLOWING_POLES_HZ

    def __post_init__(self) -> None:
        _positive("dt", self.dt)
        _instance("limits", self.limits, JointLimits, optional=False)
        _instance("pd_gains", self.pd_gains, PDGains, optional=False)
        _poles("fsf_poles_hz", self.fsf_poles_hz)
        _poles("aggressive_poles_hz", self.aggressive_poles_hz)
        _instance("design_model", self.design_model, str, optional=False)
        _positive("design_cutoff_hz", self.design_cutoff_hz, optional=True)
        _instance("design", self.design, FSFDesign)
        _instance("design_method", self.design_method, str)
        _positive("stuck_link_fraction", self.stuck_link_fraction, optional=True)
        _instance("friction", self.friction, LinkFriction)
        _positive("velocity_cutoff_hz", self.velocity_cutoff_hz)
        _positive("torque_rate_cutoff_hz", self.torque_rate_cutoff_hz)
        for name in ("measurement_delay", "ripple_delay"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                _fail(name, "an integer number of samples >= 0", value)
        _instance("ripple", self.ripple, RippleModel)
        _instance("ripple_compensation", self.ripple_compensation, str, optional=False)
        _positive("notch_bandwidth_hz", self.notch_bandwidth_hz)
        _instance("recovery", self.recovery, bool, optional=False)
        _positive("recovery_bandwidth_hz", self.recovery_bandwidth_hz, optional=True)
        _instance("feedforward", self.feedforward, Feedforward | str)
        _poles("following_poles_hz", self.following_poles_hz)

    def updated(self, options: Mapping[str, Any] | None) -> ControllerSettings:
        """These settings with the fields named in ``options`` (a session's or command's
        mapping of field names) replaced; an unknown name is refused naming it."""
        options = dict(options or {})
        known = {f.name for f in fields(self)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ParameterError(
                f"unknown controller setting(s) {unknown}; expected some of {sorted(known)}"
            )
        return replace(self, **options)


#: The paper's A1 settings (1 kHz, A1's limits, the paper's PD gains, default designs).
DEFAULT_CONTROLLER_SETTINGS = ControllerSettings()
