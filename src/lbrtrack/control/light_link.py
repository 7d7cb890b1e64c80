"""FSF design for a link lighter than its motor (the wrist at most poses): robust to the inertia.

Placing the default poles (eq. 14) on a wrist joint's pose inertia ``M_ii < Jc`` needs strong
positive torque feedback (``1 + Ct`` of -3 to -30 on the emulated A5-A7): the nominal loop has
its poles where asked, but a link 20 % heavier than designed for (a load-data error, a tool)
is unstable. Scaling the poles up does not make ``1 + Ct`` non-negative before the 50 Hz
derivative filter's pole leaves the left half plane (A6 with a 2 kg tool: -3.2 at x1, -0.6 at
x2.5), so that rule is not available; what is, is a design that tolerates the inertia error:

:func:`light_link_design` designs on the pose's inertia ``jl`` and checks the loop on ``jl``
times ``1 - tolerance``, 1 and ``1 + tolerance`` (continuous with the derivative filter, and
sampled at 1 kHz with the run-time loop's sample of delay): every pole stable and damped at
least ``min_damping``. Heavy links (``jl >= Jc``) get the asked poles as before. A light link
gets the asked poles scaled up by the least factor (1.05 steps, up to
:data:`~lbrtrack.control.fsf.MAX_FILTERED_POLE_SCALE`) that passes; when none does (a very
light link: the asked poles are far below its resonance) the asked poles are placed on the
least inertia ``jl_design >= jl`` (geometric steps up to ``Jc``) that passes on the true
``jl +- tolerance``. A design that passes nowhere is reported (``robust = False``) with the
design on ``Jc``.

Units SI: kg m^2, Hz (poles in the input form of :mod:`lbrtrack.control.design`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from lbrtrack.control.fsf import (
    DEFAULT_DESIGN_CUTOFF_HZ,
    MAX_FILTERED_POLE_SCALE,
    RUNTIME_DELAY_SAMPLES,
    RUNTIME_SAMPLE_TIME,
)
from lbrtrack.control.gains import PAPER_FSF_POLES_HZ, FSFGains
from lbrtrack.control.scheduling import placed_gains
from lbrtrack.errors import DesignError, ParameterError
from lbrtrack.model.params import JointParams

__all__ = ["LightLinkDesign", "inertia_robustness", "light_link_design"]

_SCALE_STEP = 1.05
_JL_STEPS = 24


@dataclass(frozen=True)
class LightLinkDesign:
    """The design :func:`light_link_design` chose (SI units).

    Attributes:
        params: the joint with ``Jl`` the inertia the gains were placed on (``jl_design``).
        gains: the FSF gains.
        poles_hz: the poles placed (Hz), the asked ones times ``scale``.
        scale: factor on the asked poles.
        jl: the pose's link inertia, kg m^2.
        jl_design: the inertia the poles were placed on, kg m^2.
        rule: ``"heavy"`` (``jl >= Jc``), ``"scaled poles"``, ``"heavier design inertia"``.
        one_plus_ct: ``1 + Ct`` of the gains (< 0: positive torque feedback).
        min_damping: the smallest damping ratio over the inertia range (continuous loop).
        robust: stable and damped at least as asked over ``jl +- tolerance`` (continuous and
            sampled).
    """

    params: JointParams
    gains: FSFGains
    poles_hz: tuple[float | complex, ...]
    scale: float
    jl: float
    jl_design: float
    rule: str
    one_plus_ct: float
    min_damping: float
    robust: bool


def inertia_robustness(
    params: JointParams,
    gains: FSFGains,
    jl: float,
    tolerance: float = 0.2,
    *,
    derivative_cutoff_hz: float | None = DEFAULT_DESIGN_CUTOFF_HZ,
    sample_time: float = RUNTIME_SAMPLE_TIME,
    delay_samples: int = RUNTIME_DELAY_SAMPLES,
) -> tuple[float, bool]:
    """Smallest damping ratio of the continuous loop and whether the sampled loop is stable,
    over ``Jl = jl (1 - tolerance), jl, jl (1 + tolerance)`` with ``gains`` fixed.

    Returns ``(min_damping, sampled_stable)``; an unstable continuous loop has a damping < 0.
    """
    from lbrtrack.control.analysis import closed_loop_poles
    from lbrtrack.control.sampled import sampled_closed_loop_poles

    worst = math.inf
    sampled_ok = True
    for factor in (1.0 - tolerance, 1.0, 1.0 + tolerance):
        plant = replace(params, Jl=jl * factor)
        poles = closed_loop_poles(plant, gains, derivative_cutoff_hz=derivative_cutoff_hz)
        damping = float(np.min(-poles.real / np.maximum(np.abs(poles), 1e-12)))
        worst = min(worst, damping)
        sampled = sampled_closed_loop_poles(
            plant,
            gains,
            sample_time=sample_time,
            delay_samples=delay_samples,
            derivative_cutoff_hz=derivative_cutoff_hz,
        )
        sampled_ok = sampled_ok and bool(sampled.stable)
    return worst, sampled_ok


def light_link_design(
    params: JointParams,
    jl: float,
    poles_hz: Sequence[float | complex] = PAPER_FSF_POLES_HZ,
    *,
    tolerance: float = 0.2,
    min_damping: float = 0.3,
    derivative_cutoff_hz: float | None = DEFAULT_DESIGN_CUTOFF_HZ,
) -> LightLinkDesign:
    """The FSF design of a joint at a pose whose link inertia is ``jl`` (module docstring).

    Args:
        params: the joint (every parameter but ``Jl`` is used).
        jl: the pose's link inertia ``M(q)[i, i]``, kg m^2.
        poles_hz: the asked poles (Hz).
        tolerance: the relative inertia error the design must tolerate (0.2: +-20 %).
        min_damping: least damping ratio of every closed-loop pole over that range.
        derivative_cutoff_hz: the controllers' derivative filter (design and check), Hz.
    """
    if not (math.isfinite(jl) and jl > 0.0):
        raise ParameterError(f"light_link_design: jl must be finite and > 0 kg m^2, got {jl!r}")
    if not (math.isfinite(tolerance) and 0.0 <= tolerance < 1.0):
        raise ParameterError(f"light_link_design: tolerance must be in [0, 1), got {tolerance!r}")
    asked = tuple(poles_hz)
    true = replace(params, Jl=jl)

    def attempt(jl_design: float, scale: float, rule: str) -> LightLinkDesign | None:
        poles = asked if scale == 1.0 else tuple(scale * p for p in asked)
        try:
            gains = placed_gains(
                params, jl_design, poles, derivative_cutoff_hz=derivative_cutoff_hz
            )
        except DesignError:
            return None
        damping, sampled_ok = inertia_robustness(
            true, gains, jl, tolerance, derivative_cutoff_hz=derivative_cutoff_hz
        )
        return LightLinkDesign(
            params=replace(params, Jl=jl_design, name=f"{params.name}@Jl={jl_design:.4g}"),
            gains=gains,
            poles_hz=poles,
            scale=scale,
            jl=jl,
            jl_design=jl_design,
            rule=rule,
            one_plus_ct=1.0 + gains.Ct,
            min_damping=damping,
            robust=sampled_ok and damping >= min_damping,
        )

    if jl >= params.Jc:
        design = attempt(jl, 1.0, "heavy")
        if design is None:
            raise DesignError(f"{params.name}: the poles {asked} Hz cannot be placed on Jl = {jl}")
        return design
    scale = 1.0
    while scale <= MAX_FILTERED_POLE_SCALE * (1.0 + 1e-12):
        design = attempt(jl, scale, "scaled poles")
        if design is not None and design.robust:
            return design
        scale *= _SCALE_STEP
    fallback = None
    for jl_design in np.geomspace(jl, params.Jc, _JL_STEPS)[1:]:
        design = attempt(float(jl_design), 1.0, "heavier design inertia")
        if design is not None:
            fallback = design
            if design.robust:
                return design
    if fallback is None:
        raise DesignError(f"{params.name}: the poles {asked} Hz cannot be placed up to Jl = Jc")
    return fallback
