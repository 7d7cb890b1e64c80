"""A smooth nonlinear link-friction model for feedforward (Fig. 4).

``f(v) = (Fc + (Fs - Fc) exp(-(v/vs)^2)) tanh(v/v_eps) + bv v``  (N m, v in rad/s)

Coulomb level ``Fc``, static (Stribeck) peak ``Fs`` decaying over ``vs``, viscous ``bv``, and a
``tanh`` regularisation over ``v_eps`` so that the feedforward's derivatives exist. The linear
model of eq. 2 is ``LinkFriction.viscous(bl)``. The model-based controller inlines these
formulas in its step; :meth:`torque`, :meth:`slope` and :meth:`curvature` are the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lbrtrack.errors import ParameterError


@dataclass(frozen=True, slots=True)
class LinkFriction:
    """Parameters of the smooth Stribeck-Coulomb-viscous friction (see the module doc).

    Attributes: coulomb ``Fc`` N m, static ``Fs`` N m, stribeck_velocity ``vs`` rad/s,
    viscous ``bv`` N m s/rad, smoothing ``v_eps`` rad/s.
    """

    coulomb: float = 0.0
    static: float = 0.0
    stribeck_velocity: float = 0.05
    viscous: float = 0.0
    smoothing: float = 0.01

    def __post_init__(self) -> None:
        for name in ("coulomb", "static", "stribeck_velocity", "viscous", "smoothing"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"LinkFriction: '{name}' must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0.0:
                raise ParameterError(
                    f"LinkFriction: '{name}' must be finite and >= 0, got {value!r}"
                )
            object.__setattr__(self, name, float(value))
        if self.stribeck_velocity <= 0.0 or self.smoothing <= 0.0:
            raise ParameterError("LinkFriction: 'stribeck_velocity' and 'smoothing' must be > 0")

    @classmethod
    def viscous_only(cls, bl: float) -> LinkFriction:
        """The linear friction ``bl v`` of eq. 2."""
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
        """Friction torque ``f(v)``, N m."""
        g, _, _, h, _, _ = self._parts(v)
        return g * h + self.viscous * v

    def slope(self, v: float) -> float:
        """``df/dv``, N m s/rad."""
        g, g1, _, h, h1, _ = self._parts(v)
        return g1 * h + g * h1 + self.viscous

    def curvature(self, v: float) -> float:
        """``d^2 f/dv^2``, N m s^2/rad^2."""
        g, g1, g2, h, h1, h2 = self._parts(v)
        return g2 * h + 2.0 * g1 * h1 + g * h2
