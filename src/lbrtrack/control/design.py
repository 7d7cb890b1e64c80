"""Full-state-feedback design by pole placement (paper Sec. V.C, eq. 14).

With the feedback of eq. 14 (signs as in :mod:`lbrtrack.control.gains`, ideal derivatives)

    tau_d = -Cp theta_m - Cd theta_m' - Ct tau_J + Cu tau_J'      (+ reference terms)

and the sensed plant ``theta_m = n_theta/den tau_d``, ``tau_J = n_tau/den tau_d``
(:mod:`lbrtrack.control.plants`), the closed-loop characteristic polynomial is

    P(s) = den(s) + (Cp + Cd s) n_theta(s) + (Ct - Cu s) n_tau(s),

linear in the four gains. For the identified plant (``model="table1"``) ``s n_theta`` and
``s n_tau`` are of degree 4 (the torque controller's zero gives a direct feedthrough into
``theta_m'`` and ``tau_J'``), so the leading coefficient ``a4 = Jc Jl + bc Jl (Cd - K Cu)/K``
depends on the gains. Matching ``P(s) = a4 prod(s - p_i)`` coefficient by coefficient is a 5x5
linear system in ``(Cp, Cd, Ct, Cu, a4)``; it is nonsingular exactly when no requested pole sits
on the plant zero ``-K/bc`` (the gain polynomials span ``(bc s + K)`` times all cubics, so
``a4 = K D(-K/bc) / prod(-K/bc - p_i)``). For ``model="paper"`` ``a4 = Jc Jl`` is fixed.

``a4 / (Jc Jl) = 1 + L(inf)`` is the high-frequency return difference of the loop; a design
where it is not positive would need an infinitely fast (or unstable) pole once the derivatives
are filtered, and is refused.

Pole input form (``poles_hz``): four values in Hz.

- a **real** number ``f > 0`` is a real pole at ``s = -2 pi f`` (the paper's "9.5 Hz");
- a **complex** number ``c`` is the s-plane location divided by ``2 pi``: ``s = 2 pi c``
  (so ``-3+5j`` means ``s = -18.8 + 31.4i`` rad/s); non-real values come in conjugate pairs
  (:func:`pole_pair_hz` builds one from natural frequency and damping).

Repeated poles are allowed. Poles in the right half plane, on the imaginary axis, at the origin,
a count other than four, or an unpaired complex value raise :class:`DesignError`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lbrtrack.control.gains import FSFGains
from lbrtrack.control.plants import LoopPlant, PlantModel, as_plant_model, loop_plant
from lbrtrack.errors import DesignError
from lbrtrack.model.params import JointParams
from lbrtrack.model.transfer import Environment

#: Number of poles a full-state-feedback design places (the joint is 4th order).
FSF_ORDER = 4

#: Smallest admissible high-frequency return difference ``a4 / (Jc Jl)``.
MIN_FEEDTHROUGH_RATIO = 1e-6

_TWO_PI = 2.0 * math.pi


def pole_pair_hz(wn_hz: float, zeta: float) -> tuple[complex, complex]:
    """Conjugate pair (s / 2 pi, in Hz) with natural frequency ``wn_hz`` and damping ``zeta``."""
    if not (math.isfinite(wn_hz) and wn_hz > 0.0):
        raise DesignError(f"pole pair: natural frequency must be > 0 Hz, got {wn_hz!r}")
    if not (math.isfinite(zeta) and 0.0 < zeta < 1.0):
        raise DesignError(
            f"pole pair: damping must be in (0, 1) for a complex pair, got {zeta!r}"
            " (give critically or over-damped poles as real frequencies)"
        )
    c = complex(-zeta * wn_hz, wn_hz * math.sqrt(1.0 - zeta * zeta))
    return c, c.conjugate()


def poles_hz_to_s(poles_hz: Sequence[float | complex]) -> np.ndarray:
    """Convert the pole input form of the module docstring to s-plane poles (rad/s).

    Raises :class:`DesignError` for a count other than four, non-numbers, non-finite values,
    poles with ``Re(s) >= 0``, or non-real values without their conjugate.
    """
    if isinstance(poles_hz, str | bytes) or not isinstance(poles_hz, Sequence | np.ndarray):
        raise DesignError(f"poles_hz must be a sequence of {FSF_ORDER} numbers, got {poles_hz!r}")
    values = list(poles_hz)
    if len(values) != FSF_ORDER:
        raise DesignError(
            f"full-state feedback places exactly {FSF_ORDER} poles (the joint is 4th order),"
            f" got {len(values)}: {values!r}"
        )
    poles: list[complex] = []
    for i, v in enumerate(values, start=1):
        if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Number):
            raise DesignError(f"pole {i}: expected a number (Hz), got {v!r}")
        if isinstance(v, numbers.Real):
            f = float(v)
            if not math.isfinite(f):
                raise DesignError(f"pole {i}: must be finite, got {f!r}")
            s = complex(-_TWO_PI * f, 0.0)
            form = f"real {f:g} Hz (s = -2 pi f)"
        else:
            c = complex(v)
            if not (math.isfinite(c.real) and math.isfinite(c.imag)):
                raise DesignError(f"pole {i}: must be finite, got {c!r}")
            s = _TWO_PI * c
            form = f"complex {c} Hz (s = 2 pi c)"
        if s.real >= 0.0:
            where = "on the imaginary axis" if s.real == 0.0 else "in the right half plane"
            raise DesignError(
                f"pole {i}: {form} puts the pole at s = {s.real:.4g}{s.imag:+.4g}i rad/s, {where};"
                " closed-loop poles must have negative real part"
                " (real poles are given as positive frequencies, e.g. 9.5)"
            )
        poles.append(s)
    _check_conjugates(poles)
    return np.array(poles, dtype=complex)


def _check_conjugates(poles: list[complex]) -> None:
    """Raise unless every non-real pole has a matching conjugate (multiplicities included)."""
    unmatched = [p for p in poles if p.imag != 0.0]
    while unmatched:
        p = unmatched.pop(0)
        tol = 1e-9 * abs(p)
        partner = next((i for i, q in enumerate(unmatched) if abs(q - p.conjugate()) <= tol), None)
        if partner is None:
            raise DesignError(
                f"complex pole {p / _TWO_PI:.6g} Hz has no conjugate partner"
                f" {p.conjugate() / _TWO_PI:.6g} Hz; real-coefficient gains need conjugate pairs"
            )
        unmatched.pop(partner)


def characteristic_polynomial(plant: LoopPlant, gains: FSFGains) -> np.ndarray:
    """``den + (Cp + Cd s) n_theta + (Ct - Cu s) n_tau`` (ideal derivatives), descending powers."""
    p = np.polyadd(plant.den, np.polymul([gains.Cd, gains.Cp], plant.n_theta))
    return np.polyadd(p, np.polymul([-gains.Cu, gains.Ct], plant.n_tau))


def _padded(poly: np.ndarray, n: int = FSF_ORDER + 1) -> np.ndarray:
    poly = np.atleast_1d(np.asarray(poly, dtype=float))
    return np.concatenate([np.zeros(n - len(poly)), poly])


@dataclass(frozen=True)
class FSFDesign:
    """Result of :func:`design_fsf`.

    Attributes:
        gains: the FSF gains (eq. 14, signs of :mod:`lbrtrack.control.gains`).
        model, env: the plant the poles were placed on.
        target_poles: requested closed-loop poles, rad/s.
        achieved_poles: roots of the resulting characteristic polynomial, rad/s.
        characteristic: the closed-loop characteristic polynomial (descending powers).
        feedthrough_ratio: ``a4 / (Jc Jl) = 1 + L(inf)``, dimensionless (1 for ``paper``).
    """

    gains: FSFGains
    model: PlantModel
    env: Environment
    target_poles: np.ndarray
    achieved_poles: np.ndarray
    characteristic: np.ndarray
    feedthrough_ratio: float


def design_fsf(
    params: JointParams,
    poles_hz: Sequence[float | complex],
    *,
    model: PlantModel | str = PlantModel.TABLE1,
    env: Environment | str = Environment.FREE,
) -> FSFDesign:
    """Place the four closed-loop poles of the FSF loop (eq. 14) exactly; see the module doc."""
    model = as_plant_model(model)
    targets = poles_hz_to_s(poles_hz)
    plant = loop_plant(params, model, env)
    monic = np.real(np.poly(targets))
    # Frequency scaling s = w0 sigma keeps the 5x5 system well conditioned.
    w0 = float(np.exp(np.mean(np.log(np.abs(targets)))))
    powers = w0 ** np.arange(FSF_ORDER, -1, -1, dtype=float)
    shift = np.array([1.0, 0.0])
    columns = [
        _padded(plant.n_theta),
        _padded(np.polymul(shift, plant.n_theta)),
        _padded(plant.n_tau),
        _padded(-np.polymul(shift, plant.n_tau)),
        -_padded(monic),
    ]
    matrix = np.column_stack(columns) * powers[:, None]
    rhs = -_padded(plant.den) * powers
    col_scale = np.linalg.norm(matrix, axis=0)
    row_scale = np.linalg.norm(matrix / col_scale, axis=1)
    scaled = matrix / col_scale / row_scale[:, None]
    if model is PlantModel.TABLE1:
        zero = -params.K / params.bc
        near = [p for p in targets if abs(p - zero) <= 1e-6 * abs(zero)]
        if near:
            raise DesignError(
                f"a requested pole ({near[0] / _TWO_PI:.6g} Hz) sits on the torque controller's"
                f" zero -K/bc = {zero:.4g} rad/s, which feedback cannot move (singular design)"
            )
    if np.linalg.cond(scaled) > 1e12:
        raise DesignError(
            "pole placement is singular for these poles and this plant"
            f" (condition number {np.linalg.cond(scaled):.3g})"
        )
    solution = np.linalg.solve(scaled, rhs / row_scale) / col_scale
    Cp, Cd, Ct, Cu, a4 = (float(x) for x in solution)
    ratio = a4 / plant.den[0]
    if not ratio > MIN_FEEDTHROUGH_RATIO:
        raise DesignError(
            f"these poles need a high-frequency return difference 1 + L(inf) = {ratio:.3g} <= 0:"
            " the leading coefficient of the characteristic polynomial would vanish or change"
            " sign (an infinitely fast or unstable pole once the derivatives are filtered)"
        )
    gains = FSFGains(Cp=Cp, Cd=Cd, Ct=Ct, Cu=Cu)
    char = characteristic_polynomial(plant, gains)
    char = _padded(char)
    residual = np.max(np.abs((char - a4 * monic) * powers)) / np.max(np.abs(a4 * monic * powers))
    if not residual < 1e-8:
        raise DesignError(
            f"pole placement is numerically ill-conditioned (residual {residual:.3g});"
            " requested poles are too far from the plant's own time scales"
        )
    achieved = np.roots(char)
    return FSFDesign(
        gains=gains,
        model=model,
        env=plant.env,
        target_poles=targets,
        achieved_poles=achieved,
        characteristic=char,
        feedthrough_ratio=float(ratio),
    )


def place_fsf_poles(
    params: JointParams,
    poles_hz: Sequence[float | complex],
    *,
    model: PlantModel | str = PlantModel.TABLE1,
) -> FSFGains:
    """FSF gains (eq. 14) placing the four closed-loop poles ``poles_hz`` of the free joint.

    ``model="table1"`` (default) is exact for the identified plant of Table I; ``"paper"``
    reproduces the published gains (Sec. V.C; see ``docs/design.md``). Pole input form and
    refusals: see the module docstring.
    """
    return design_fsf(params, poles_hz, model=model).gains
