"""What joint A1 is asked to do in a live run, and the bumpless re-anchoring after a resync.

Two kinds of desired link motion feed the loop (both fill a preallocated
:class:`~lbrtrack.control.runtime.Reference` in place, allocation-free):

- :class:`AnchoredTrajectory`: a :class:`~lbrtrack.trajectories.Trajectory` played *relative*
  to where the arm is when commanding starts: ``theta_l,des(t) = theta_anchor + q(u) - q(0)``
  with ``u`` the robot time since the first COMMANDING_ACTIVE cycle (s). ``run`` uses it.
- :class:`LiveTarget`: the absolute A1 angle published by a
  :class:`~lbrtrack.targets.TargetConditioner` into a :class:`~lbrtrack.targets.LatestTarget`,
  read at the local clock without waiting. ``track`` uses it.

:class:`ReanchorBlend` makes every later resync (a gap, a new entry into COMMANDING) bumpless:
at the resync the desired position is moved onto the measured link estimate
``theta_l = theta_m - tau_J/K`` (eq. 3) and the offset ``p0 = theta_l - theta_base`` decays to
zero along a quintic ``p(s) = p0 (1 - 10 s^3 + 15 s^4 - 6 s^5)``, ``s = tau/T``, whose
velocity and acceleration vanish at both ends. The desired motion also starts at the arm's
velocity and acceleration: after a stop or a restart the arm is at rest, so velocity and
acceleration offsets ``v0 = -omega_base``, ``a0 = -alpha_base`` decay along the quintic Hermite
terms ``v0 T (s - 6 s^3 + 8 s^4 - 3 s^5)`` and ``a0 T^2 (s^2 - 3 s^3 + 3 s^4 - s^5)/2`` (the
trajectory's velocity is not asked of an arm at rest: no torque step at re-entry); across a
short gap inside COMMANDING_ACTIVE the arm's velocity is the mean rate over the gap. ``T``
is long enough that the blend itself stays within ``max_velocity`` (peak ``1.875 |p0| / T``)
and ``max_acceleration`` (peak ``5.774 |p0| / T^2``, and ``3.94 |v0| / T`` for the velocity
term). The desired motion is then continuous in position at every resync, and
rejoins the original trajectory (or the live target) after ``T``. When commanding starts on a
desired motion that already moves (a trajectory whose start has a velocity, a hand already
moving), no offset is added to it: :class:`JoinFollower`, a jerk-limited tracking filter,
starts at the arm's state and follows the target itself until it has converged onto it
(position, velocity and acceleration), then hands over to the target exactly.
"""

from __future__ import annotations

import math

from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.targets.handoff import LatestTarget
from lbrtrack.trajectories import Trajectory

__all__ = [
    "AnchoredTrajectory",
    "JoinFollower",
    "LiveTarget",
    "ReanchorBlend",
]


#: Peak |velocity| of the quintic blend per unit offset and blend time (15/8).
_PEAK_VEL = 1.875
#: Peak |acceleration| of the quintic blend per unit offset and blend time squared (10/sqrt(3)).
_PEAK_ACC = 10.0 / math.sqrt(3.0)
#: Peak |acceleration| of the velocity term per unit velocity offset over the blend time
#: (max |H1''| on [0, 1], at s = 0.2428).
_PEAK_ACC_PER_VEL = 3.94


#: The join follower's jerk bound beyond the target's own largest jerk, rad/s^3.
JOIN_JERK = 20.0
#: The join follower's position gain near the target, 1/s (its velocity loop 4x, its
#: acceleration loop 16x as fast: 80 and 320 1/s, a cascade that settles without overshoot).
JOIN_GAIN = 20.0
#: The fraction of the follower's acceleration bound its approach curve brakes with (the rest
#: is margin for the jerk-limited inner loops: no overshoot of a target at rest).
JOIN_BRAKE = 0.7
#: The fraction of the jerk-limited stopping speed ``(d sqrt(J))^(2/3)`` the approach asks.
JOIN_JERK_CURVE = 0.6
#: The follower has converged (and hands over to the target exactly) when it is within these
#: of the target: rad, rad/s, rad/s^2.
JOIN_DONE = (1e-5, 1e-4, 1e-2)


def _clamp_to(x: float, bound: float) -> float:
    """``x`` within ``+-bound`` (the same comparisons as the native core's)."""
    if x > bound:
        return bound
    if x < -bound:
        return -bound
    return x


class JoinFollower:
    """A jerk-limited tracking filter from the arm's state onto a moving target.

    Run state of one join. The follower's own position, velocity and acceleration ``(p, v, a)``
    start at the arm's and follow the target ``r`` (position, velocity ``r1``, acceleration
    ``r2``, jerk ``r3``) sampled each cycle, by a cascade of rate-limited loops with the
    target's derivatives fed forward (as a third-order rate-limited filter does):

    - velocity asked ``v* = r1 + sign(e) min(sqrt(2 b R |e|), c (|e| sqrt(J))^(2/3), k |e|)``,
      ``e = r - p`` (the follower's state carried over the cycle): the approach curve along
      which the follower can still brake with ``b R`` (``b`` = :data:`JOIN_BRAKE`, ``R`` the
      room the bound leaves beside the target's acceleration and, while the target moves, the
      deceleration it may still ask: its largest so far in proportion to its speed against
      its fastest), and along which the jerk bound can still build that braking up (``c`` =
      :data:`JOIN_JERK_CURVE`), linear near it (``k`` = :data:`JOIN_GAIN`), within ``+-V``;
    - acceleration asked ``a* = r2 + 4 k (v* - v_end)`` within ``+-A``, ``v_end`` the
      velocity reached once the acceleration relative to the target's is brought to zero at
      the jerk bound;
    - jerk ``j = r3 + 16 k (a* - a)`` within ``+-J``; ``a``, ``v``, ``p`` integrated over the
      cycle (trapezoidal), ``a`` within ``+-A`` and ``v`` within ``+-V``.

    The bounds: ``V = min(max_velocity + |r1|, joint's speed)``, ``A = min(start_acceleration
    + offset_acceleration + max |r2|, joint's acceleration)``, ``J = min(JOIN_JERK + max |r3|,
    joint's jerk)``, the maxima over the join so far: the follower asks no more than the
    target itself does plus a margin. It tracks the target itself, not an offset on it: when
    the target stops, the follower brakes onto where it stopped (no swing back). Once within
    :data:`JOIN_DONE` of the target it is done and the target is passed on exactly.
    """

    __slots__ = (
        "acc",
        "active",
        "base_acceleration",
        "fresh",
        "limit_acceleration",
        "limit_jerk",
        "limit_velocity",
        "max_acc_seen",
        "max_jerk_seen",
        "max_vel_seen",
        "max_velocity",
        "pos",
        "start_acceleration",
        "t_last",
        "vel",
    )

    def __init__(self, max_velocity: float, start_acceleration: float) -> None:
        self.max_velocity = max_velocity
        self.start_acceleration = start_acceleration
        self.base_acceleration = start_acceleration
        self.limit_velocity = math.inf
        self.limit_acceleration = math.inf
        self.limit_jerk = math.inf
        self.active = False
        self.fresh = False
        self.pos = 0.0
        self.vel = 0.0
        self.acc = 0.0
        self.t_last = 0.0
        self.max_acc_seen = 0.0
        self.max_jerk_seen = 0.0
        self.max_vel_seen = 0.0

    def start(
        self,
        t: float,
        offset: float,
        velocity: float,
        acceleration: float,
        limits: tuple[float, float, float],
        offset_acceleration: float = 0.0,
    ) -> None:
        """Begin at time ``t`` (s) from the arm's state, given as offsets from the target's
        (rad, rad/s, rad/s^2; the state is fixed at the first :meth:`apply`), with the joint's
        ``limits`` (speed rad/s, acceleration rad/s^2, jerk rad/s^3); ``offset_acceleration``
        (rad/s^2) widens the acceleration bound for a start away from the target (what the
        re-anchoring quintic would ask to move the position offset)."""
        self.base_acceleration = self.start_acceleration + offset_acceleration
        self.pos = offset
        self.vel = velocity
        self.acc = acceleration
        self.t_last = t
        self.limit_velocity, self.limit_acceleration, self.limit_jerk = limits
        self.max_acc_seen = 0.0
        self.max_jerk_seen = 0.0
        self.max_vel_seen = 0.0
        self.fresh = True
        self.active = True

    def reseat(self, t: float, offset: float, velocity: float, acceleration: float) -> None:
        """A re-anchor while the join is under way: the follower restarts from the arm's state
        (offsets from the target's, as for :meth:`start`) with the bounds it has."""
        self.pos = offset
        self.vel = velocity
        self.acc = acceleration
        self.t_last = t
        self.fresh = True
        self.active = True

    def apply(self, t: float, ref: Reference) -> None:
        """Replace the target sample ``ref`` (at ``t``, s) by the follower's motion, in place
        (the target passes unchanged once the follower is done)."""
        if not self.active:
            return
        if self.fresh:  # the arm's state, as offsets from the target at the start
            self.fresh = False
            self.pos += ref.pos
            self.vel += ref.vel
            self.acc += ref.acc
            self.t_last = t
        else:
            dt = t - self.t_last
            if dt > 0.0:
                self.t_last = t
                self._advance(dt, ref)
        done_p, done_v, done_a = JOIN_DONE
        if (
            abs(ref.pos - self.pos) < done_p
            and abs(ref.vel - self.vel) < done_v
            and abs(ref.acc - self.acc) < done_a
        ):
            self.active = False
            return
        ref.pos = self.pos
        ref.vel = self.vel
        ref.acc = self.acc

    def _advance(self, dt: float, ref: Reference) -> None:
        """One cycle of ``dt`` s of the cascade towards the target ``ref``; ``ref.jerk`` gets
        the follower's jerk."""
        ra = abs(ref.acc)
        if ra > self.max_acc_seen:
            self.max_acc_seen = ra
        rj = abs(ref.jerk)
        if rj > self.max_jerk_seen:
            self.max_jerk_seen = rj
        vmax = self.max_velocity + abs(ref.vel)
        if vmax > self.limit_velocity:
            vmax = self.limit_velocity
        amax = self.base_acceleration + self.max_acc_seen
        if amax > self.limit_acceleration:
            amax = self.limit_acceleration
        jmax = JOIN_JERK + self.max_jerk_seen
        if jmax > self.limit_jerk:
            jmax = self.limit_jerk
        p = self.pos
        v = self.vel
        a = self.acc
        v_at = v + a * dt  # the state carried to the target's time, before this cycle's jerk
        e = ref.pos - (p + (v + 0.5 * a * dt) * dt)
        d = abs(e)
        # what is left to brake with: the bound less the target's own acceleration, and while
        # the target moves less the deceleration it may still ask (its largest so far, in
        # proportion to its speed against its fastest so far)
        rv = abs(ref.vel)
        if rv > self.max_vel_seen:
            self.max_vel_seen = rv
        reserve = self.max_acc_seen - ra
        if rv < self.max_vel_seen:
            reserve = reserve * rv / self.max_vel_seen
        room = amax - ra - reserve
        if room < 0.0:  # the joint's acceleration limit below the target's own
            room = 0.0
        w = math.sqrt(2.0 * JOIN_BRAKE * room * d)
        lin = JOIN_GAIN * d
        if lin < w:
            w = lin
        # and along which the jerk bound can still build that braking up: a stop with a
        # triangular acceleration covers v^1.5 / sqrt(J), so v within (d sqrt(J))^(2/3)
        cur = JOIN_JERK_CURVE * (d * math.sqrt(jmax)) ** (2.0 / 3.0)
        if cur < w:
            w = cur
        v_ask = _clamp_to(ref.vel + w if e > 0.0 else ref.vel - w, vmax)
        # the velocity reached once the acceleration (relative to the target's) is brought to
        # zero at the jerk bound: what the velocity loop compares with (no jerk-late overshoot)
        rel = a - ref.acc
        v_end = v_at + 0.5 * rel * abs(rel) / jmax
        a_ask = _clamp_to(ref.acc + 4.0 * JOIN_GAIN * (v_ask - v_end), amax)
        jerk = _clamp_to(ref.jerk + 16.0 * JOIN_GAIN * (a_ask - a), jmax)
        a_new = _clamp_to(a + jerk * dt, amax)
        v_new = _clamp_to(v + 0.5 * (a + a_new) * dt, vmax)
        self.pos = p + 0.5 * (v + v_new) * dt
        self.vel = v_new
        self.acc = a_new
        ref.jerk = (a_new - a) / dt


class ReanchorBlend:
    """A decaying position offset added to the desired motion after a resync (module doc).

    Args:
        min_time: shortest blend, s.
        max_velocity: bound on the blend's own velocity, rad/s.
        max_acceleration: bound on the blend's own acceleration, rad/s^2.
        start_acceleration: when commanding starts on a desired motion that already moves
            (a join, ``start(..., join=True)``), the acceleration the :class:`JoinFollower`
            may use beyond the target's own largest, rad/s^2 (its speed beyond the target's
            within ``max_velocity``): the arm at rest is brought onto the motion this gently,
            so the start asks little more torque than the tracking itself (docs/live.md).
    """

    __slots__ = (
        "a0",
        "active",
        "duration",
        "follower",
        "joining",
        "max_acceleration",
        "max_velocity",
        "min_time",
        "p0",
        "start_acceleration",
        "t0",
        "v0",
    )

    def __init__(
        self,
        min_time: float = 0.3,
        max_velocity: float = 0.3,
        max_acceleration: float = 2.0,
        start_acceleration: float = 0.15,
    ) -> None:
        for name, value in (
            ("min_time", min_time),
            ("max_velocity", max_velocity),
            ("max_acceleration", max_acceleration),
            ("start_acceleration", start_acceleration),
        ):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ParameterError(f"ReanchorBlend: '{name}' must be a number > 0, got {value!r}")
        self.min_time = float(min_time)
        self.max_velocity = float(max_velocity)
        self.max_acceleration = float(max_acceleration)
        self.start_acceleration = float(start_acceleration)
        self.active = False
        self.joining = False
        self.p0 = 0.0
        self.v0 = 0.0
        self.a0 = 0.0
        self.t0 = 0.0
        self.duration = self.min_time
        self.follower = JoinFollower(self.max_velocity, self.start_acceleration)

    def start(
        self,
        t: float,
        offset: float,
        velocity: float = 0.0,
        acceleration: float = 0.0,
        join: bool = False,
        limits: tuple[float, float, float] = (math.inf, math.inf, math.inf),
    ) -> None:
        """Begin a blend at time ``t`` (s) of ``offset`` rad (measured minus base desired), and
        of the velocity and acceleration offsets (rad/s, rad/s^2) the desired motion must start
        with so that it starts at the arm's state: the offset ``p(s) = p0 H0(s) + v0 T H1(s) +
        a0 T^2 H2(s)`` (quintic Hermite, zero value, velocity and acceleration at ``s = 1``).
        ``join``: commanding starts on a moving desired motion, or a re-anchor comes while such
        a join is still under way (:attr:`joining`): no offset then, the :class:`JoinFollower`
        starts at the arm's state (the target's plus these offsets) and follows the target,
        within the joint's ``limits`` (speed rad/s, acceleration rad/s^2, jerk rad/s^3)."""
        under_way = self.active and self.joining
        self.active = offset != 0.0 or velocity != 0.0 or acceleration != 0.0
        if join and under_way:  # a re-anchor during the join: from the arm, the same bounds
            self.follower.reseat(t, offset, velocity, acceleration)
            self.follower.active = self.active
            return
        if join:
            self.joining = True
            self.follower.max_velocity = self.max_velocity
            self.follower.start_acceleration = self.start_acceleration
            a = abs(offset)
            T = max(
                self.min_time,
                _PEAK_VEL * a / self.max_velocity,
                math.sqrt(_PEAK_ACC * a / self.max_acceleration),
            )
            # half the rest-to-rest constant acceleration over the quintic's time (4 p / T^2):
            # the follower rides its bound where the quintic only peaks (a far target reached
            # in about 1.3 T, the start no harder than the join of the velocity)
            a_pos = 2.0 * a / (T * T)
            self.follower.start(t, offset, velocity, acceleration, limits, a_pos)
            self.follower.active = self.active
            return
        a = abs(offset)
        self.joining = False
        self.p0 = offset
        self.v0 = velocity
        self.a0 = acceleration
        self.t0 = t
        self.duration = max(
            self.min_time,
            _PEAK_VEL * a / self.max_velocity,
            math.sqrt(_PEAK_ACC * a / self.max_acceleration),
            _PEAK_ACC_PER_VEL * abs(velocity) / self.max_acceleration,
        )

    def apply(self, t: float, ref: Reference) -> None:
        """Add the blend's offset and its derivatives at ``t`` to ``ref`` (in place)."""
        if not self.active:
            return
        if self.joining:
            self.follower.apply(t, ref)
            self.active = self.follower.active
            return
        T = self.duration
        s = (t - self.t0) / T
        if s >= 1.0:
            self.active = False
            return
        if s < 0.0:
            s = 0.0
        s2 = s * s
        p0 = self.p0
        ref.pos += p0 * (1.0 - s2 * s * (10.0 - 15.0 * s + 6.0 * s2))
        ref.vel -= p0 / T * s2 * (30.0 - 60.0 * s + 30.0 * s2)
        ref.acc -= p0 / (T * T) * s * (60.0 - 180.0 * s + 120.0 * s2)
        ref.jerk -= p0 / (T * T * T) * (60.0 - 360.0 * s + 360.0 * s2)
        ref.snap -= p0 / (T * T * T * T) * (-360.0 + 720.0 * s)
        v0 = self.v0
        if v0 != 0.0:
            ref.pos += v0 * T * (s - s2 * s * (6.0 - 8.0 * s + 3.0 * s2))
            ref.vel += v0 * (1.0 - s2 * (18.0 - 32.0 * s + 15.0 * s2))
            ref.acc += v0 / T * s * (-36.0 + 96.0 * s - 60.0 * s2)
            ref.jerk += v0 / (T * T) * (-36.0 + 192.0 * s - 180.0 * s2)
            ref.snap += v0 / (T * T * T) * (192.0 - 360.0 * s)
        a0 = self.a0
        if a0 != 0.0:
            ref.pos += a0 * T * T * 0.5 * s2 * (1.0 - 3.0 * s + 3.0 * s2 - s2 * s)
            ref.vel += a0 * T * s * (1.0 - 4.5 * s + 6.0 * s2 - 2.5 * s2 * s)
            ref.acc += a0 * (1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s2 * s)
            ref.jerk += a0 / T * (-9.0 + 36.0 * s - 30.0 * s2)
            ref.snap += a0 / (T * T) * (36.0 - 60.0 * s)


class AnchoredTrajectory:
    """A trajectory played relative to the arm's link position when commanding starts.

    :meth:`anchor` at the first COMMANDING_ACTIVE cycle fixes the start time and the offset;
    :meth:`sample` then gives ``theta_anchor + q(t - t_start) - q(0)``. ``done`` is True once
    the trajectory's ``duration`` has passed (it holds its end value from then on).
    """

    relative = True

    def __init__(self, trajectory: Trajectory) -> None:
        if not hasattr(trajectory, "sample"):
            raise ParameterError("AnchoredTrajectory: needs an object with sample(t, ref)")
        self.trajectory = trajectory
        self.duration = float(getattr(trajectory, "duration", 0.0))
        self.t_start: float | None = None
        self.offset = 0.0
        self.status = "not started"
        ref = Reference()
        trajectory.sample(0.0, ref)
        self._q0 = ref.pos

    @property
    def started(self) -> bool:
        return self.t_start is not None

    def anchor(self, t: float, theta_l: float) -> None:
        """Start the trajectory at robot time ``t`` (s) from link position ``theta_l`` (rad)."""
        self.t_start = t
        self.offset = theta_l - self._q0
        self.status = "ok"

    def sample(self, t: float, ref: Reference) -> Reference:
        """The desired link motion at robot time ``t`` (s), in place."""
        t0 = self.t_start if self.t_start is not None else t
        u = t - t0
        self.trajectory.sample(u, ref)
        ref.pos += self.offset
        self.status = "done" if u >= self.duration else "ok"
        return ref

    def describe(self) -> dict[str, object]:
        inner = self.trajectory.describe() if hasattr(self.trajectory, "describe") else {}
        return {"kind": "anchored", "trajectory": inner, "offset": self.offset}


class LiveTarget:
    """The latest conditioned A1 target, read at the local clock (never waits).

    ``clock`` is the conditioner's clock (``time.monotonic`` for a :class:`TargetPump`); the
    robot time passed to :meth:`sample` is ignored, the target lives in local time. Until the
    conditioner has published anything (a ``LatestTarget(nan)``), the target is the link
    position at the anchor, at rest.
    """

    relative = False

    def __init__(self, latest: LatestTarget, clock) -> None:
        self.latest = latest
        self.clock = clock
        self.t_start: float | None = None
        self.theta_anchor = 0.0
        self.duration = math.inf
        self.status = latest.status

    @property
    def started(self) -> bool:
        return self.t_start is not None

    def anchor(self, t: float, theta_l: float) -> None:
        """Mark the start of commanding (robot time ``t``); the target stays absolute."""
        self.t_start = t
        self.theta_anchor = theta_l

    def sample(self, t: float, ref: Reference) -> Reference:
        """The target at the local clock's now, in place; its status in :attr:`status`."""
        latest = self.latest
        latest.sample(self.clock(), ref)
        self.status = latest.status
        if ref.pos != ref.pos and latest.segment[0] == -math.inf:
            ref.set(self.theta_anchor)
        return ref

    def describe(self) -> dict[str, object]:
        return {"kind": "live-target"}
