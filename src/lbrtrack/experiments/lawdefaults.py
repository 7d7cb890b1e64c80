"""``experiment tracking``'s per-law defaults: each law with the feedforward (and, for the
model-based law, the feedback design) measured best and most robust for it.

With one feedforward shared by every law (``--feedforward model-following``) the laws command
nearly the same torque: their max link errors on the Sec. V square wave lie within 5 % of each
other (pd 0.729, fsf 0.695, fsf-aggressive 0.689 mrad on A1), ``pd`` and ``pd-stiffness`` are
identical (the stiffness terms are reference terms the feedforward replaces), so are ``fsf``
and ``model-based``, and a parameter 20 % off reorders them (three of ten cases). The per-law
defaults (``--feedforward per-law``, ``docs/design.md``):

==================  ==================================================================
law                 feedforward (design)
==================  ==================================================================
``pd``              its own, ``inertial`` (eq. 11, Fig. 8a)
``pd-stiffness``    its own, ``inertial`` with the stiffness terms (eq. 12-13, Fig. 8b)
``fsf``             ``model-following`` (two degrees of freedom on the soft default design,
                    whose feedback alone is too slow for the corners)
``fsf-aggressive``  ``model``: the inverse, the corners recovered by its stiff feedback (the
                    internal loop of ``model-following`` only adds its 8.5 Hz lag there)
``model-based``     ``model`` (its own) on :func:`robust_design`:
                    :data:`~lbrtrack.control.fsf.ROBUST_POLES_HZ`, chosen on the worst case
                    of the +-20 % set (scaled to the joint, :func:`joint_scaled_design`)
==================  ==================================================================

On A1 (every non-ideality, ripple cancelled) this gives model-based 0.121x, fsf-aggressive
0.140x, fsf 0.185x the position mode, and the same order of the six laws in every case with
one parameter 20 % off (``benchmarks/robustness_tracking.py --defaults``).

On a joint whose spring-link mode is faster than A1's (the simulated arm's A2..A7) the same
laws run scaled to the joint by one rule: ``fsf``, ``fsf-aggressive`` and ``model-based`` on
:func:`joint_scaled_design` (the dominant pair's frequency scaled by up to
:func:`joint_pole_scale`, within 6 dB / 35 deg / 2 samples and ``Cp <= K``), ``fsf``'s
``model-following`` internal poles by the same factor, ``pd`` and ``pd-stiffness`` on A1's
gains carried over by motor inertia (``joint_pd_gains``). On sim-A6: fsf 0.089x,
fsf-aggressive 0.054x, model-based 0.064x (the shared designs: 0.991x, 0.543x, 0.194x).
"""

from __future__ import annotations

import math

import numpy as np

from lbrtrack.control.design import DesignError, DesignMethod, FSFDesign, pole_pair_hz
from lbrtrack.control.fsf import (
    DEFAULT_AGGRESSIVE_POLES_HZ,
    DEFAULT_POLES_HZ,
    ROBUST_POLES_HZ,
    fsf_design,
)
from lbrtrack.control.runtime.factory import joint_pd_gains
from lbrtrack.control.runtime.feedforward import Feedforward
from lbrtrack.model.params import PAPER_A1, JointParams

__all__ = [
    "LAW_FEEDFORWARD",
    "MAX_STIFF_CP_PER_K",
    "PER_LAW",
    "STIFF_FAST_PAIR_HZ",
    "design_scale",
    "joint_pole_scale",
    "joint_scaled_design",
    "robust_design",
    "tracking_law_options",
]

#: The ``--feedforward`` choice of ``experiment tracking`` that selects these defaults.
PER_LAW = "per-law"

#: Each law's feedforward under the per-law defaults (None: the law's own).
LAW_FEEDFORWARD: dict[str, Feedforward | None] = {
    "pd": None,
    "pd-stiffness": None,
    "fsf": Feedforward.MODEL_FOLLOWING,
    "fsf-aggressive": Feedforward.MODEL,
    "model-based": Feedforward.MODEL,
}


#: The largest ``Cp / K`` a joint-scaled design may have: about that of the A1 design the
#: sweep's large-signal checks passed (``ROBUST_POLES_HZ`` on A1: Cp 17486 = 0.945 K).
MAX_STIFF_CP_PER_K = 1.0

#: Margins a candidate must keep (gain dB, phase deg, delay samples).
_MARGINS = (6.0, 35.0, 2.0)


def robust_design(
    params: JointParams,
    *,
    model: str = "table1",
    derivative_cutoff_hz: float | None = 50.0,
    method: DesignMethod | str | None = None,
) -> FSFDesign:
    """The model-based law's design under the per-law defaults on ``params``.

    :data:`~lbrtrack.control.fsf.ROBUST_POLES_HZ` (9 Hz zeta 0.5, 112 Hz zeta 0.7) on A1; on
    a joint whose spring-link mode is faster, the same set scaled by
    :func:`joint_scaled_design` (sampled design with the 50 Hz filters; sim-A5..A7: about
    19-20 Hz and 100 Hz zeta 0.7, ``Cp`` 0.95, 0.68, 0.41 K); else the set placed as the
    aggressive default is (fast pair lowered where the placement needs it; the default design
    on a joint where it misses the margins).

    Parameters
    ----------
    params : JointParams
        The joint (Table I parameters) the poles are placed on.
    model : str
        The plant model of the placement (``"table1"``).
    derivative_cutoff_hz : float or None
        The derivative filters' cut-off the placement accounts for, Hz (None: ideal
        derivatives; no joint scaling then).
    method : DesignMethod, str or None
        The named design (None: ``sampled``); the joint scaling applies to ``sampled``.
    """
    common = {"model": model, "derivative_cutoff_hz": derivative_cutoff_hz, "method": method}
    sampled = method in (None, DesignMethod.SAMPLED, "sampled")
    if sampled and derivative_cutoff_hz == 50.0 and model == "table1":
        scaled = joint_scaled_design(params, poles_hz=ROBUST_POLES_HZ)
        if scaled is not None:
            return scaled
    return fsf_design(
        params,
        None,
        aggressive=True,
        stiff_poles_hz=ROBUST_POLES_HZ,
        **common,  # type: ignore[arg-type]
    )


#: The fast pair a joint-scaled design falls back to where the law's own fast pair bounds the
#: dominant pair's scale (the stiffer candidates' 100 Hz zeta 0.7).
STIFF_FAST_PAIR_HZ: tuple[complex, ...] = tuple(pole_pair_hz(100.0, 0.7))

#: Steps of the search from the joint's full scale down to 1 (geometric).
_SCALE_STEPS = 16


def joint_pole_scale(params: JointParams, reference: JointParams = PAPER_A1) -> float:
    """``sqrt((K / Jl) / (K_A1 / Jl_A1))``: how much faster the spring-link mode of the joint
    ``params`` is than that of ``reference`` (A1; sim-A2..A7: 1.12, 1.35, 1.48, 2.24, 2.74,
    3.87)."""
    return math.sqrt((params.K / params.Jl) / (reference.K / reference.Jl))


def _meets(params: JointParams, design: FSFDesign, poles: tuple) -> bool:
    from lbrtrack.control.zdesign import sampled_loop_report

    if design.poles_hz != poles or design.gains.Cp > MAX_STIFF_CP_PER_K * params.K:
        return False
    gm, pm, dm = _MARGINS
    report = sampled_loop_report(params, design.gains)
    return report.meets(gain_margin_db=gm, phase_margin_deg=pm, delay_margin_samples=dm)


def joint_scaled_design(
    params: JointParams,
    *,
    aggressive: bool = False,
    poles_hz: tuple[float | complex, ...] | None = None,
) -> FSFDesign | None:
    """The ``fsf`` (``aggressive``: ``fsf-aggressive``; ``poles_hz``: the set given, Hz,
    dominant pair first) design of the per-law defaults on the joint ``params`` whose
    spring-link mode is faster than A1's; None on A1 and slower joints (the shared default
    poles, unchanged).

    One rule for every joint: the law's default dominant pair (5 Hz zeta 0.65; aggressive
    9 Hz zeta 0.4) with its frequency scaled by ``s``, the largest of 16 geometric steps from
    :func:`joint_pole_scale` down to 1 at which the sampled placement puts every pole where
    asked, ``Cp <= K`` (:data:`MAX_STIFF_CP_PER_K`) and the loop keeps 6 dB / 35 deg / 2
    samples; first with the law's own fast pair, else with :data:`STIFF_FAST_PAIR_HZ`;
    None if neither places (the shared default's fallbacks then apply).
    """
    default = poles_hz or (DEFAULT_AGGRESSIVE_POLES_HZ if aggressive else DEFAULT_POLES_HZ)
    r = joint_pole_scale(params)
    if r <= 1.0 + 1e-9:
        return None
    dominant, fast = tuple(default[:2]), tuple(default[2:])
    best: tuple[float, FSFDesign] | None = None
    for fast_pair in (fast, STIFF_FAST_PAIR_HZ):
        for scale in np.geomspace(r, 1.0, _SCALE_STEPS):
            poles = (*(complex(p) * float(scale) for p in dominant), *fast_pair)
            try:
                d = fsf_design(params, poles)
            except DesignError:
                continue
            if _meets(params, d, poles):
                if best is None or scale > best[0] + 1e-9:
                    best = (float(scale), d)
                break
    return None if best is None else best[1]


def design_scale(design: FSFDesign, *, aggressive: bool = False) -> float:
    """The factor a joint-scaled ``design``'s dominant pair has over the law's default's
    (``aggressive``: over ``fsf-aggressive``'s)."""
    default = DEFAULT_AGGRESSIVE_POLES_HZ if aggressive else DEFAULT_POLES_HZ
    return abs(complex(design.poles_hz[0])) / abs(complex(default[0]))


def tracking_law_options(
    params: JointParams,
    design: FSFDesign | None = None,
    *,
    following_poles_hz: tuple[float, ...] | None = None,
) -> dict[str, dict[str, object]]:
    """Per-law :class:`~lbrtrack.control.runtime.ControllerSettings` fields of the per-law
    defaults (for :func:`~lbrtrack.experiments.runner.run_tracking`'s ``law_options``).

    ``params``: the joint the controllers are built for; ``design``: a design asked for
    explicitly (``--poles-hz``, a ``[design]`` table), which ``fsf`` and ``model-based`` then
    run as it is; None: model-based gets :func:`robust_design`, and on a joint whose
    spring-link mode is faster than A1's ``fsf`` and ``fsf-aggressive`` get
    :func:`joint_scaled_design`; ``following_poles_hz``: the internal loop's poles (Hz) of
    ``fsf``'s ``model-following`` in force (None: left as they are), scaled with ``fsf``'s
    dominant pair (:func:`design_scale`): A1's 8.5 Hz internal joint lags a light link
    (sim-A7, fsf 2.2x the position mode with them, 0.11x scaled).
    """
    out: dict[str, dict[str, object]] = {
        law: {"feedforward": ff} for law, ff in LAW_FEEDFORWARD.items()
    }
    out["model-based"]["design"] = design if design is not None else robust_design(params)
    # pd and pd-stiffness: A1's gains carried over by motor inertia (eq. 8; the A1 gains on
    # sim-A7's lighter motor leave a 0.047-damped pair, and its square-wave run saturates)
    pd = joint_pd_gains(params)
    out["pd"]["pd_gains"] = pd
    out["pd-stiffness"]["pd_gains"] = pd
    if design is None:
        scaled = joint_scaled_design(params)
        if scaled is not None:
            out["fsf"]["design"] = scaled
            if following_poles_hz is not None:
                k = design_scale(scaled)
                out["fsf"]["following_poles_hz"] = tuple(k * float(p) for p in following_poles_hz)
        scaled = joint_scaled_design(params, aggressive=True)
        if scaled is not None:
            out["fsf-aggressive"]["aggressive_poles_hz"] = scaled.poles_hz
    return out
