"""The desired link trajectory sample handed to a controller each cycle.

Shared vocabulary of the trajectories, the targets and the run-time controllers (it sits below
all three; ``lbrtrack.control.runtime.Reference`` re-exports it).
"""

from __future__ import annotations

__all__ = ["Reference"]


class Reference:
    """Desired link position and derivatives at one instant (mutable, preallocated, reused).

    Attributes (SI): ``pos`` theta_l,des (rad), ``vel`` (rad/s), ``acc`` (rad/s^2),
    ``jerk`` (rad/s^3), ``snap`` (rad/s^4). Derivatives a source cannot provide are 0.
    A trajectory fills one instance in place every cycle (no allocation on the 1 kHz path).
    """

    __slots__ = ("acc", "jerk", "pos", "snap", "vel")

    def __init__(
        self,
        pos: float = 0.0,
        vel: float = 0.0,
        acc: float = 0.0,
        jerk: float = 0.0,
        snap: float = 0.0,
    ) -> None:
        self.pos = pos
        self.vel = vel
        self.acc = acc
        self.jerk = jerk
        self.snap = snap

    def set(
        self, pos: float, vel: float = 0.0, acc: float = 0.0, jerk: float = 0.0, snap: float = 0.0
    ) -> Reference:
        """Overwrite every field; returns ``self``."""
        self.pos = pos
        self.vel = vel
        self.acc = acc
        self.jerk = jerk
        self.snap = snap
        return self

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        """``(pos, vel, acc, jerk, snap)``."""
        return (self.pos, self.vel, self.acc, self.jerk, self.snap)

    def __repr__(self) -> str:
        return (
            f"Reference(pos={self.pos!r}, vel={self.vel!r}, acc={self.acc!r}, "
            f"jerk={self.jerk!r}, snap={self.snap!r})"
        )
