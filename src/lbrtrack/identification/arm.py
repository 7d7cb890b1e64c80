"""The whole arm identified: A2-A7 each chirped at a pose chosen for it, ``M(q)`` the prior.

On the coupled arm a joint is chirped through FRI while the other six are held by a PD on
their motor positions (:mod:`lbrtrack.identification.arm_pose`). The held joints are
series-elastic joints, not a clamp, so the excited joint's "link" is the rest of the arm:
at the tracking start pose A4's Table I fit sees 0.50 kg m^2 on the linear arm (the held-arm
prediction) and 0.39 with every non-ideality, against ``M_44`` = 0.72 kg m^2. Two couplings make
that gap, both measured by the rigid model's mass matrix:

- **inertial coupling**: the excited link's motion drives the other links through the
  off-diagonal ``M_jk``; with the others free the joint sees ``1 / (M^-1)_jj``, with them
  rigid ``M_jj``, and the held arm lies between. The *decoupling* of joint ``j`` at ``q``,
  ``r_j(q) = 1 / (M_jj (M^-1)_jj)`` (0..1), is 1 exactly when the excited link's motion does
  not load any other joint (the ``j``-th row of ``M`` is orthogonal, through ``M^-1``, to the
  others). At the start pose A4 has ``r`` = 0.62 (0.52 with the 2 kg tool): the fit sees
  ``M_44`` shared with A2 and A6, whose axes are parallel to A4's there.
- **the pose**: gravity (compensated by the robot at its link estimate, so its load and its
  stiffness should stay small where the model and the compensation could differ) and the
  conditioning of ``M_jj(q)`` itself (how far the chirp's motion moves it).

:func:`choose_pose` picks, per joint, the pose that maximises ``r_j`` (the others' axes turned
perpendicular to the joint's: at ``r_j`` >= 0.99 the held arm's response is the single joint's
with ``Jl = M_jj`` within a per cent, so the fit's ``Jl`` *is* ``M_jj``), with the gravity torques
and the sensitivity ``|dM_jj/dq|`` small and ``M_jj`` not vanishing against the motor.
:data:`ARM_IDENTIFICATION_POSES` holds its result for the iiwa 14 with
:data:`IDENTIFICATION_TOOL`. At such a pose the rigid model's ``M_jj`` is the prior of the
link inertia: the fit starts there and :func:`fit_with_inertia_prior` can hold it there,
fitting ``Jc, bc, bl, K`` alone (the inertia known from the model, the drive from the data).

Units SI: rad, kg m^2, N m, N m/rad, N m s/rad, s, Hz.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.model.params import JointParams

__all__ = [
    "ARM_IDENTIFICATION_POSES",
    "FRICTION_SWEEP",
    "IDENTIFICATION_TOOL",
    "PARAMETER_GOAL",
    "SLEW_SHARE",
    "FrictionSweep",
    "ParameterRow",
    "PoseScore",
    "arm_chirp",
    "choose_pose",
    "compare_parameters",
    "decoupling",
    "fit_link_friction",
    "fit_with_inertia_prior",
    "format_parameter_table",
    "score_pose",
]

N = 7
#: The identification's tool on the flange (kg; m, flange frame): 2 kg 0.1 m off the flange
#: axis, so that the wrist links are heavy enough to be seen (bare, ``M_77`` = 0.0005 kg m^2 is
#: a three-hundredth of A7's motor; with it 0.0205).
IDENTIFICATION_TOOL: tuple[float, tuple[float, float, float]] = (2.0, (0.1, 0.0, 0.06))
#: Relative error goal of every identified parameter (``Jc, bc, Jl, bl, K``) against the truth.
PARAMETER_GOAL = 0.10
#: The fitted parameters, in table order.
PARAMETERS = ("Jc", "bc", "Jl", "bl", "K")


def decoupling(mass_matrix: Any, joint: int) -> float:
    """``r_j = 1 / (M_jj (M^-1)_jj)`` of ``mass_matrix`` (``M(q)``, kg m^2): 1 when joint
    ``joint``'s link loads no other joint's coordinate at this pose (then the held arm's fit
    sees ``M_jj``), towards 0 when it is shared."""
    M = np.asarray(mass_matrix, dtype=float)
    if M.shape != (N, N) or not np.all(np.isfinite(M)):
        raise ParameterError(f"decoupling: mass matrix must be a finite {N}x{N}, got {M.shape}")
    if isinstance(joint, bool) or not isinstance(joint, int) or not 0 <= joint < N:
        raise ParameterError(f"decoupling: joint must be an index 0..6, got {joint!r}")
    return float(1.0 / (M[joint, joint] * np.linalg.inv(M)[joint, joint]))


@dataclass(frozen=True)
class PoseScore:
    """What makes a pose good for one joint's chirp (SI units).

    Attributes:
        joint: 0-based.
        pose: the seven joint positions, rad.
        decoupling: ``r_j`` (:func:`decoupling`).
        m_jj: ``M(q)[j, j]``, kg m^2 (the prior of the link inertia).
        gravity: largest gravity torque on any joint at the pose, N m.
        sensitivity: ``|dM_jj/dq|`` (2-norm over the seven positions), kg m^2/rad.
    """

    joint: int
    pose: tuple[float, ...]
    decoupling: float
    m_jj: float
    gravity: float
    sensitivity: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "joint": f"A{self.joint + 1}",
            "q": list(self.pose),
            "decoupling": self.decoupling,
            "M_jj": self.m_jj,
            "gravity_max_Nm": self.gravity,
            "dM_jj_dq": self.sensitivity,
        }


def score_pose(dynamics: Any, joint: int, q: Sequence[float]) -> PoseScore:
    """:class:`PoseScore` of ``q`` for ``joint`` on ``dynamics`` (an
    :class:`~lbrtrack.model.rigid.ArmDynamics`)."""
    q = np.asarray(q, dtype=float)
    M = dynamics.mass_matrix(q)
    h = 1e-5
    grad = np.empty(N)
    for i in range(N):
        dq = np.zeros(N)
        dq[i] = h
        grad[i] = (dynamics.mass_matrix(q + dq)[joint, joint] - M[joint, joint]) / h
    return PoseScore(
        joint,
        tuple(float(x) for x in q),
        decoupling(M, joint),
        float(M[joint, joint]),
        float(np.max(np.abs(dynamics.gravity(q)))),
        float(np.linalg.norm(grad)),
    )


def _objective(dynamics: Any, joint: int, jc: float) -> Callable[[np.ndarray], float]:
    """Cost of a pose for ``joint``: coupling first, then gravity, then a link that vanishes
    against its motor (``M_jj / Jc``)."""

    def cost(x: np.ndarray) -> float:
        q = np.concatenate([[0.0], x])  # A1 changes no M(q)
        M = dynamics.mass_matrix(q)
        r = decoupling(M, joint)
        g = float(np.max(np.abs(dynamics.gravity(q))))
        ratio = M[joint, joint] / jc
        return 20.0 * (1.0 - r) + 0.01 * g - 0.2 * math.log(min(ratio, 1.0))

    return cost


def choose_pose(
    dynamics: Any,
    joint: int,
    jc: float,
    *,
    range_share: float = 0.8,
    samples: int = 300,
    seed: int = 0,
) -> PoseScore:
    """The pose for ``joint``'s chirp on ``dynamics`` (an :class:`~lbrtrack.model.rigid.
    ArmDynamics`, with the tool) (module doc): ``samples`` random poses over ``range_share`` of
    each range, the best four refined by L-BFGS-B on the cost (coupling ``20 (1 - r_j)``, gravity
    ``0.01 max|g|`` per N m, ``-0.2 log(M_jj / Jc)`` while the link is lighter than its motor
    ``jc`` kg m^2). A1 is held at 0 (no ``M(q)`` depends on it). Deterministic for a seed."""
    from scipy.optimize import minimize

    if isinstance(joint, bool) or not isinstance(joint, int) or not 1 <= joint < N:
        raise ParameterError(f"choose_pose: joint must be an index 1..6 (A2-A7), got {joint!r}")
    if not (0.0 < range_share <= 1.0):
        raise ParameterError(f"choose_pose: range share must be in (0, 1], got {range_share}")
    robot = dynamics.robot
    lo = range_share * np.asarray(robot.position_min[1:], dtype=float)
    hi = range_share * np.asarray(robot.position_max[1:], dtype=float)
    cost = _objective(dynamics, joint, jc)
    rng = np.random.default_rng(seed)
    starts = rng.uniform(lo, hi, size=(samples, N - 1))
    ranked = sorted(starts, key=cost)[:4]
    best = min(
        (
            minimize(cost, x0, bounds=list(zip(lo, hi, strict=True)), method="L-BFGS-B")
            for x0 in ranked
        ),
        key=lambda o: o.fun,
    )
    q = np.concatenate([[0.0], np.round(best.x, 3)])
    return score_pose(dynamics, joint, q)


#: The chosen pose of each of A2-A7 (0-based joint -> seven positions, rad) for the iiwa 14
#: with :data:`IDENTIFICATION_TOOL`: :func:`choose_pose` (seed 0, with the emulated joints'
#: ``Jc``), rounded to mrad
#: (``tests/identification/test_arm.py`` checks each is decoupled, light on gravity and
#: inside the range).
ARM_IDENTIFICATION_POSES: dict[int, tuple[float, ...]] = {
    1: (0.0, -0.023, 1.571, 0.0, 0.0, 0.0, -1.571),
    2: (0.0, 0.672, 0.142, 1.489, 1.739, 1.676, -0.333),
    3: (0.0, 0.0, 1.575, -0.07, -1.574, 0.0, -1.571),
    4: (0.0, 0.0, -0.006, -0.516, 0.378, -1.566, 1.571),
    5: (0.0, 0.0, 0.743, 0.05, -2.24, 1.676, 0.0),
    6: (0.0, 0.0, 0.0, 0.0, 0.0, -0.503, 0.0),
}


#: The wrist's chirp's rate taper as a share of the drive's slew limit (:func:`arm_chirp`).
SLEW_SHARE = 0.5


def arm_chirp(
    joint: int, jc: float, m_jj: float, slew_rate: float, *, quick: bool = False
) -> tuple[float, float, float, float, float]:
    """``(f0_hz, f1_hz, amplitude N m, rate taper N m/s, period s)`` of ``joint``'s chirp, for a
    motor ``jc`` and a link ``m_jj`` (kg m^2).

    A2-A4 1.5-100 Hz (their antiresonances ``sqrt(K / M_jj)`` at 8-20 Hz, the torque loop's
    zero ``K / bc`` at 52 Hz: a band to 50 Hz left A3's ``bc`` 21 % off), 15 N m per kg m^2 of
    ``Jc + M_jj`` (at most 30 N m); the wrist (A5-A7) 3-150 Hz (antiresonances at 35-120 Hz),
    20 N m per kg m^2. Either way the motor's speed at the lowest frequency is about 1.6 and
    1.1 rad/s (the safety bound is 2) and its travel 0.17 and 0.06 rad, and the chirp is as
    large against the joint's friction and ripple as the drive allows. The rate taper of A2-A4
    is 90 % of the drive's slew limit ``slew_rate`` N m/s (at most 1500): a chirp whose rate the
    drive clips acts otherwise than its logged command (A4, slew 1100 N m/s, a 1500 N m/s
    taper: ``Jc`` +17 %). The wrist's, on its bias-velocity carrier, is :data:`SLEW_SHARE` of
    it: the drive limits the command's rate in each of its 0.5 ms sub-steps
    (``docs/simulation.md``), so a 1 ms sample's step above half of what the limit allows per
    sample is spread over two sub-steps and acts later than logged by a fraction of a
    sub-step, a phase that the fit reads as a lower torque-loop zero ``K / bc`` (A7: ``bc``
    -10.6 % at a 75 % taper, +1.4 % with the slew limit off, -2.7 % at 50 %; A5 -8.8 to -2.3 %,
    A6 -8.2 to -3.1 %; below 45 % the high band's chirp is too small against the friction and
    ripple: A7 at 40 % -32 %). A2-A4 without a carrier keep 90 %: at 50 % their ``bc`` came out
    -12.5, -20 and -16 % (the smaller chirp against the motor's friction at its reversals).
    The chirp starts above the link's viscous pole ``bl / Jl`` (0.5-1 Hz):
    ``bl`` is not taken from the low bins (:class:`FrictionSweep`).
    ``quick`` keeps the same chirp: the refinement costs the same on a shorter log (its
    segments are what it simulates), and shorter ones were not shown to identify as well."""
    period = 8.0
    rate = min(1500.0, 0.9 * slew_rate)
    if joint >= 4:
        return 3.0, 150.0, 20.0 * (jc + m_jj), SLEW_SHARE * slew_rate, period
    return 1.5, 100.0, min(15.0 * (jc + m_jj), 30.0), rate, period


def fit_with_inertia_prior(free: Any, start: JointParams, m_jj: float) -> Any:
    """Table I fit of a free-space :class:`~lbrtrack.identification.spectra.ResponseSet` with
    the link inertia held at the rigid model's ``m_jj`` (kg m^2): ``Jc, bc, bl, K`` fitted from
    ``start`` (the identification's fitter, its delay search and robust refinement); the
    :class:`~lbrtrack.identification.fit.FitResult`."""
    from lbrtrack.identification.fit import DEFAULT_DELAYS, fit_subset

    if not (math.isfinite(m_jj) and m_jj > 0.0):
        raise ParameterError(f"inertia prior: M_jj must be > 0 kg m^2, got {m_jj}")
    return fit_subset(free, replace(start, Jl=m_jj), ("Jc", "bc", "bl", "K"), DEFAULT_DELAYS)


@dataclass(frozen=True)
class FrictionSweep:
    """The link's friction from steady-state velocities (paper Sec. III, Fig. 4) on the held arm.

    The paper commands torques and records the velocities they settle at; on the arm the weak
    position loop's bias-velocity carrier (:class:`~lbrtrack.identification.excitation.
    WeakPositionLoop`, no chirp) moves the joint back and forth over ``+-travel`` rad at each of
    ``speeds`` (rad/s) in turn, one session each, and each leg's part inside a band about the
    start (:meth:`windows`, the same band for both signs) is one :class:`~lbrtrack.
    identification.friction.SteadyPoint` (:meth:`points`: gravity's position dependence fitted
    out): at a constant link velocity eq. 2 leaves ``tau_J = f(omega)``, and ``bc`` (which acts
    on the spring's deflection rate, eq. 6) and the motor's own friction (compensated by the
    drive, eq. 4) do not enter it. :func:`fit_link_friction` fits Coulomb, viscous and an
    offset to the points.

    Why (measured, ``docs/arm.md``): under the chirp's one-speed carrier the link's viscous and
    Coulomb torques are the same signal (``bl |v| + Fc`` with ``|v|`` = 0.3 rad/s), and the
    refinement split the sum wrongly (A6: ``Fc`` 0.71 and ``bl`` 0.23 against 0.6 and 0.6,
    A7: 0.34 and 0.014 against 0.3 and 0.15); A2's chirp on its 6.7 kg m^2 link moves it at a
    median 0.03 rad/s, inside its Stribeck region, where the refinement's ``bl`` came out -34 %.
    Several constant speeds well above the Stribeck velocity (0.05 rad/s) separate the two.

    Attributes:
        speeds: carrier speeds, rad/s (each at most ``velocity_share`` of the axis's limit).
        travel: carrier half range, rad (inside the safety bound's 0.6 rad with the loop's lag).
        gain: the carrier's velocity gain per kg m^2 of ``Jc + M_jj``, N m s/rad per kg m^2.
        stiffness: the loop's position gain on the carrier per kg m^2 of ``Jc + M_jj``,
            N m/rad per kg m^2 (with ``gain`` a pole pair near 2 Hz, damping 1: the joint held
            to the carrier's speed against its friction; the chirp's weak loop, 10 N m/rad
            whatever the joint, let A4 stick and slip at 0.15 rad/s).
        legs: whole legs of each speed's session after its first half leg (half of them of
            each sign).
        settle: share of the travel at each end left out (the reversal's transient): the
            points average over ``+-(1 - 2 settle) travel``.
        velocity_share: largest share of the axis's velocity limit a speed may take.
    """

    speeds: tuple[float, ...] = (0.15, 0.3, 0.45, 0.6)
    travel: float = 0.3
    gain: float = 25.0
    stiffness: float = 150.0
    legs: int = 4
    settle: float = 0.25
    velocity_share: float = 0.5

    def __post_init__(self) -> None:
        if len(self.speeds) < 2 or not all(math.isfinite(v) and v > 0.0 for v in self.speeds):
            raise ParameterError(
                f"friction sweep: at least two speeds > 0 rad/s, got {self.speeds!r}"
            )
        if isinstance(self.legs, bool) or not isinstance(self.legs, int) or self.legs < 2:
            raise ParameterError(f"friction sweep: legs must be an integer >= 2, got {self.legs!r}")
        for name in ("travel", "gain", "stiffness", "velocity_share"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"friction sweep: {name} must be > 0, got {value!r}")
        if not 0.0 <= self.settle < 0.45:
            raise ParameterError(f"friction sweep: settle must be in [0, 0.45), got {self.settle}")

    def speeds_for(
        self, velocity_limit: float, inertia: float, max_torque: float
    ) -> tuple[float, ...]:
        """The speeds (rad/s) for an axis whose velocity limit is ``velocity_limit`` rad/s and
        whose motor and link weigh ``inertia`` kg m^2 (``Jc + M_jj``) under a torque bound of
        ``max_torque`` N m: each at most ``velocity_share`` of the limit, and none whose
        reversal (a momentum change of ``2 v inertia``, at the torque bound) takes more than a
        quarter of the time the leg spends before its window (``2 settle travel / v``):
        ``v^2 <= settle travel max_torque / (4 inertia)`` (A2, 7.7 kg m^2: 0.31 rad/s; its
        0.45 and 0.74 rad/s windows were not yet steady, the points 0.5-0.8 N m off). Refused
        when fewer than two remain."""
        top = self.velocity_share * velocity_limit
        settled = math.sqrt(self.settle * self.travel * max_torque / (4.0 * inertia))
        speeds = tuple(sorted({min(v, top) for v in self.speeds if v <= settled}))
        if len(speeds) < 2:
            raise ParameterError(
                f"friction sweep: a velocity limit of {velocity_limit} rad/s and"
                f" {inertia} kg m^2 at {max_torque} N m leave fewer than two speeds of"
                f" {self.speeds!r} (steady up to {settled:.3g} rad/s)"
            )
        return speeds

    def loop(self, speed: float, inertia: float) -> Any:
        """The weak loop with the carrier at ``speed`` rad/s for ``inertia`` (``Jc + M_jj``,
        kg m^2)."""
        from lbrtrack.identification.excitation import WeakPositionLoop

        return WeakPositionLoop(
            Kp=self.stiffness * inertia,
            bias_velocity=speed,
            bias_range=self.travel,
            bias_gain=self.gain * inertia,
        )

    def seconds(self, speed: float) -> float:
        """Duration of the session at ``speed`` rad/s: the first half leg, ``legs`` whole ones
        and a tenth of one (the loop's lag), s."""
        return (1.0 + 2.0 * self.legs + 0.2) * self.travel / speed

    def windows(self, log: Any, speed: float) -> list[tuple[int, int]]:
        """``(start, stop)`` rows of each whole leg of ``log`` (one speed's session; its rows are
        the loop's cycles from the start) whose motor position lies within ``+-(1 - 2 settle)
        travel`` of the start: the same band for both signs, the reversal's transient outside
        it. The first, half leg is left out, as is a leg the log cut short."""
        loop = self.loop(speed, 1.0)
        dt, n = log.dt, len(log.t)
        sign = np.array([loop.carrier(k, dt)[1] > 0.0 for k in range(n)])
        edges = np.flatnonzero(np.diff(sign)) + 1
        leg = round(2.0 * self.travel / speed / dt)
        band = (1.0 - 2.0 * self.settle) * self.travel
        x = log.theta_m - log.theta_m[0]
        out = []
        for a, b in itertools.pairwise(edges):
            idx = a + np.flatnonzero(np.abs(x[a:b]) <= band)
            if b - a >= 0.9 * leg and len(idx) >= 10:
                out.append((int(idx[0]), int(idx[-1]) + 1))
        return out

    def points(
        self, runs: Sequence[tuple[Any, float]], link_inertia: float, degree: int = 3
    ) -> list[Any]:
        """One :class:`~lbrtrack.identification.friction.SteadyPoint` per window
        (:meth:`windows`) of the ``runs`` (``(log, speed)`` of each session, all from the same
        start): its velocity from a parabola through ``theta_m`` (rad/s), its friction torque
        the window's constant in one least-squares fit of every window's ``tau_J`` to a
        constant per window plus a polynomial of ``degree`` in the position shared by all
        (gravity's part of ``tau_J``, which the robot compensates on the motor, not in the
        spring: on A2 at its pose 8 N m RMS over the band, against a friction of 2-11 N m),
        less the window's inertial torque ``link_inertia * alpha`` (kg m^2)."""
        from lbrtrack.identification.friction import SteadyPoint

        wins, xs, ys = [], [], []
        for log, speed in runs:
            x0 = log.theta_m[0]
            for s, e in self.windows(log, speed):
                t = log.t[s:e] - 0.5 * (log.t[s] + log.t[e - 1])
                c2, c1, _ = np.polyfit(t, log.theta_m[s:e], 2)
                wins.append((float(c1), s, e))
                xs.append(log.theta_m[s:e] - x0)
                ys.append(log.tau_J[s:e] - link_inertia * 2.0 * float(c2))
        if not wins:
            return []
        x = np.concatenate(xs) / self.travel
        A = np.zeros((len(x), len(wins) + degree))
        row = 0
        for i, xi in enumerate(xs):
            A[row : row + len(xi), i] = 1.0
            row += len(xi)
        for d in range(1, degree + 1):
            A[:, len(wins) + d - 1] = x**d
        coef, *_ = np.linalg.lstsq(A, np.concatenate(ys), rcond=None)
        return [
            SteadyPoint(0.0, w, float(c), abs(w) < 0.01, s, e)
            for (w, s, e), c in zip(wins, coef[: len(wins)], strict=True)
        ]


#: The sweep ``demo --arm`` runs on each of A2-A7.
FRICTION_SWEEP = FrictionSweep()


def fit_link_friction(points: Sequence[Any]) -> Any:
    """Coulomb, viscous and offset of the link friction fitted to the sweep's steady points
    (:func:`lbrtrack.identification.friction.fit_friction`, linear least squares on the moving
    points of both signs); the :class:`~lbrtrack.identification.friction.FrictionFit`."""
    from lbrtrack.identification.friction import fit_friction

    return fit_friction(list(points))


@dataclass(frozen=True)
class ParameterRow:
    """One identified parameter against the truth: ``error = identified / true - 1``."""

    joint: int
    name: str
    true: float
    identified: float
    goal: float = PARAMETER_GOAL

    @property
    def error(self) -> float:
        return self.identified / self.true - 1.0

    @property
    def ok(self) -> bool:
        return math.isfinite(self.error) and abs(self.error) <= self.goal

    def as_dict(self) -> dict[str, Any]:
        return {
            "joint": f"A{self.joint + 1}",
            "parameter": self.name,
            "true": self.true,
            "identified": self.identified,
            "error": self.error,
            "goal": self.goal,
            "ok": self.ok,
        }


def compare_parameters(
    joint: int, identified: JointParams, true: JointParams, goal: float = PARAMETER_GOAL
) -> list[ParameterRow]:
    """``Jc, bc, Jl, bl, K`` of ``identified`` against ``true`` for ``joint`` (0-based), each a
    :class:`ParameterRow` with the relative ``goal`` (0.1: 10 %)."""
    return [
        ParameterRow(joint, n, float(getattr(true, n)), float(getattr(identified, n)), goal)
        for n in PARAMETERS
    ]


def format_parameter_table(rows: Sequence[ParameterRow]) -> str:
    """The rows as a Markdown table: joint, parameter, true, identified, error, goal."""
    lines = [
        "| joint | parameter | true | identified | error | goal |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| A{r.joint + 1} | {r.name} | {r.true:.4g} | {r.identified:.4g} |"
            f" {100 * r.error:+.1f} % | {100 * r.goal:.0f} %{'' if r.ok else ' (missed)'} |"
        )
    return "\n".join(lines)
