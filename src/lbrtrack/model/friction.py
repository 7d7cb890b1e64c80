"""The link-friction curve of the joint (paper Fig. 4): one smooth Stribeck-Coulomb-viscous form.

    f(v) = (Fc + (Fs - Fc) exp(-(v/vs)^2)) tanh(v/v_eps) + bv v        (N m, v in rad/s)

Coulomb level ``Fc``, static (break-away) peak ``Fs >= Fc`` decaying over the Stribeck velocity
``vs``, viscous slope ``bv``, and a ``tanh`` regularisation of the sign over ``v_eps`` so that the
feedforward's derivatives exist. The linear friction of eq. 2 is ``LinkFriction.viscous_only(bl)``.

This is the friction the identification fits
(:func:`lbrtrack.identification.friction.fit_friction`), a parameter file's ``[friction]`` table
holds and the model-based controller's feedforward uses (it inlines :meth:`LinkFriction.torque`,
:meth:`~LinkFriction.slope` and :meth:`~LinkFriction.curvature` in its step). The simulator's
own friction (with true sticking, :class:`lbrtrack.simulation.LinkFrictionSettings`) gives one
with ``LinkFrictionSettings.curve``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from lbrtrack.errors import ParameterError

__all__ = ["LinkFriction"]

_UNITS = {
    "coulomb": "N m",
    "static": "N m",
    "stribeck_velocity": "rad/s",
    "viscous": "N m s/rad",
    "smoothing": "rad/s",
}
#: Keys of ``[friction]`` tables written before the friction types were merged.
_LEGACY_KEYS = {"smoothing_velocity": "smoothing"}
#: Keys of a ``[friction]`` table that describe the fit, not the curve (kept, not read).
_FIT_KEYS = frozenset({"torque_offset", "rms_residual", "points"})


#: Largest plausible value of each friction key read from a file (SI units; a joint whose
#: friction torque exceeds 1e4 N m, or whose smoothing spans 1e3 rad/s, is a corrupt file).
FRICTION_MAXIMA: dict[str, float] = {
    "coulomb": 1e4,
    "static": 1e4,
    "stribeck_velocity": 1e3,
    "viscous": 1e5,
    "smoothing": 1e3,
}


def _check_plausible(friction: LinkFriction, where: str) -> None:
    """Raise naming ``where`` and the key when a value exceeds :data:`FRICTION_MAXIMA`."""
    for key, top in FRICTION_MAXIMA.items():
        value = getattr(friction, key)
        if value > top:
            raise ParameterError(
                f"{where}: key '{key}' = {value!r} {_UNITS[key]} is not physically plausible;"
                f" expected at most {top:g} {_UNITS[key]}"
            )


@dataclass(frozen=True, slots=True)
class LinkFriction:
    """Parameters of the smooth link friction (module docstring), SI units.

    Attributes
    ----------
    coulomb : float
        ``Fc``, N m (>= 0).
    static : float
        ``Fs``, N m (>= ``coulomb``): break-away torque.
    stribeck_velocity : float
        ``vs``, rad/s (> 0).
    viscous : float
        ``bv``, N m s/rad (>= 0).
    smoothing : float
        ``v_eps`` of the smoothed sign, rad/s (> 0).
    """

    coulomb: float = 0.0
    static: float = 0.0
    stribeck_velocity: float = 0.05
    viscous: float = 0.0
    smoothing: float = 0.01

    def __post_init__(self) -> None:
        for name, unit in _UNITS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(
                    f"friction key '{name}' must be a number ({unit}), got {value!r}"
                )
            strict = name in ("stribeck_velocity", "smoothing")
            if not math.isfinite(value) or value < 0.0 or (strict and value == 0.0):
                bound = "> 0" if strict else ">= 0"
                raise ParameterError(
                    f"friction key '{name}' must be a finite number {bound} ({unit}), got {value!r}"
                )
            object.__setattr__(self, name, float(value))
        if self.static < self.coulomb:
            raise ParameterError(
                f"friction key 'static' ({self.static:g} N m) must be >= 'coulomb'"
                f" ({self.coulomb:g} N m)"
            )

    @classmethod
    def viscous_only(cls, bl: float) -> LinkFriction:
        """The linear friction ``bl v`` of eq. 2 (``bl`` in N m s/rad)."""
        return cls(viscous=bl)

    def _parts(self, v: float) -> tuple[float, float, float, float, float, float]:
        d = self.static - self.coulomb
        vs2 = self.stribeck_velocity**2
        e = math.exp(-v * v / vs2)
        g = self.coulomb + d * e
        g1 = -2.0 * v / vs2 * d * e
        g2 = d * e * (4.0 * v * v / (vs2 * vs2) - 2.0 / vs2)
        h = math.tanh(v / self.smoothing)
        h1 = (1.0 - h * h) / self.smoothing
        h2 = -2.0 * h * h1 / self.smoothing
        return g, g1, g2, h, h1, h2

    def torque(self, v: float) -> float:
        """Friction torque ``f(v)`` (N m) at link velocity ``v`` (rad/s)."""
        g, _, _, h, _, _ = self._parts(v)
        return g * h + self.viscous * v

    def evaluate(self, omega: float) -> float:
        """Same as :meth:`torque` (scalar, allocation-free)."""
        return self.torque(omega)

    def slope(self, v: float) -> float:
        """``df/dv``, N m s/rad."""
        g, g1, _, h, h1, _ = self._parts(v)
        return g1 * h + g * h1 + self.viscous

    def curvature(self, v: float) -> float:
        """``d^2 f/dv^2``, N m s^2/rad^2."""
        g, g1, g2, h, h1, h2 = self._parts(v)
        return g2 * h + 2.0 * g1 * h1 + g * h2

    def as_dict(self) -> dict[str, float]:
        """The ``[friction]`` table (SI units)."""
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_mapping(cls, data: Any, where: str = "[friction]") -> LinkFriction:
        """Build from a ``[friction]`` table; errors name ``where`` and the key.

        Parameters
        ----------
        data : dict
            ``coulomb``, ``viscous``, ``static`` (required), ``stribeck_velocity``,
            ``smoothing`` (optional; ``smoothing_velocity`` is read as ``smoothing``); the fit's
            ``torque_offset``, ``rms_residual``, ``points`` are allowed and ignored.
        where : str
            ``"FILE [friction]"`` for error messages.

        Returns
        -------
        LinkFriction
        """
        if not isinstance(data, dict):
            raise ParameterError(f"{where}: expected a table, got {data!r}")
        allowed = {f.name for f in fields(cls)}
        values: dict[str, Any] = {}
        for key, value in data.items():
            name = _LEGACY_KEYS.get(key, key)
            if name in allowed:
                if name in values:
                    raise ParameterError(f"{where}: key '{name}' given twice (as '{key}')")
                values[name] = value
            elif key not in _FIT_KEYS:
                raise ParameterError(
                    f"{where}: unknown key '{key}'; expected some of {sorted(allowed)}"
                )
        missing = [k for k in ("coulomb", "viscous", "static") if k not in values]
        if missing:
            raise ParameterError(f"{where}: missing friction key(s) {missing}")
        try:
            friction = cls(**values)
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from None
        _check_plausible(friction, where)
        return friction
