"""Target conditioning outside the 1 kHz loop.

Pipeline, per hand sample (``TargetConditioner.add_sample``):

1. **Reject** NaN/inf positions or times (``"nan rejected"``), samples the tracker itself flags
   as not tracked (``"tracking lost"``), capture (or send) times ahead of the local clock by more
   than ``max_clock_lead`` once the clock offset is known (``"capture time in the future"``:
   such a sample is counted and never adopted, so one forged far-future time cannot make every
   later sample look out of order; ``reacquire_samples`` timing rejections in a row with
   increasing stamps re-sync to a sender clock that really stepped), repeated or out-of-order
   capture times, and hands that
   have no joint target (on the A1 axis). The A1 angle is unwrapped to the last target
   *clamped to the joint range*, and an azimuth reachable inside the range is taken there
   whichever way round the hand came, so a hand that went behind the robot and comes back is
   followed again; an angle more than pi from the last one restarts the filter (the limiting
   follower slews the arm there).
2. **Latency**: the capture time is mapped to the local clock and the latency measured from
   the stream's timestamps (:mod:`lbrtrack.targets.latency`).
3. **Jump rejection**: a hand that moved faster than ``max_hand_speed`` (plus a noise margin)
   since the last accepted sample is rejected (``"jump rejected"``). If ``reacquire_samples``
   rejected samples in a row agree with each other, the new place is accepted
   (``"reacquired after jump"``) and the limits below slew the arm there.
4. **Estimation**: a Kalman filter on a constant-jerk model of the joint target (state
   ``theta, omega, alpha, jerk``, white snap noise) on the capture-time axis (sender clock),
   with irregular sample intervals; the snap noise density is ``q = r (2 pi f)^8`` with
   ``f = filter_bandwidth_hz``. Measured through prediction (12 ms latency), the target's gain
   to the hand is 1.00 (+-1 %, phase < 1 deg) at 1 Hz, 1.01 at 2 Hz, then peaks at 2.6 near
   4 Hz and is 1.3 at 10 Hz: a polynomial predictor cannot both lead at 1-2 Hz and cut 8-12 Hz,
   so physiological tremor is *not* removed (0.3 mm of tremor leaves ~0.4 mm at the tip).

Per tick (``TargetConditioner.tick``, every ``tick_period``):

5. **Prediction**: the estimate is extrapolated from its (local) capture time to now, which
   compensates the measured latency and the age of the last sample. While tracking, the
   published target *is* this prediction: a cubic in time between tracker frames (so the
   feedforward's velocity, acceleration and jerk are exact derivatives of the angle), which
   the filter's correction steps slightly at each new frame.
6. **Limits**: when the prediction breaks a limit (``max_velocity``, ``max_acceleration``,
   ``max_jerk``, or the joint range, to which the angle is clamped), after a reacquired jump,
   after the watchdog, and at start-up (from ``theta0``), the target is produced instead by a
   triple-integrator follower with a jerk input that starts from the current target (so angle,
   velocity and acceleration stay continuous) and steers onto the prediction within the limits:
   ``v_ref = clamp(omega_d + (p/3) e, +-max_velocity)``,
   ``a_ref = clamp(alpha_d + p (v_ref - omega), +-max_acceleration)``,
   ``jerk = clamp(jerk_d + 3p (a_ref - alpha), +-max_jerk)`` (a triple pole at
   ``p = 2 pi follower_bandwidth_hz`` when unsaturated). Once it has converged
   (``reacquired_tolerance``) the prediction takes over again.
7. **Watchdog**: with no accepted sample for ``stale_after`` s the target is frozen: the
   follower's velocity reference becomes zero, so velocity and acceleration ramp to zero within
   the acceleration and jerk limits and the angle holds where it stops. The status says why
   (``"stale: no sample for 0.25 s"``, ``"stale: nan rejected"``,
   ``"stale: unknown NatNet version 9.0"``).

The target (angle, velocity, acceleration, jerk) is published as one tuple to a
:class:`~lbrtrack.targets.handoff.LatestTarget`, from which the loop reads without waiting.
Everything here takes the time as an argument, so the same code runs in real time
(:class:`TargetPump`) and in lockstep with a simulator.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.fri.rt import RealtimeOptions, RealtimeReport, realtime
from lbrtrack.targets.handoff import LatestTarget
from lbrtrack.targets.latency import LatencyEstimator
from lbrtrack.targets.mapping import A1PointingMapping, JointTargetMapping, UnmappableTargetError
from lbrtrack.targets.sample import TargetSample, TargetSource

__all__ = [
    "ACCELERATION_LIMITED",
    "AT_LIMIT",
    "FUTURE_CAPTURE",
    "JUMP_REJECTED",
    "NAN_REJECTED",
    "OK",
    "OUT_OF_ORDER",
    "REACQUIRED",
    "REACQUIRING",
    "TRACKING_LOST",
    "VELOCITY_LIMITED",
    "ConditionerCounters",
    "ConditioningConfig",
    "JerkKalman",
    "TargetConditioner",
    "TargetPump",
]


OK = "ok"
NAN_REJECTED = "nan rejected"
JUMP_REJECTED = "jump rejected"
TRACKING_LOST = "tracking lost"
OUT_OF_ORDER = "out-of-order sample"
FUTURE_CAPTURE = "capture time in the future"
REACQUIRED = "reacquired after jump"
REACQUIRING = "reacquiring"
AT_LIMIT = "at joint limit"
VELOCITY_LIMITED = "velocity limited"
ACCELERATION_LIMITED = "acceleration limited"


_POSITIVE_FIELDS = (
    "tick_period",
    "stale_after",
    "measurement_noise",
    "filter_bandwidth_hz",
    "max_prediction",
    "max_hand_speed",
    "max_velocity",
    "max_acceleration",
    "max_jerk",
    "follower_bandwidth_hz",
    "latency_window",
    "reacquired_tolerance",
    "max_clock_lead",
)


@dataclass(frozen=True, slots=True)
class ConditioningConfig:
    """Settings of :class:`TargetConditioner` (SI units).

    Attributes:
        tick_period: follower/publication period, s.
        stale_after: watchdog timeout since the last accepted sample, s.
        measurement_noise: standard deviation of a mapped joint target sample, rad.
        filter_bandwidth_hz: Kalman filter bandwidth parameter, Hz (2 Hz: voluntary reaching
            passes without lag after prediction; see the module doc for the response above).
        predict: compensate latency by prediction (False: use the last estimate as is).
        max_prediction: longest extrapolation of the estimate, s.
        max_hand_speed: faster apparent hand motion is a jump, m/s.
        jump_margin: noise allowance of the jump test, m.
        reacquire_samples: consistent rejected samples in a row that re-seed the target.
        max_velocity, max_acceleration, max_jerk: limits of the conditioned target
            (rad/s, rad/s^2, rad/s^3; the iiwa's A1 is rated 85 deg/s = 1.48 rad/s).
        theta_min, theta_max: joint position limits, rad (A1 is +-170 deg).
        follower_bandwidth_hz: bandwidth of the limiting follower, Hz.
        latency_window: window of the latency floor, s.
        transit_floor: assumed fastest delivery, s (see :mod:`lbrtrack.targets.latency`).
        reacquired_tolerance: follower error (rad; 10x in rad/s, 200x in rad/s^2) below which
            the prediction takes over from the follower.
        max_clock_lead: how far (s) a sample's capture or send time, mapped to the local clock
            with the current offset, may lie ahead of its receive time before it is rejected
            as ``"capture time in the future"`` (clock drift and jitter allowance).
        tremor_hz, tremor_damping, tremor_rms: a tremor resonator beside the constant-jerk
            model (:class:`JerkKalman`; Hz, damping ratio, rad RMS): tremor is estimated and
            left out of the target (None: no tremor states, the tremor partly passes).
    """

    tick_period: float = 0.004
    stale_after: float = 0.1
    measurement_noise: float = 5e-4
    filter_bandwidth_hz: float = 2.0
    predict: bool = True
    max_prediction: float = 0.1
    max_hand_speed: float = 5.0
    jump_margin: float = 0.03
    reacquire_samples: int = 5
    max_velocity: float = 1.48
    max_acceleration: float = 10.0
    max_jerk: float = 100.0
    theta_min: float = -math.radians(170.0)
    theta_max: float = math.radians(170.0)
    follower_bandwidth_hz: float = 3.0
    latency_window: float = 10.0
    transit_floor: float = 0.0
    reacquired_tolerance: float = 0.001
    max_clock_lead: float = 0.05
    tremor_hz: float | None = None
    tremor_damping: float = 0.2
    tremor_rms: float = 5e-4

    def __post_init__(self) -> None:
        for name in _POSITIVE_FIELDS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"ConditioningConfig.{name} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(
                    f"ConditioningConfig.{name} must be finite and > 0, got {value}"
                )
        for name in ("jump_margin", "transit_floor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"ConditioningConfig.{name} must be >= 0, got {value}")
        if self.tremor_hz is not None:
            for name in ("tremor_hz", "tremor_rms"):
                value = getattr(self, name)
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise ParameterError(
                        f"ConditioningConfig.{name} must be a number, got {value!r}"
                    )
                if not (math.isfinite(value) and value > 0.0):
                    raise ParameterError(
                        f"ConditioningConfig.{name} must be finite and > 0, got {value}"
                    )
            if not 0.0 < self.tremor_damping < 1.0:
                raise ParameterError(
                    f"ConditioningConfig.tremor_damping must be in (0, 1), got"
                    f" {self.tremor_damping!r}"
                )
        if not isinstance(self.reacquire_samples, int) or self.reacquire_samples < 1:
            raise ParameterError("ConditioningConfig.reacquire_samples must be an integer >= 1")
        if not self.theta_min < self.theta_max:
            raise ParameterError("ConditioningConfig: theta_min must be < theta_max")
        if self.stale_after <= self.tick_period:
            raise ParameterError("ConditioningConfig: stale_after must exceed tick_period")


class JerkKalman:
    """Kalman filter on ``x = (theta, omega, alpha, jerk)`` with white snap noise, optionally
    beside a tremor resonator.

    Args:
        sigma: measurement standard deviation, rad.
        bandwidth_hz: filter corner, Hz; the snap noise density is ``sigma^2 (2 pi f)^8``.
        tremor_hz: centre of the tremor band, Hz (None: no tremor states). The measurement is
            then the voluntary angle plus a tremor ``p`` (rad), a second-order resonator
            ``p'' + 2 zeta w0 p' + w0^2 p = w`` driven by white noise so that its stationary
            RMS is ``tremor_rms``; the state is ``(theta, omega, alpha, jerk, p, p')`` and
            :meth:`predict` extrapolates the voluntary part alone, so tremor is estimated
            and left out of the target instead of being chased by the constant-jerk model.
        tremor_damping: ``zeta`` of the resonator (0.2: half-power band ``2 zeta f0`` = 4 Hz,
            8-12 Hz around 10 Hz, the physiological tremor band).
        tremor_rms: stationary RMS of the tremor, rad.
    """

    def __init__(
        self,
        sigma: float,
        bandwidth_hz: float,
        tremor_hz: float | None = None,
        tremor_damping: float = 0.2,
        tremor_rms: float = 5e-4,
    ):
        self.r = sigma * sigma
        self.q = self.r * (2.0 * math.pi * bandwidth_hz) ** 8
        self.n = 4 if tremor_hz is None else 6
        self.x = np.zeros(self.n)
        self.P = np.eye(self.n)
        self.t = math.nan
        self.initialised = False
        self._fact = (1.0, 1.0, 2.0, 6.0)
        self.tremor_hz = tremor_hz
        if tremor_hz is not None:
            w0 = 2.0 * math.pi * tremor_hz
            self._w0, self._zeta = w0, tremor_damping
            self._wd = w0 * math.sqrt(1.0 - tremor_damping * tremor_damping)
            # stationary covariance of (p, p'): uncorrelated, p' with w0 times p's spread
            self._sigma_tremor = np.diag([tremor_rms**2, (w0 * tremor_rms) ** 2])

    def reset(self, t: float, theta: float) -> None:
        """Start at ``theta`` with zero derivatives of wide uncertainty (tremor: stationary)."""
        self.x = np.zeros(self.n)
        self.x[0] = theta
        self.P = np.zeros((self.n, self.n))
        self.P[:4, :4] = np.diag([self.r, 1.0, 100.0, 1.0e4])
        if self.n == 6:
            self.P[4:, 4:] = self._sigma_tremor
        self.t = t
        self.initialised = True

    def _transition(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        F = np.eye(n)
        for i in range(4):
            for j in range(i + 1, 4):
                F[i, j] = dt ** (j - i) / self._fact[j - i]
        Q = np.zeros((n, n))
        f = self._fact
        for i in range(4):
            for j in range(4):
                p = 7 - i - j
                Q[i, j] = self.q * dt**p / (p * f[3 - i] * f[3 - j])
        if n == 6:
            # the damped resonator's exact transition, and its noise from the stationary
            # covariance S: Q = S - Phi S Phi^T (exact for a stable linear system)
            w0, z, wd = self._w0, self._zeta, self._wd
            decay = math.exp(-z * w0 * dt)
            c, sn = math.cos(wd * dt), math.sin(wd * dt)
            phi = decay * np.array(
                [[c + z * w0 / wd * sn, sn / wd], [-w0 * w0 / wd * sn, c - z * w0 / wd * sn]]
            )
            F[4:, 4:] = phi
            S = self._sigma_tremor
            Q[4:, 4:] = S - phi @ S @ phi.T
        return F, Q

    def update(self, t: float, theta: float) -> None:
        """Fold in a measurement ``theta`` (rad) taken at local time ``t`` (s)."""
        dt = t - self.t
        F, Q = self._transition(dt)
        x = F @ self.x
        P = F @ self.P @ F.T + Q
        if self.n == 4:
            s = P[0, 0] + self.r
            k = P[:, 0] / s
            x = x + k * (theta - x[0])
            P = P - np.outer(k, P[0, :])
        else:  # the measurement is the voluntary angle plus the tremor
            ph = P[:, 0] + P[:, 4]
            k = ph / (ph[0] + ph[4] + self.r)
            x = x + k * (theta - x[0] - x[4])
            P = P - np.outer(k, ph)
        self.x = x
        self.P = 0.5 * (P + P.T)
        self.t = t

    def predict(self, t: float) -> tuple[float, float, float, float]:
        """The (voluntary) estimate extrapolated to local time ``t`` (no state change)."""
        tau = t - self.t
        th, om, al, je = (float(v) for v in self.x[:4])
        return (
            th + tau * (om + tau * (0.5 * al + tau * je / 6.0)),
            om + tau * (al + 0.5 * tau * je),
            al + tau * je,
            je,
        )


@dataclass(slots=True)
class ConditionerCounters:
    """How many samples met each fate (mutable run state)."""

    received: int = 0
    accepted: int = 0
    nan: int = 0
    jump: int = 0
    tracking_lost: int = 0
    out_of_order: int = 0
    future: int = 0
    clock_resyncs: int = 0
    unmappable: int = 0
    reacquired: int = 0
    stale_events: int = 0


@dataclass(slots=True)
class _Follower:
    t: float = math.nan
    theta: float = math.nan
    omega: float = 0.0
    alpha: float = 0.0
    jerk: float = 0.0

    def advance(self, t: float) -> None:
        tau = t - self.t
        j = self.jerk
        self.theta += tau * (self.omega + tau * (0.5 * self.alpha + tau * j / 6.0))
        self.omega += tau * (self.alpha + 0.5 * tau * j)
        self.alpha += tau * j
        self.t = t


@dataclass(slots=True)
class _Rejected:
    position: tuple[float, float, float]
    t: float
    count: int = 1


class TargetConditioner:
    """Hand samples in, a limited, latency-compensated joint target out (see module doc).

    Args:
        mapping: hand position -> joint targets (default: the paper's A1 pointing map).
        config: settings.
        joint: which of the mapping's outputs this conditioner follows (0 for A1).
        output: the hand-off the loop reads; a new one if None.
        theta0: the joint angle to hold before the first sample (rad), e.g. the measured one.
    """

    def __init__(
        self,
        mapping: JointTargetMapping | None = None,
        config: ConditioningConfig | None = None,
        joint: int = 0,
        output: LatestTarget | None = None,
        theta0: float = 0.0,
    ):
        self.mapping: JointTargetMapping = mapping if mapping is not None else A1PointingMapping()
        self.config = config if config is not None else ConditioningConfig()
        self.joint = joint
        self.output = output if output is not None else LatestTarget(theta0)
        cfg = self.config
        self.latency = LatencyEstimator(cfg.latency_window, cfg.transit_floor)
        self.kalman = JerkKalman(
            cfg.measurement_noise,
            cfg.filter_bandwidth_hz,
            cfg.tremor_hz,
            cfg.tremor_damping,
            cfg.tremor_rms,
        )
        self.counters = ConditionerCounters()
        p = 2.0 * math.pi * cfg.follower_bandwidth_hz
        self._kj = 3.0 * p
        self._kv = p
        self._kp = p / 3.0
        self._follower = _Follower(theta=float(theta0))
        self._last_position: tuple[float, float, float] | None = None
        self._last_t_sender = -math.inf
        self._last_t_capture = -math.inf
        self._timing_run: tuple[float, int] | None = None
        self._last_accept_receive = -math.inf
        self._last_theta: float | None = None
        self._rejected: _Rejected | None = None
        self._last_reject_reason = ""
        self._last_reject_receive = -math.inf
        self._stale = True
        self._tracking = False
        self._just_reacquired = False
        self.status = "no target yet"
        self.last_latency = math.nan

    # -- per sample ------------------------------------------------------------------------
    def add_sample(self, sample: TargetSample) -> str:
        """Fold in one sample; return ``"ok"`` or the reason it was rejected."""
        c = self.counters
        c.received += 1
        if not sample.finite:
            c.nan += 1
            return self._reject(NAN_REJECTED, sample.t_receive)
        if not sample.valid:
            c.tracking_lost += 1
            return self._reject(TRACKING_LOST, sample.t_receive)
        timing = self._timing_fault(sample)
        if timing is not None and not self._clock_resync(sample):
            if timing == FUTURE_CAPTURE:
                c.future += 1
            else:
                c.out_of_order += 1
            return self._reject(timing, sample.t_receive)
        self._timing_run = None
        try:
            reference = self._unwrap_reference()
            theta = self.mapping.joint_targets(sample.position, reference)[self.joint]
            theta = self._reachable_turn(theta)
        except UnmappableTargetError as exc:
            c.unmappable += 1
            return self._reject(str(exc), sample.t_receive)
        if self._last_theta is not None and abs(theta - self._last_theta) > math.pi:
            # the hand came back round: restart the filter, the follower slews the target
            self.kalman.initialised = False
            self._tracking = False
        _, latency = self.latency.update(sample)
        self._last_t_capture = t_cap = sample.t_capture
        position = sample.position
        gap = t_cap - self._last_t_sender
        if self._last_position is not None and not self._consistent(
            self._last_position, position, gap
        ):
            if self._rejected is not None and self._consistent(
                self._rejected.position, position, t_cap - self._rejected.t
            ):
                self._rejected = _Rejected(position, t_cap, self._rejected.count + 1)
            else:
                self._rejected = _Rejected(position, t_cap)
            if self._rejected.count < self.config.reacquire_samples:
                c.jump += 1
                return self._reject(JUMP_REJECTED, sample.t_receive)
            c.reacquired += 1
            self._just_reacquired = True
            self.kalman.initialised = False
        self._rejected = None
        if not self.kalman.initialised or gap > self.config.stale_after:
            self.kalman.reset(t_cap, theta)
        else:
            self.kalman.update(t_cap, theta)
        self._last_position = position
        self._last_t_sender = t_cap
        self._last_theta = theta
        self._last_accept_receive = sample.t_receive
        self.last_latency = latency
        c.accepted += 1
        return OK

    def _timing_fault(self, sample: TargetSample) -> str | None:
        """``FUTURE_CAPTURE``, ``OUT_OF_ORDER`` or None (the sample's times are plausible)."""
        if self._from_the_future(sample):
            return FUTURE_CAPTURE
        if sample.t_capture <= self._last_t_capture:
            return OUT_OF_ORDER
        return None

    def _clock_resync(self, sample: TargetSample) -> bool:
        """Count a run of timing rejections; True when it is long enough to adopt the clock.

        ``reacquire_samples`` rejected samples in a row whose own capture times increase are a
        sender clock that really stepped (a restart, or a forged very first stamp that set the
        offset): the latency estimate and the last capture time are then dropped and this
        sample is taken, instead of rejecting every later one.
        """
        run = self._timing_run
        if run is not None and sample.t_capture > run[0]:
            run = (sample.t_capture, run[1] + 1)
        else:
            run = (sample.t_capture, 1)
        self._timing_run = run
        if run[1] < self.config.reacquire_samples:
            return False
        cfg = self.config
        self.latency = LatencyEstimator(cfg.latency_window, cfg.transit_floor)
        self._last_t_capture = -math.inf
        self._last_t_sender = -math.inf
        self.kalman.initialised = False
        self._tracking = False
        self._timing_run = None
        self.counters.clock_resyncs += 1
        return True

    def _from_the_future(self, sample: TargetSample) -> bool:
        """True when the sample's capture/send time maps ahead of its receive time.

        Judged with the clock offset of the samples accepted so far (the first sample sets
        it, so it cannot be judged); the lead allowed is ``max_clock_lead`` s.
        """
        offset = self.latency.offset
        if math.isnan(offset):
            return False
        t_ref = sample.t_capture if sample.t_send is None else max(sample.t_capture, sample.t_send)
        return t_ref + offset > sample.t_receive + self.config.max_clock_lead

    def _unwrap_reference(self) -> tuple[float, ...] | None:
        """The last target clamped to the joint range (rad), the reference of the unwrapping.

        Unwrapping to the raw last angle would let a hand that circled behind the robot wind
        the reference past the range for good (A1 pinned at its limit when the hand returns).
        """
        if self._last_theta is None:
            return None
        cfg = self.config
        return (min(max(self._last_theta, cfg.theta_min), cfg.theta_max),)

    def _reachable_turn(self, theta: float) -> float:
        """``theta`` (rad), or the turn ``theta + 2 pi k`` nearest to it inside the joint range.

        An azimuth reachable inside ``[theta_min, theta_max]`` is followed there whatever way
        round the hand came; only a hand in the range's dead zone keeps the unwrapped angle
        (which the limits clamp to the nearer end).
        """
        cfg = self.config
        if cfg.theta_min <= theta <= cfg.theta_max:
            return theta
        turn = 2.0 * math.pi
        candidates = [
            theta + turn * k
            for k in range(
                math.ceil((cfg.theta_min - theta) / turn),
                math.floor((cfg.theta_max - theta) / turn) + 1,
            )
        ]
        return min(candidates, key=lambda c: abs(c - theta)) if candidates else theta

    def _consistent(
        self, p0: tuple[float, float, float], p1: tuple[float, float, float], dt: float
    ) -> bool:
        d = math.dist(p0, p1)
        return d <= self.config.max_hand_speed * max(dt, 0.0) + self.config.jump_margin

    def _reject(self, reason: str, t_receive: float) -> str:
        self._last_reject_reason = reason
        if math.isfinite(t_receive):
            self._last_reject_receive = t_receive
        return reason

    # -- per tick --------------------------------------------------------------------------
    def tick(
        self, now: float, source_status: str = OK
    ) -> tuple[float, float, float, float, float, str]:
        """Advance to local time ``now`` (s), publish the segment and return it."""
        cfg = self.config
        f = self._follower
        if math.isnan(f.t):
            f.t = now
        f.advance(now)
        age = now - self._last_accept_receive
        if not self.kalman.initialised or age > cfg.stale_after:
            if not self._stale:
                self.counters.stale_events += 1
            self._stale = True
            self._tracking = False
            self._steer(None)
            status = self._stale_reason(age, source_status)
        else:
            if self._stale or self._just_reacquired:
                self._tracking = False
            self._stale = False
            desired, status = self._limit(self._desired(now))
            if self._tracking and status == OK:
                f.theta, f.omega, f.alpha, f.jerk = desired
            else:
                self._tracking = False
                self._steer(desired)
                if status == OK:
                    if self._converged(desired):
                        self._tracking = True
                        f.theta, f.omega, f.alpha, f.jerk = desired
                    else:
                        status = REACQUIRED if self._just_reacquired else REACQUIRING
            self._just_reacquired = False
            if status == OK and self._last_reject_receive > self._last_accept_receive:
                status = self._last_reject_reason
        self.status = status
        segment = (now, f.theta, f.omega, f.alpha, f.jerk, status)
        self.output.publish(segment)
        return segment

    def _limit(
        self, desired: tuple[float, float, float, float]
    ) -> tuple[tuple[float, float, float, float], str]:
        """Clamp the desired angle to the joint limits; name the limit the target breaks."""
        cfg = self.config
        th, om, al, je = desired
        # where braking from here would end: velocity after the acceleration is ramped out at
        # max_jerk; angle after braking at half the acceleration and jerk limits (the margin
        # lets the follower, which may brake at the full limits, stop inside the range)
        v_peak = om + al * abs(al) / (2.0 * cfg.max_jerk) if al * om > 0.0 else om
        if om > 0.0:
            th_stop = th + self._stop_distance(om, al, 0.5)
        else:
            th_stop = th - self._stop_distance(-om, -al, 0.5)
        if th_stop > cfg.theta_max or th_stop < cfg.theta_min:
            return (min(max(th, cfg.theta_min), cfg.theta_max), 0.0, 0.0, 0.0), AT_LIMIT
        if abs(v_peak) > cfg.max_velocity:
            return desired, VELOCITY_LIMITED
        if abs(al) > cfg.max_acceleration:
            return desired, ACCELERATION_LIMITED
        if abs(je) > cfg.max_jerk:
            # the jerk estimate is the filter's noisiest state (tremor alone makes ~100 rad/s^3):
            # clamped, it moves a tick's segment by (|jerk| - max_jerk) tick^3 / 6 (1 urad per
            # 100 rad/s^3 at 4 ms), where handing the target to the follower chased that noise
            # (the target swung 0.1 rad with the hand at rest, synthetic hand seed 2)
            return (th, om, al, math.copysign(cfg.max_jerk, je)), OK
        return desired, OK

    def _converged(self, desired: tuple[float, float, float, float]) -> bool:
        f = self._follower
        tol = self.config.reacquired_tolerance
        return (
            abs(desired[0] - f.theta) < tol
            and abs(desired[1] - f.omega) < 10.0 * tol
            and abs(desired[2] - f.alpha) < 200.0 * tol
        )

    def _stale_reason(self, age: float, source_status: str) -> str:
        if source_status and source_status != OK:
            return f"stale: {source_status}"
        if self._last_reject_receive > self._last_accept_receive:
            return f"stale: {self._last_reject_reason}"
        if not self.kalman.initialised:
            return "stale: no sample yet"
        return f"stale: no sample for {age:.2f} s"

    def _desired(self, now: float) -> tuple[float, float, float, float]:
        cfg = self.config
        k = self.kalman
        if cfg.predict:
            # now on the sender's clock: the filter's time axis is the capture times themselves,
            # so a changing clock offset moves only the prediction horizon, never the filter
            t_eval = min(now - self.latency.offset, k.t + cfg.max_prediction)
            return k.predict(t_eval)
        th, om, al, je = (float(v) for v in k.x)
        return th, om, al, je

    def _steer(self, desired: tuple[float, float, float, float] | None) -> None:
        """Choose the follower's jerk for the next tick (``None``: brake to a stop and hold).

        Cascade with a triple pole ``p`` (``follower_bandwidth_hz``):
        ``v_ref = clamp(omega_d + p/3 e)``, ``a_ref = clamp(alpha_d + p (v_ref - omega))``,
        ``jerk = clamp(jerk_d + 3p (a_ref - alpha))``.
        """
        cfg = self.config
        f = self._follower
        dt = cfg.tick_period
        if desired is None:
            v_ref = a_ff = j_ff = 0.0
        else:
            th_d, om_d, a_ff, j_ff = desired
            v_ref = om_d + self._kp * (th_d - f.theta)
            v_max = cfg.max_velocity
            # brake in time for the joint range (stopping distance v^2 / (2 a), a = a_max / 2)
            a_brake = 0.5 * cfg.max_acceleration
            v_max_up = math.sqrt(2.0 * a_brake * max(cfg.theta_max - f.theta, 0.0))
            v_max_down = math.sqrt(2.0 * a_brake * max(f.theta - cfg.theta_min, 0.0))
            if v_ref > min(v_max, v_max_up) or v_ref < -min(v_max, v_max_down):
                v_ref = min(max(v_ref, -min(v_max, v_max_down)), min(v_max, v_max_up))
                a_ff = j_ff = 0.0
        a_max = cfg.max_acceleration
        j_max = cfg.max_jerk
        a_ref = min(max(a_ff + self._kv * (v_ref - f.omega), -a_max), a_max)
        # backstop: brake at full deceleration once the stop would reach the joint range's end
        # (looking one tick ahead, since the decision holds for a tick)
        ahead = f.omega * dt + 0.5 * f.alpha * dt * dt
        if f.omega > 0.0 and self._stop_distance(f.omega, f.alpha) + ahead >= (
            cfg.theta_max - f.theta
        ):
            a_ref, j_ff = -a_max, 0.0
        elif f.omega < 0.0 and self._stop_distance(-f.omega, -f.alpha) - ahead >= (
            f.theta - cfg.theta_min
        ):
            a_ref, j_ff = a_max, 0.0
        j = j_ff + self._kj * (a_ref - f.alpha)
        hi = min(j_max, (a_max - f.alpha) / dt, self._velocity_guard(f.omega, f.alpha))
        lo = max(-j_max, (-a_max - f.alpha) / dt, -self._velocity_guard(-f.omega, -f.alpha))
        f.jerk = min(max(j, lo), hi) if lo <= hi else (lo if j < lo else hi)
        if desired is None and abs(f.omega) < 2e-3 and abs(f.alpha) < 2e-2:
            # stopped (to 0.1 deg/s): hold exactly
            f.omega = f.alpha = f.jerk = 0.0

    def _stop_distance(self, omega: float, alpha: float, share: float = 1.0) -> float:
        """Travel (rad) until stopped from ``omega > 0`` braking at ``share`` of the limits."""
        a, J = share * self.config.max_acceleration, share * self.config.max_jerk
        t1 = max(alpha + a, 0.0) / J
        omega1 = omega + alpha * t1 - 0.5 * J * t1 * t1
        d1 = omega * t1 + 0.5 * alpha * t1 * t1 - J * t1**3 / 6.0
        if omega1 <= 0.0:
            return max(d1, 0.0)
        return d1 + omega1 * omega1 / (2.0 * a)

    def _velocity_guard(self, omega: float, alpha: float) -> float:
        """Largest jerk this tick after which braking at ``max_jerk`` keeps omega <= v_max.

        With ``u`` the acceleration at the tick's end, the velocity peaks at
        ``omega + (alpha + u) dt / 2 + u^2 / (2 J)``; solving ``peak = v_max`` for ``u``.
        """
        cfg = self.config
        dt, J, V = cfg.tick_period, cfg.max_jerk, cfg.max_velocity
        room = V - omega - 0.5 * alpha * dt
        disc = 0.25 * dt * dt + 2.0 * room / J
        u = J * (-0.5 * dt + math.sqrt(disc)) if disc > 0.0 else -J * dt
        if u < 0.0:
            # the peak formula holds for u >= 0; below it, keep omega + (alpha + u) dt/2 <= V
            u = min(0.0, 2.0 * room / dt)
        return (u - alpha) / dt

    # -- reporting -------------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        """Status, latency (s), follower state and sample counters for the status line/log."""
        lat = self.latency.stats()
        f = self._follower
        return {
            "status": self.status,
            "latency": lat.as_dict(),
            "theta": f.theta,
            "omega": f.omega,
            "alpha": f.alpha,
            "counters": {k: getattr(self.counters, k) for k in ConditionerCounters.__slots__},
        }


@dataclass
class TargetPump:
    """Runs a source and a conditioner in a background thread at the tick period.

    The thread reads samples (waiting no longer than the next tick), feeds the conditioner and
    publishes each tick to ``conditioner.output``; the 1 kHz loop only calls
    ``conditioner.output.read(t)``. ``clock`` must be the loop's clock (``time.monotonic``).
    ``realtime``: scheduling for the thread (:func:`lbrtrack.fri.rt.realtime`, e.g. SCHED_FIFO);
    what took effect, or why not (the thread runs on either way), is in ``realtime_report``.
    """

    source: TargetSource
    conditioner: TargetConditioner
    clock: Callable[[], float] = time.monotonic
    on_sample: Callable[[TargetSample, str], None] | None = None
    realtime: RealtimeOptions | None = None
    _thread: threading.Thread | None = field(default=None, init=False, repr=False)
    _stop: threading.Event = field(default_factory=threading.Event, init=False, repr=False)
    error: BaseException | None = field(default=None, init=False)
    realtime_report: RealtimeReport | None = field(default=None, init=False)
    _thread_name: ClassVar[str] = "lbrtrack-target"

    def start(self) -> TargetPump:
        """Start the thread (idempotent)."""
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name=self._thread_name, daemon=True)
            self._thread.start()
        return self

    def _run(self) -> None:
        if self.realtime is None:
            self._pump()
            return
        with realtime(self.realtime) as report:
            self.realtime_report = report
            self._pump()

    def _pump(self) -> None:
        cond = self.conditioner
        period = cond.config.tick_period
        next_tick = self.clock()
        try:
            while not self._stop.is_set():
                now = self.clock()
                if now >= next_tick:
                    cond.tick(now, self.source.status)
                    next_tick += period
                    if next_tick < now:
                        next_tick = now + period
                    continue
                sample = self.source.read(next_tick - now)
                if sample is not None:
                    result = cond.add_sample(sample)
                    if self.on_sample is not None:
                        self.on_sample(sample, result)
        except Exception as exc:
            self.error = exc
            self._fail(self.clock(), f"stale: target thread failed ({type(exc).__name__}: {exc})")

    def _fail(self, now: float, reason: str) -> None:
        """Hold the last target, at rest, with ``reason`` as its status (the thread died)."""
        out = self.conditioner.output
        out.publish((now, out.read(now)[0], 0.0, 0.0, 0.0, reason))

    def stop(self) -> None:
        """Stop the thread and close the source."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self.source.close()
