"""The FSF design a joint runs with (eq. 14): one function from poles to a checked design.

:func:`fsf_design` is the only place where the run-time loop, ``lbrtrack design fsf``,
``lbrtrack analyze`` and the demo place FSF poles. It

1. checks the pole set against a stuck link (:func:`fsf_poles_for`) and scales it up if needed,
2. places it exactly (:func:`lbrtrack.control.design.design_fsf`) on the model and with the
   derivative filter asked for,

and returns a frozen :class:`~lbrtrack.control.design.FSFDesign` (poles, model, filter cut-off,
gains, the joint it was placed on). A parameter file's ``[design]`` table is such a design
written out (:meth:`FSFDesign.as_table`) and read back (:func:`design_from_table`).

Default: the filter-aware placement
-----------------------------------
The 1 kHz controllers differentiate ``theta_m`` and ``tau_J`` through 50 Hz first-order
filters (:data:`~lbrtrack.control.gains.PAPER_DERIVATIVE_CUTOFF_HZ`). A placement that assumes
ideal derivatives (the paper's) puts the poles of the *filtered* loop elsewhere: for the paper's
9.5, 9, 7.5, 7 Hz on A1 at 7.0 Hz zeta 0.63 and 3.4 Hz. The placement that accounts for the
filter (:data:`DEFAULT_DESIGN_CUTOFF_HZ` = 50 Hz) puts them where they were asked, so it is the
default (``docs/design.md``).

Stuck link
----------
With the link held by its static friction (or clamped) the FSF loop reduces to the
torque-controlled motor against the spring, whose static stiffness is ``Cp + (1 + Ct) K``. On a
stiff, light joint (sim-A7: 41 Hz torque loop, ``Jl = 0.056 < Jc = 0.155 kg m^2``) pulling the
resonance down to 7-9.5 Hz needs positive torque feedback ``1 + Ct < 0``: the free joint is well
damped, but a stuck link has a negative stiffness, the motor runs away until the link breaks free
and the joint hunts at rest (stick-slip). Such a pole set is scaled up in 1 % steps until the
stuck-link stiffness is at least :data:`STUCK_LINK_STIFFNESS_FRACTION` of ``K``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from lbrtrack.control.design import (
    DesignMethod,
    FSFDesign,
    as_design_method,
    design_fsf,
    pole_pair_hz,
)
from lbrtrack.control.gains import (
    PAPER_DERIVATIVE_CUTOFF_HZ,
    PAPER_FSF_AGGRESSIVE_POLES_HZ,
    PAPER_FSF_POLES_HZ,
    PAPER_FSF_PUBLISHED,
    FSFGains,
)
from lbrtrack.errors import DesignError, ParameterError
from lbrtrack.model.paramfile import DesignTable
from lbrtrack.model.params import JointParams

__all__ = [
    "AGGRESSIVE_MARGINS",
    "DEFAULT_AGGRESSIVE_POLES_HZ",
    "DEFAULT_DESIGN_CUTOFF_HZ",
    "DEFAULT_DESIGN_METHOD",
    "DEFAULT_POLES_HZ",
    "MAX_FILTERED_POLE_SCALE",
    "MAX_POLE_SCALE",
    "ROBUST_POLES_HZ",
    "STUCK_LINK_STIFFNESS_FRACTION",
    "default_poles_hz",
    "design_from_table",
    "fsf_design",
    "fsf_poles_for",
    "max_pole_scale",
    "require_sampled_stable",
    "stuck_link_stiffness",
]

#: The run-time loop's sample time (s) and its measurement-to-command delay (samples) that a
#: design must be stable with before it may drive a joint (:func:`require_sampled_stable`).
RUNTIME_SAMPLE_TIME = 1e-3
RUNTIME_DELAY_SAMPLES = 1

#: Derivative-filter cut-off (Hz) the default FSF placement accounts for: that of the run-time
#: controllers' velocity and torque-rate filters (module docstring).
DEFAULT_DESIGN_CUTOFF_HZ: float | None = PAPER_DERIVATIVE_CUTOFF_HZ

#: The named design the loop runs by default: the z-placement on the sampled loop
#: (:func:`lbrtrack.control.zdesign.place_sampled`), chosen by ``benchmarks/sweep_design.py``.
DEFAULT_DESIGN_METHOD = DesignMethod.SAMPLED

#: The default poles of the sampled design (Hz; a dominant pair and a fast pair), the winner of
#: ``benchmarks/sweep_design.py`` (``docs/design.md``).
DEFAULT_POLES_HZ: tuple[float | complex, ...] = (
    *pole_pair_hz(5.0, 0.65),
    *pole_pair_hz(120.0, 0.6),
)
#: The aggressive variant's poles (``fsf-aggressive``, Hz): the winner of the sweep's aggressive
#: rule with the rate-saturation-aware law and the watchdog in the loop (the worst max error
#: over +-20 % plant errors, its own band cap, no worse than the default under ``experiment
#: tracking``'s defaults; ``docs/design.md``): 9 Hz zeta 0.4 and 115 Hz zeta 0.7, Cp 15266
#: on A1 (the default's 6538). Joints it does not suit run the default (:func:`fsf_design`).
DEFAULT_AGGRESSIVE_POLES_HZ: tuple[float | complex, ...] = (
    *pole_pair_hz(9.0, 0.4),
    *pole_pair_hz(115.0, 0.7),
)

#: The model-based law's poles under ``experiment tracking``'s per-law defaults (Hz): chosen
#: on the worst max error over the nominal joint and each of ``Jc, bc, Jl, bl, K`` 20 % off,
#: with the model inverse feedforward and the ripple cancelled
#: (``benchmarks/robustness_tracking.py``,
#: ``docs/design.md``): 9 Hz zeta 0.5 and 112 Hz zeta 0.7, Cp 17486 on A1 (gain margin
#: 9.16 dB, phase margin 56.2 deg, delay margin 2.52 samples; the sweep's large-signal checks
#: passed). Placed as the aggressive set is: fast pair lowered where needed, the default design
#: on a joint where it misses :data:`AGGRESSIVE_MARGINS`.
ROBUST_POLES_HZ: tuple[float | complex, ...] = (
    *pole_pair_hz(9.0, 0.5),
    *pole_pair_hz(112.0, 0.7),
)

#: Least static stiffness ``Cp + (1 + Ct) K`` of the FSF loop with the link stuck, as a
#: fraction of the joint stiffness ``K``.
STUCK_LINK_STIFFNESS_FRACTION = 0.25

#: Largest factor :func:`fsf_poles_for` may scale a pole set by for the ideal-derivative
#: placement: at 1.4 the 1 kHz loop of sim-A7 with one sample of delay and the 50 Hz derivative
#: filters is unstable (|z| = 1.041).
MAX_POLE_SCALE = 1.3

#: The same for the filter-aware placement: sim-A7 needs 2.09 (1 kHz, delay 1: |z| <= 0.955 up
#: to 3.0); at 3.5 the fifth (filter) pole leaves the left half plane.
MAX_FILTERED_POLE_SCALE = 2.5

_POLE_SCALE_STEP = 1.01
_GAIN_TOLERANCE = 1e-6


def max_pole_scale(derivative_cutoff_hz: float | None) -> float:
    """The scale cap of :func:`fsf_poles_for` for a placement with this filter (Hz or None)."""
    return MAX_POLE_SCALE if derivative_cutoff_hz is None else MAX_FILTERED_POLE_SCALE


def stuck_link_stiffness(params: JointParams, gains: FSFGains) -> float:
    """Static stiffness of the FSF loop with the link held, ``Cp + (1 + Ct) K`` (N m/rad).

    With ``theta_l`` fixed, ``tau_J = K theta_m`` (eq. 3) and the loop ``tau_d = -Cp theta_m -
    Ct tau_J + ...`` (eq. 14) acts on the torque-controlled motor ``Jc s^2 + bc s + K`` (eq. 6);
    the constant coefficient of its characteristic polynomial is this stiffness. It must be
    > 0 or the motor runs away whenever the link sticks.

    Parameters
    ----------
    params : JointParams
        The joint (``K`` N m/rad).
    gains : FSFGains
        The FSF gains.

    Returns
    -------
    float
        N m/rad.
    """
    return gains.Cp + (1.0 + gains.Ct) * params.K


def default_poles_hz(
    method: DesignMethod | str = DEFAULT_DESIGN_METHOD, *, aggressive: bool = False
) -> tuple[float | complex, ...]:
    """The poles (Hz) a named design places when none are asked for.

    ``sampled`` and ``lqr``: :data:`DEFAULT_POLES_HZ` (:data:`DEFAULT_AGGRESSIVE_POLES_HZ`);
    the continuous and the paper's designs: the paper's 9.5, 9, 7.5, 7 Hz (11.5, 11, 7.5, 7).

    ``method``: the named design; ``aggressive``: the aggressive set (``fsf-aggressive``).
    """
    method = as_design_method(method)
    if method in (DesignMethod.SAMPLED, DesignMethod.LQR):
        return DEFAULT_AGGRESSIVE_POLES_HZ if aggressive else DEFAULT_POLES_HZ
    return PAPER_FSF_AGGRESSIVE_POLES_HZ if aggressive else PAPER_FSF_POLES_HZ


def _resolve_method(
    method: DesignMethod | str | None, derivative_cutoff_hz: float | None
) -> DesignMethod:
    if method is None:
        return DesignMethod.IDEAL if derivative_cutoff_hz is None else DEFAULT_DESIGN_METHOD
    return as_design_method(method)


def place_design(
    params: JointParams,
    poles_hz: Sequence[float | complex],
    *,
    method: DesignMethod | str | None = None,
    model: str = "table1",
    derivative_cutoff_hz: float | None = DEFAULT_DESIGN_CUTOFF_HZ,
) -> FSFDesign:
    """Place ``poles_hz`` (Hz) with the named design ``method`` (no stuck-link check).

    ``method`` None: ``ideal-derivative`` when ``derivative_cutoff_hz`` is None, else
    :data:`DEFAULT_DESIGN_METHOD`. ``model`` applies to the continuous placements only;
    ``sampled`` and ``lqr`` work on the identified (Table I) joint with the run-time filters
    (cut-off ``derivative_cutoff_hz``, default 50 Hz), 1 kHz and one sample of delay.
    """
    import numpy as np

    method = _resolve_method(method, derivative_cutoff_hz)
    poles = tuple(poles_hz)
    if method is DesignMethod.FILTER_AWARE:
        cutoff = derivative_cutoff_hz or PAPER_DERIVATIVE_CUTOFF_HZ
        design = design_fsf(params, poles, model=model, derivative_cutoff_hz=cutoff)
        return replace(design, method=method)
    if method is DesignMethod.IDEAL:
        return replace(design_fsf(params, poles, model=model), method=method)
    if method is DesignMethod.PAPER:
        design = design_fsf(params, poles, model="paper")
        if poles == tuple(PAPER_FSF_POLES_HZ):
            design = replace(design, gains=PAPER_FSF_PUBLISHED)
        return replace(design, method=method)
    from lbrtrack.control.analysis import continuous_equivalent
    from lbrtrack.control.design import poles_hz_to_s
    from lbrtrack.control.plants import PlantModel
    from lbrtrack.control.zdesign import lqr_sampled, place_sampled

    cutoff = derivative_cutoff_hz or PAPER_DERIVATIVE_CUTOFF_HZ
    targets = poles_hz_to_s(poles)
    if method is DesignMethod.SAMPLED:
        gains, z = place_sampled(params, poles, derivative_cutoff_hz=cutoff)
    else:
        start = place_sampled(params, poles, derivative_cutoff_hz=cutoff, bound_other_poles=False)
        gains, z = lqr_sampled(params, derivative_cutoff_hz=cutoff, start=start[0])
    with np.errstate(divide="ignore"):
        achieved = continuous_equivalent(z, RUNTIME_SAMPLE_TIME)
    from lbrtrack.model.transfer import Environment

    return FSFDesign(
        gains=gains,
        model=PlantModel.TABLE1,
        env=Environment.FREE,
        derivative_cutoff_hz=cutoff,
        target_poles=targets,
        achieved_poles=achieved,
        extra_pole=None,
        characteristic=np.real(np.poly(z)),
        feedthrough_ratio=1.0,
        params=params,
        poles_hz=poles,
        requested_poles_hz=poles,
        method=method,
    )


#: Step and count of the default's fast-pair fallback (:func:`_default_fast_pair`).
FAST_PAIR_STEP = 0.95
FAST_PAIR_STEPS = 30


def _default_fast_pair(
    params: JointParams,
    poles: tuple[float | complex, ...],
    method: DesignMethod,
    model: str,
    derivative_cutoff_hz: float | None,
) -> tuple[float | complex, ...]:
    """The default poles with the fast pair (the last two) lowered in 5 % steps until the
    sampled placement accepts them on ``params`` (its unplaced poles within their bounds).

    The swept default's 120 Hz pair sits near the edge of what the placement allows on A1 (up
    to 125 Hz); the edge moves with the torque controller's zero ``K/bc``, so on a joint with
    a faster zero (``bc`` lower, ``K`` higher) the pair is lowered. The poles placed are
    reported beside those asked (``FSFDesign.poles_hz``, ``requested_poles_hz``).
    """
    for k in range(FAST_PAIR_STEPS + 1):
        factor = FAST_PAIR_STEP**k
        candidate = poles[:2] + tuple(factor * p for p in poles[2:])
        try:
            place_design(
                params,
                candidate,
                method=method,
                model=model,
                derivative_cutoff_hz=derivative_cutoff_hz,
            )
        except DesignError:
            continue
        return candidate
    return poles


def fsf_poles_for(
    params: JointParams,
    poles_hz: Sequence[float | complex],
    *,
    model: str = "table1",
    derivative_cutoff_hz: float | None = DEFAULT_DESIGN_CUTOFF_HZ,
    stiffness_fraction: float = STUCK_LINK_STIFFNESS_FRACTION,
    method: DesignMethod | str | None = None,
) -> tuple[float | complex, ...]:
    """``poles_hz`` (Hz), scaled up just enough that the stuck link stays stable.

    Parameters
    ----------
    params : JointParams
        The joint the poles are placed on.
    poles_hz : sequence
        Four poles in the input form of :mod:`lbrtrack.control.design`, Hz.
    model : str
        ``"table1"`` or ``"paper"``.
    derivative_cutoff_hz : float or None
        Filter the placement accounts for, Hz (default 50; None: ideal derivatives).
    stiffness_fraction : float
        Least :func:`stuck_link_stiffness` as a fraction of ``K``.

    Returns
    -------
    tuple
        ``poles_hz`` unchanged when the placed gains' stuck-link stiffness is at least
        ``stiffness_fraction * K``; otherwise the smallest factor ``1.01^n`` (at most
        :func:`max_pole_scale`) times every pole that satisfies it.

    Raises
    ------
    DesignError
        If no factor up to the cap does.

    ``method``: the named design that places them (None: the default).
    """
    poles = tuple(poles_hz)
    need = stiffness_fraction * params.K
    cap = max_pole_scale(derivative_cutoff_hz)
    scale = 1.0
    while scale <= cap * (1.0 + 1e-12):
        scaled = poles if scale == 1.0 else tuple(scale * p for p in poles)
        try:
            gains = place_design(
                params,
                scaled,
                method=method,
                model=model,
                derivative_cutoff_hz=derivative_cutoff_hz,
            ).gains
        except DesignError:
            if scale == 1.0:
                raise
            break
        if stuck_link_stiffness(params, gains) >= need:
            return scaled
        scale *= _POLE_SCALE_STEP
    gains = place_design(
        params, poles, method=method, model=model, derivative_cutoff_hz=derivative_cutoff_hz
    ).gains
    raise DesignError(
        f"{params.name}: FSF poles {poles} Hz leave the stuck-link stiffness Cp + (1 + Ct) K ="
        f" {stuck_link_stiffness(params, gains):.4g} N m/rad below {need:.4g}"
        f" ({stiffness_fraction:g} K) even scaled by {cap:g}"
    )


def fsf_design(
    params: JointParams,
    poles_hz: Sequence[float | complex] | None = None,
    *,
    model: str = "table1",
    derivative_cutoff_hz: float | None = DEFAULT_DESIGN_CUTOFF_HZ,
    stuck_link_fraction: float | None = STUCK_LINK_STIFFNESS_FRACTION,
    method: DesignMethod | str | None = None,
    aggressive: bool = False,
    stiff_poles_hz: Sequence[float | complex] | None = None,
) -> FSFDesign:
    """The FSF design (eq. 14) of a joint: stuck-link check, then exact placement.

    Parameters
    ----------
    params : JointParams
        The joint (Table I parameters) to place the poles on.
    poles_hz : sequence or None
        Four closed-loop poles, Hz (input form of :mod:`lbrtrack.control.design`); None: the
        named design's default (:func:`default_poles_hz`, ``aggressive`` for the variant).
    model : str
        ``"table1"`` (identified plant, default) or ``"paper"`` (the published gains' model).
    derivative_cutoff_hz : float or None
        Derivative filter the placement accounts for, Hz; default
        :data:`DEFAULT_DESIGN_CUTOFF_HZ` (50, the controllers' filters); None: ideal
        derivatives (the paper's placement).
    stuck_link_fraction : float or None
        Stuck-link stiffness required (fraction of ``K``, :func:`fsf_poles_for`); None places
        the poles as given.
    method : DesignMethod, str or None
        The named design (:func:`place_design`; None: ``sampled``, or ``ideal-derivative``
        when ``derivative_cutoff_hz`` is None).
    aggressive : bool
        Default poles of the aggressive variant (Sec. V.D) when ``poles_hz`` is None.
    stiff_poles_hz : sequence or None
        With ``aggressive`` and ``poles_hz`` None: the stiff set placed as the aggressive
        default is (Hz; None: :data:`DEFAULT_AGGRESSIVE_POLES_HZ`; e.g. :data:`ROBUST_POLES_HZ`).

    Returns
    -------
    FSFDesign
        With ``poles_hz`` the poles placed and ``requested_poles_hz`` those asked for.
    """
    method = _resolve_method(method, derivative_cutoff_hz)
    default = poles_hz is None
    if default and aggressive and method in (DesignMethod.SAMPLED, DesignMethod.LQR):
        asked = DEFAULT_AGGRESSIVE_POLES_HZ if stiff_poles_hz is None else tuple(stiff_poles_hz)
        return _aggressive_default(
            params, method, model, derivative_cutoff_hz, stuck_link_fraction, asked
        )
    if poles_hz is None:
        poles_hz = default_poles_hz(method, aggressive=aggressive)
    requested = tuple(poles_hz)
    placed = requested
    if default and method in (DesignMethod.SAMPLED, DesignMethod.LQR):
        placed = _default_fast_pair(params, requested, method, model, derivative_cutoff_hz)
    if stuck_link_fraction is not None:
        placed = fsf_poles_for(
            params,
            placed,
            model=model,
            derivative_cutoff_hz=derivative_cutoff_hz,
            stiffness_fraction=stuck_link_fraction,
            method=method,
        )
    design = place_design(
        params, placed, method=method, model=model, derivative_cutoff_hz=derivative_cutoff_hz
    )
    return replace(design, poles_hz=placed, requested_poles_hz=requested)


#: Margins (gain dB, phase deg, delay samples) the aggressive default must keep on a joint,
#: those the sweep asks of every candidate (``benchmarks/sweep_design.py``).
AGGRESSIVE_MARGINS = (6.0, 35.0, 2.0)


def _aggressive_default(
    params: JointParams,
    method: DesignMethod,
    model: str,
    derivative_cutoff_hz: float | None,
    stuck_link_fraction: float | None,
    asked: tuple[float | complex, ...] = DEFAULT_AGGRESSIVE_POLES_HZ,
) -> FSFDesign:
    """The aggressive variant's default design on ``params``: ``asked``
    (:data:`DEFAULT_AGGRESSIVE_POLES_HZ` or another stiff set, :data:`ROBUST_POLES_HZ`)
    (its fast pair lowered in 5 % steps where the placement needs it, as the default's) where it
    can be placed and its sampled loop keeps :data:`AGGRESSIVE_MARGINS`, else the default
    design (:data:`DEFAULT_POLES_HZ`), reported against the aggressive poles asked.

    The aggressive set was swept on A1; on the light wrist joints its 9 Hz pair needs positive
    torque feedback (sim-A7: the stuck link would run away) or leaves too little phase margin
    (sim-A5 33.9 deg, sim-A6 28.6 deg), so those joints run the default design.
    """
    from lbrtrack.control.zdesign import sampled_loop_report

    common = {
        "model": model,
        "derivative_cutoff_hz": derivative_cutoff_hz,
        "stuck_link_fraction": stuck_link_fraction,
        "method": method,
    }
    try:
        # the fast pair lowered where the placement needs it, as the default's
        placed = _default_fast_pair(params, asked, method, model, derivative_cutoff_hz)
        design = fsf_design(params, placed, **common)  # type: ignore[arg-type]
        gm, pm, dm = AGGRESSIVE_MARGINS
        report = sampled_loop_report(params, design.gains)
        if report.meets(gain_margin_db=gm, phase_margin_deg=pm, delay_margin_samples=dm):
            return replace(design, requested_poles_hz=asked)
    except DesignError:
        pass
    design = fsf_design(params, **common)  # type: ignore[arg-type]
    return replace(design, requested_poles_hz=asked)


def design_from_table(table: DesignTable, params: JointParams) -> FSFDesign:
    """The design of a ``[design]`` table, checked against the ``[joint]`` it sits beside.

    The poles are placed again on ``params`` (as written, no stuck-link scaling); the gains of
    the table must be the gains this gives (relative difference at most 1e-6), so that a
    design never runs on a joint it was not made for.

    Parameters
    ----------
    table : DesignTable
        The validated ``[design]`` table (:mod:`lbrtrack.model.paramfile`).
    params : JointParams
        The file's ``[joint]``.

    Returns
    -------
    FSFDesign
        With the table's gains (bit for bit) and ``requested_poles_hz`` from the table.

    Raises
    ------
    ParameterError
        Naming the table and key, when the poles cannot be placed or the gains differ.
    """
    method = getattr(table, "method", None)
    if method is None:  # a table written before named designs: the continuous placement
        method = DesignMethod.IDEAL if table.derivative_cutoff_hz is None else "filter-aware"
    try:
        design = place_design(
            params,
            table.poles_hz,
            method=method,
            model=table.model,
            derivative_cutoff_hz=table.derivative_cutoff_hz,
        )
    except DesignError as exc:
        raise ParameterError(f"{table.where}: key 'poles_hz': {exc}") from None
    placed = design.gains.as_dict()
    for key, value in table.gains.items():
        ref = placed[key]
        if not math.isclose(value, ref, rel_tol=_GAIN_TOLERANCE, abs_tol=1e-12):
            raise ParameterError(
                f"{table.where}: key 'gains.{key}' = {value!r} is not the gain the poles"
                f" {list(table.poles_hz)} Hz give on joint {params.name!r} ({ref!r});"
                " re-run 'lbrtrack design fsf -o FILE' for this [joint]"
            )
    requested = table.requested_poles_hz or tuple(table.poles_hz)
    return replace(design, gains=FSFGains(**table.gains), requested_poles_hz=requested)


def require_sampled_stable(
    design: FSFDesign,
    params: JointParams,
    *,
    sample_time: float = RUNTIME_SAMPLE_TIME,
    delay_samples: int = RUNTIME_DELAY_SAMPLES,
) -> None:
    """Refuse a design the 1 kHz loop cannot run: a pole at or above the Nyquist frequency, or
    a closed loop that is unstable when sampled.

    The check is the one ``lbrtrack design fsf`` prints: the identified (Table I) plant with the
    run-time controllers' 50 Hz derivative filters, sampled every ``sample_time`` s with
    ``delay_samples`` of delay (:func:`lbrtrack.control.sampled.sampled_closed_loop_poles`).
    A continuous placement can be exact and still chatter on the robot (the sampled loop's
    largest ``|z|`` above 1): such gains never reach a joint.

    Raises
    ------
    ParameterError
        Naming the poles and the largest ``|z|``.
    """
    import numpy as np

    from lbrtrack.control.sampled import sampled_closed_loop_poles

    nyquist = 0.5 / sample_time
    fast = [p for p in design.poles_hz if abs(complex(p)) >= nyquist]
    if fast:
        raise ParameterError(
            f"FSF poles {[_hz(p) for p in fast]} Hz are at or above the loop's Nyquist frequency"
            f" ({nyquist:g} Hz at {1e3 * sample_time:g} ms): a 1 kHz loop cannot place them"
        )
    sampled = sampled_closed_loop_poles(
        params,
        design.gains,
        sample_time=sample_time,
        delay_samples=delay_samples,
        derivative_cutoff_hz=PAPER_DERIVATIVE_CUTOFF_HZ,
    )
    if not sampled.stable:
        worst = float(np.max(np.abs(sampled.z)))
        raise ParameterError(
            f"FSF poles {[_hz(p) for p in design.poles_hz]} Hz give gains (Cp"
            f" {design.gains.Cp:.4g}, Cd {design.gains.Cd:.4g}) whose loop is unstable when"
            f" sampled at {1e3 * sample_time:g} ms with {delay_samples} sample(s) of delay"
            f" (largest |z| = {worst:.3f} > 1): choose slower poles"
        )


def _hz(p: float | complex) -> float | str:
    c = complex(p)
    return round(c.real, 4) if c.imag == 0 else f"{c.real:g}{c.imag:+g}j"


def design_summary(design: FSFDesign, params: JointParams | None = None) -> dict[str, object]:
    """What a run reports about the design it runs: name, poles, gains, sampled loop, margins.

    ``design.as_dict()`` plus ``"sampled_loop"``: the loop that runs (Table I plant of
    ``params`` or of the design's joint, 1 kHz, one sample of delay, the 50 Hz filters) with
    every pole (Hz, damping), the gain, phase and delay margins at the torque command and the
    sensitivity peak (:func:`lbrtrack.control.zdesign.sampled_loop_report`).
    """
    from lbrtrack.control.zdesign import sampled_loop_report

    joint = params if params is not None else design.params
    out = design.as_dict()
    out["poles_hz"] = [_json_pole(p) for p in design.poles_hz]
    out["requested_poles_hz"] = [_json_pole(p) for p in design.requested_poles_hz]
    if joint is not None:
        report = sampled_loop_report(
            joint,
            design.gains,
            sample_time=RUNTIME_SAMPLE_TIME,
            delay_samples=RUNTIME_DELAY_SAMPLES,
            derivative_cutoff_hz=PAPER_DERIVATIVE_CUTOFF_HZ,
        )
        out["sampled_loop"] = report.as_dict()
    return out


def _json_pole(p: float | complex) -> float | list[float]:
    c = complex(p)
    return float(c.real) if c.imag == 0 else [float(c.real), float(c.imag)]
