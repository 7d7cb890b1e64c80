"""The typed summary of a live session: frozen figures built once after the loop, and the JSON
written from them.

:class:`SessionSummary` holds every figure of a session's summary with its type: how it ended
(:class:`~lbrtrack.core.vocabulary.EndReason` and the text with its details), the cycle and
timing statistics, the link errors (:class:`ErrorStats`, rad; against the eq. 3 estimate and,
with the emulator, its ground truth, :class:`TruthFigures`), the controller fault bits
(:class:`~lbrtrack.core.vocabulary.Fault`), the saturation watchdog (:class:`WatchdogFigures`),
the emulator's counters (:class:`EmulatorFigures`), the loop that ran (:class:`LoopKind`), A1's
controller (:class:`A1Figures`), the live target (:class:`TargetFigures`) and the whole arm's
flange figures (:class:`ArmFigures`). :meth:`SessionSummary.as_dict` is the one writer of the
JSON summary (``--json``, the log's ``/statistics``): the same keys, in the same order, with
the same values as the summary has always had; :meth:`SessionSummary.from_dict` reads one
back (a ``--json`` object or the log's statistics).

Nested reports of other packages (a design's summary, the sampled loop's poles and margins,
the real-time report, the gain schedule) stay JSON-ready mappings, as their own modules write
them. SI units throughout (rad, N m, s, m).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from lbrtrack.control.runtime.limits import FAULT_NAMES, describe_fault
from lbrtrack.control.runtime.watchdog import WatchdogReason
from lbrtrack.core.vocabulary import EndReason, Fault

__all__ = [
    "A1Figures",
    "ArmConditionerFigures",
    "ArmFigures",
    "ArmHandFigures",
    "ArmSession",
    "EmulatorFigures",
    "ErrorStats",
    "LoopKind",
    "ResyncReasons",
    "SessionSummary",
    "TargetFigures",
    "TruthFigures",
    "WatchdogFigures",
    "faults_of",
]

#: The emulator's counters a summary keeps, in order.
EMULATOR_KEYS = (
    "cycles",
    "commands_applied",
    "replies_on_time",
    "lost_cycles",
    "malformed",
    "rejected",
    "rejected_reasons",
    "safety_stops",
)


class LoopKind(StrEnum):
    """The loop that ran the session: the native core or the Python reference path."""

    NATIVE = "native"
    PYTHON = "python"

    @classmethod
    def of(cls, native: bool) -> LoopKind:
        """The loop of ``native`` (True: the compiled core)."""
        return cls.NATIVE if native else cls.PYTHON


def _nan(value: Any) -> float:
    """A float figure read back from JSON (null: NaN, as :func:`json` wrote a NaN)."""
    return math.nan if value is None else float(value)


def _opt(value: Any) -> float | None:
    return None if value is None else float(value)


def faults_of(names: list[str] | tuple[str, ...]) -> Fault:
    """The fault bits of their names (:func:`~lbrtrack.control.runtime.describe_fault`)."""
    bits = {name: bit for bit, name in FAULT_NAMES.items()}
    out = 0
    for name in names:
        out |= bits[name]
    return Fault(out)


@dataclass(frozen=True)
class ErrorStats:
    """Peak and RMS of an error over the active rows (None: no active row).

    Attributes
    ----------
    max : float or None
        Largest magnitude, in the error's unit (rad, or m for the tip).
    rms : float or None
        Root mean square, same unit.
    """

    max: float | None
    rms: float | None

    def as_dict(self) -> dict[str, float | None]:
        """``{"max": ..., "rms": ...}``."""
        return {"max": self.max, "rms": self.rms}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ErrorStats:
        """Read :meth:`as_dict` back."""
        return cls(_opt(d.get("max")), _opt(d.get("rms")))


@dataclass(frozen=True)
class ResyncReasons:
    """The client's resyncs split: session start, entries into COMMANDING, after gaps (counts)."""

    start: int
    commanding: int
    gaps: int

    def as_dict(self) -> dict[str, int]:
        """``{"start", "commanding", "gaps"}``."""
        return {"start": self.start, "commanding": self.commanding, "gaps": self.gaps}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ResyncReasons:
        """Read :meth:`as_dict` back."""
        return cls(int(d["start"]), int(d["commanding"]), int(d["gaps"]))


_WATCHDOG_OF_LABEL = {r.label: r for r in WatchdogReason}


@dataclass(frozen=True)
class WatchdogFigures:
    """The saturation watchdog's counters (:meth:`WatchdogState.summary`) and its bounds.

    Attributes
    ----------
    saturated_cycles, longest_saturation_cycles, trips : int
        Cycles with a limited command, the longest run of them, trips (counts).
    reason : WatchdogReason
        Why it tripped (``NONE``: it did not).
    t_trip : float or None
        Robot time of the trip, s (None: no trip).
    value : float or None
        The quantity that tripped it (None: no trip).
    saturation_time : float or None
        Its saturation bound, s (None: not a configured watchdog).
    error_bound : float or None
        Its tracking error bound, rad (None: not a configured watchdog).
    longest_saturation_joint : str or None
        The joint of the longest run (``A1``..``A7``; each joint has its own run; None: no
        saturated cycle, or not reported).
    """

    saturated_cycles: int
    longest_saturation_cycles: int
    trips: int
    reason: WatchdogReason
    t_trip: float | None
    value: float | None
    saturation_time: float | None = None
    error_bound: float | None = None
    longest_saturation_joint: str | None = None

    @property
    def tripped(self) -> bool:
        """True when the watchdog ended commanding."""
        return self.reason is not WatchdogReason.NONE

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``"watchdog"``."""
        out: dict[str, Any] = {
            "saturated_cycles": self.saturated_cycles,
            "longest_saturation_cycles": self.longest_saturation_cycles,
            "trips": self.trips,
            "reason": self.reason.label if self.tripped else None,
            "t_trip": self.t_trip,
            "value": self.value,
        }
        if self.longest_saturation_joint is not None:
            out["longest_saturation_joint"] = self.longest_saturation_joint
        if self.saturation_time is not None:
            out["saturation_time"] = self.saturation_time
        if self.error_bound is not None:
            out["error_bound"] = self.error_bound
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> WatchdogFigures:
        """Read :meth:`as_dict` (or :meth:`WatchdogState.summary`) back."""
        label = d.get("reason")
        return cls(
            saturated_cycles=int(d["saturated_cycles"]),
            longest_saturation_cycles=int(d["longest_saturation_cycles"]),
            trips=int(d["trips"]),
            reason=_WATCHDOG_OF_LABEL[label] if label else WatchdogReason.NONE,
            t_trip=_opt(d.get("t_trip")),
            value=_opt(d.get("value")),
            saturation_time=_opt(d.get("saturation_time")),
            error_bound=_opt(d.get("error_bound")),
            longest_saturation_joint=d.get("longest_saturation_joint"),
        )


@dataclass(frozen=True)
class EmulatorFigures:
    """The emulator's counters (cycles, commands applied, replies on time, lost cycles,
    malformed and rejected commands with their reasons, safety stops; None: not reported)."""

    cycles: int | None
    commands_applied: int | None
    replies_on_time: int | None
    lost_cycles: int | None
    malformed: int | None
    rejected: int | None
    rejected_reasons: Mapping[str, int] | None
    safety_stops: int | None

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``"emulator"``."""
        return {k: getattr(self, k) for k in EMULATOR_KEYS}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EmulatorFigures:
        """The counters of the emulator's statistics (or of :meth:`as_dict`)."""
        return cls(**{k: d.get(k) for k in EMULATOR_KEYS})


@dataclass(frozen=True)
class TargetFigures:
    """The live target of an A1 ``track`` session: the conditioner's last status, its latency
    statistics (None: no conditioner ran), its counters and why the pump died (or None)."""

    status: str
    latency: Mapping[str, Any] | None
    counters: Mapping[str, int]
    pump_error: str | None

    @property
    def accepted(self) -> int:
        """Target samples the conditioner accepted (count)."""
        return int(self.counters.get("accepted", 0))

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``"target"``."""
        out: dict[str, Any] = {"status": self.status}
        if self.latency is not None:
            out["latency"] = self.latency
        out["counters"] = self.counters
        out["pump_error"] = self.pump_error
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TargetFigures:
        """Read :meth:`as_dict` back."""
        return cls(d["status"], d.get("latency"), d.get("counters", {}), d.get("pump_error"))


@dataclass(frozen=True)
class TruthFigures:
    """The emulator's ground truth against the desired link position.

    Attributes
    ----------
    tracking_error : ErrorStats
        Desired minus true link position, rad.
    tip_error_m : ErrorStats or None
        The A1 tip's chord error at the mapping's tip radius, m (None: no tip radius).
    alignment : float or None
        How well the truth lined up with the log's rows (fraction; None: not aligned).
    """

    tracking_error: ErrorStats
    tip_error_m: ErrorStats | None = None
    alignment: float | None = None


@dataclass(frozen=True)
class A1Figures:
    """A1's controller in an A1 session: the gains read back (None: position mode), A2-A7's
    gains (None: position mode), the design, its sampled loop (poles and margins), the
    model-based friction, the ripple compensation that ran and its model."""

    gains: Mapping[str, float] | None
    gains_other_joints: tuple[Mapping[str, float], ...] | None
    design: Mapping[str, Any] | None
    sampled_loop: Mapping[str, Any] | None
    friction: Mapping[str, Any] | None
    ripple_compensation: str
    ripple: Mapping[str, Any] | None

    def as_dict(self) -> dict[str, Any]:
        """The A1 keys of the summary, in order."""
        out: dict[str, Any] = {"gains": self.gains}
        if self.gains_other_joints is not None:
            out["gains_other_joints"] = list(self.gains_other_joints)
        out |= {
            "design": self.design,
            "sampled_loop": self.sampled_loop,
            "friction": self.friction,
            "ripple_compensation": self.ripple_compensation,
            "ripple": self.ripple,
        }
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> A1Figures:
        """Read the A1 keys of a summary back."""
        others = d.get("gains_other_joints")
        return cls(
            gains=d.get("gains"),
            gains_other_joints=None if others is None else tuple(others),
            design=d.get("design"),
            sampled_loop=d.get("sampled_loop"),
            friction=d.get("friction"),
            ripple_compensation=d.get("ripple_compensation", "none"),
            ripple=d.get("ripple"),
        )


@dataclass(frozen=True)
class ArmHandFigures:
    """The flange against the hand's offset point (a synthetic hand's known path), m: from
    the eq. 3 link estimates, and (``flange_from``) from the emulator's truth when it has it;
    the hand's peak speed, m/s, and its start on the local clock, s."""

    max_flange_est_m: float
    rms_flange_est_m: float
    flange_from: str
    max_flange_m: float
    rms_flange_m: float
    hand_peak_speed_m_s: float
    source_t_start: float

    def as_dict(self) -> dict[str, Any]:
        """The hand keys of ``"arm"``, in order."""
        return dict(vars(self))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ArmHandFigures:
        """Read the hand keys of ``"arm"`` back."""
        return cls(
            _nan(d["max_flange_est_m"]), _nan(d["rms_flange_est_m"]), d["flange_from"],
            _nan(d["max_flange_m"]), _nan(d["rms_flange_m"]), _nan(d["hand_peak_speed_m_s"]),
            float(d["source_t_start"]),
        )  # fmt: skip


@dataclass(frozen=True)
class ArmConditionerFigures:
    """The arm conditioner's counters: ticks clamped to the workspace and limited in
    acceleration (counts), the largest clamp, m, its last status."""

    clamped_ticks: int
    acceleration_limited_ticks: int
    max_clamped_by_m: float
    target_status: str

    def as_dict(self) -> dict[str, Any]:
        """The conditioner keys of ``"arm"``, in order."""
        return dict(vars(self))


@dataclass(frozen=True)
class ArmFigures:
    """The whole arm's figures (``track --arm``) after the settling time.

    Attributes
    ----------
    robot_model : str
        The robot model's name.
    max_flange_target_m, rms_flange_target_m : float
        The flange (eq. 3 estimates) against the flange of the joint targets, m (NaN: no row).
    offset_m : tuple of float
        The hand offset point, m.
    acceleration_feedforward : bool
        The path's acceleration fed forward.
    smoothing_hz : float or None
        The hand prediction's smoothing, Hz.
    hand : ArmHandFigures or None
        Against the hand (a source with a known path), else None.
    a1_estimate_rms_rad : float or None
        A1's eq. 3 estimate against the truth, RMS rad (None: no truth; NaN: no row).
    conditioner : ArmConditionerFigures or None
        The conditioner's counters (None: none ran).
    limited_share : float
        Share of the rows whose target was limited (fraction).
    """

    robot_model: str
    max_flange_target_m: float
    rms_flange_target_m: float
    offset_m: tuple[float, ...]
    acceleration_feedforward: bool
    smoothing_hz: float | None
    hand: ArmHandFigures | None
    a1_estimate_rms_rad: float | None
    conditioner: ArmConditionerFigures | None
    limited_share: float

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``"arm"``."""
        out: dict[str, Any] = {
            "robot_model": self.robot_model,
            "max_flange_target_m": self.max_flange_target_m,
            "rms_flange_target_m": self.rms_flange_target_m,
            "offset_m": list(self.offset_m),
            "acceleration_feedforward": self.acceleration_feedforward,
            "smoothing_hz": self.smoothing_hz,
        }
        if self.hand is not None:
            out |= self.hand.as_dict()
        if self.a1_estimate_rms_rad is not None:
            out["a1_estimate_rms_rad"] = self.a1_estimate_rms_rad
        if self.conditioner is not None:
            out |= self.conditioner.as_dict()
        out["limited_share"] = self.limited_share
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ArmFigures | None:
        """Read ``"arm"`` back (None: ``{"active": False}``, the arm never commanded)."""
        if "robot_model" not in d:
            return None
        has_truth = "a1_estimate_rms_rad" in d
        cond = None
        if "clamped_ticks" in d:
            cond = ArmConditionerFigures(
                int(d["clamped_ticks"]), int(d["acceleration_limited_ticks"]),
                _nan(d["max_clamped_by_m"]), d["target_status"],
            )  # fmt: skip
        return cls(
            robot_model=d["robot_model"],
            max_flange_target_m=_nan(d["max_flange_target_m"]),
            rms_flange_target_m=_nan(d["rms_flange_target_m"]),
            offset_m=tuple(d["offset_m"]),
            acceleration_feedforward=bool(d["acceleration_feedforward"]),
            smoothing_hz=_opt(d["smoothing_hz"]),
            hand=ArmHandFigures.from_dict(d) if "flange_from" in d else None,
            a1_estimate_rms_rad=_nan(d["a1_estimate_rms_rad"]) if has_truth else None,
            conditioner=cond,
            limited_share=float(d["limited_share"]),
        )


@dataclass(frozen=True)
class ArmSession:
    """What only the arm session has: the gain schedule's report, the arm's figures (None:
    the arm never reached COMMANDING_ACTIVE) and what the Python threads' scheduling took
    (None: no SCHED_FIFO asked)."""

    schedule: Mapping[str, Any]
    arm: ArmFigures | None
    python_threads_realtime: Mapping[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``"arm"``."""
        out = self.arm.as_dict() if self.arm is not None else {"active": False}
        if self.python_threads_realtime is not None:
            out["python_threads_realtime"] = self.python_threads_realtime
        return out


#: The summary's keys of the cycle statistics, in order (all plain JSON values).
_PLAIN = (
    "wall_s", "cycles", "active_cycles", "active_s", "left_commanding_s", "late",
    "late_fraction", "missed", "resyncs", "measurement_held",
)  # fmt: skip


@dataclass(frozen=True)
class SessionSummary:
    """Every figure of a live session's summary, typed (SI units: rad, N m, s, m).

    Built once after the loop (:func:`lbrtrack.live.summary.summarise`, then the mode's own
    parts with :func:`dataclasses.replace`); :meth:`as_dict` writes the JSON.

    Attributes
    ----------
    ended : EndReason
        Why the loop ended.
    ended_text : str
        The same with its details (``"robot silent for 1.0 s"``).
    wall_s : float
        Wall time of the loop, s.
    cycles, active_cycles : int
        Cycles accepted, cycles in COMMANDING_ACTIVE.
    active_s : float
        Robot time from the first to the last active row, s.
    left_commanding_s : float or None
        s after commanding started at which the robot left it (None: it did not).
    late, missed, resyncs, measurement_held, anchors : int
        Late replies, missed cycles, resyncs, held measurements, re-anchors (counts).
    late_fraction : float
        Late replies per cycle (fraction).
    resync_reasons : ResyncReasons
        The resyncs split by cause.
    quality_seen, state_seen : mapping
        Cycles per connection quality and session state seen (counts by name).
    response_p50_s, response_p99_s, period_p99_s : float or None
        Reply latency percentiles and the send period's 99th percentile, s.
    tracking_error_est : ErrorStats
        Desired minus the eq. 3 link estimate, rad.
    peak_tau_d : float
        Peak commanded torque while active, N m.
    peak_tau_sent : float or None
        Peak torque sent (the ``tau_sent`` column), N m.
    fault, fault_other_joints : Fault
        Latched controller fault bits of A1 and of A2-A7.
    client_errors, hook_errors, log_rows_dropped : int
        Errors in the client, in its hooks, log rows not kept (counts).
    target_status_share : mapping
        Share of the active rows per target status (fractions by label).
    watchdog : WatchdogFigures or None
        The saturation watchdog (None: the client has none).
    truth : TruthFigures or None
        Against the emulator's ground truth (None: a robot).
    emulator : EmulatorFigures or None
        The emulator's counters (None: a robot).
    loop : LoopKind
        The loop that ran.
    realtime : mapping or None
        The loop thread's real-time report.
    a1 : A1Figures or None
        A1's controller (A1 sessions).
    fri_version : str or None
        The FRI version used (A1 sessions).
    target : TargetFigures or None
        The live target (A1 ``track``).
    arm_session : ArmSession or None
        The schedule and the arm's figures (``track --arm``).
    other_params : str or None
        Where A2-A7's parameters came from.
    log, target_stream : str or None
        The files written.
    trajectory : mapping or None
        The trajectory's description (``run``).
    controller, source : str or None
        The controller and the target source as the command named them.
    arm_gains : mapping or None
        The arm session's first joint's gains (None: position mode or an A1 session).
    """

    ended: EndReason
    ended_text: str
    wall_s: float
    cycles: int
    active_cycles: int
    active_s: float
    left_commanding_s: float | None
    late: int
    late_fraction: float
    missed: int
    resyncs: int
    measurement_held: int
    resync_reasons: ResyncReasons
    anchors: int
    quality_seen: Mapping[str, int]
    state_seen: Mapping[str, int]
    response_p50_s: float | None
    response_p99_s: float | None
    period_p99_s: float | None
    tracking_error_est: ErrorStats
    peak_tau_d: float
    peak_tau_sent: float | None
    fault: Fault
    fault_other_joints: Fault
    client_errors: int
    hook_errors: int
    log_rows_dropped: int
    target_status_share: Mapping[str, float]
    watchdog: WatchdogFigures | None = None
    truth: TruthFigures | None = None
    emulator: EmulatorFigures | None = None
    loop: LoopKind = LoopKind.PYTHON
    realtime: Mapping[str, Any] | None = None
    a1: A1Figures | None = None
    fri_version: str | None = None
    target: TargetFigures | None = None
    arm_session: ArmSession | None = None
    other_params: str | None = None
    log: str | None = None
    target_stream: str | None = None
    trajectory: Mapping[str, Any] | None = None
    controller: str | None = None
    source: str | None = None
    arm_gains: Mapping[str, float] | None = None

    @property
    def done(self) -> bool:
        """True when the loop ran its planned time."""
        return self.ended is EndReason.DONE

    @property
    def faults(self) -> list[str]:
        """A1's fault names."""
        return describe_fault(int(self.fault))

    @property
    def faults_other_joints(self) -> list[str]:
        """A2-A7's fault names."""
        return describe_fault(int(self.fault_other_joints))

    @property
    def gains(self) -> Mapping[str, float] | None:
        """The gains A1 (or, in an arm session, the first joint) ran with."""
        if self.a1 is not None:
            return self.a1.gains
        return self.arm_gains

    @property
    def arm(self) -> ArmFigures | None:
        """The arm's figures (None: not an arm session, or it never commanded)."""
        return self.arm_session.arm if self.arm_session is not None else None

    def as_dict(self) -> dict[str, Any]:
        """The JSON summary: every key in the order the summary has always had."""
        out: dict[str, Any] = {"ended": self.ended_text}
        out |= {k: getattr(self, k) for k in _PLAIN}
        out |= {
            "resync_reasons": self.resync_reasons.as_dict(),
            "anchors": self.anchors,
            "quality_seen": dict(self.quality_seen),
            "state_seen": dict(self.state_seen),
            "response_p50_s": self.response_p50_s,
            "response_p99_s": self.response_p99_s,
            "period_p99_s": self.period_p99_s,
            "tracking_error_est": self.tracking_error_est.as_dict(),
            "peak_tau_d": self.peak_tau_d,
            "peak_tau_sent": self.peak_tau_sent,
            "faults": self.faults,
            "faults_other_joints": self.faults_other_joints,
            "client_errors": self.client_errors,
            "hook_errors": self.hook_errors,
            "log_rows_dropped": self.log_rows_dropped,
            "target_status_share": dict(self.target_status_share),
        }
        if self.watchdog is not None:
            out["watchdog"] = self.watchdog.as_dict()
            out["saturated_cycles"] = self.watchdog.saturated_cycles
        truth = self.truth
        if truth is not None:
            out["tracking_error_true"] = truth.tracking_error.as_dict()
            if truth.tip_error_m is not None:
                out["tip_error_true_m"] = truth.tip_error_m.as_dict()
        if self.emulator is not None:
            out["emulator"] = self.emulator.as_dict()
        out["loop"] = self.loop.value
        out["realtime"] = self.realtime
        if truth is not None and truth.alignment is not None:
            out["truth_alignment"] = truth.alignment
        if not self.done:
            out["warning"] = self.ended_text
        self._mode_keys(out)
        for key in ("log", "target_stream"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        for key in ("trajectory", "controller", "source"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out

    def _mode_keys(self, out: dict[str, Any]) -> None:
        """The A1 or arm session's own keys into ``out``."""
        if self.a1 is not None:
            out |= self.a1.as_dict()
            out["fri_version"] = self.fri_version
            if self.target is not None:
                out["target"] = self.target.as_dict()
        elif self.arm_session is not None:
            out["gains"] = self.arm_gains
            out["schedule"] = self.arm_session.schedule
            out["arm"] = self.arm_session.as_dict()
        out["other_params"] = self.other_params

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SessionSummary:
        """Read a JSON summary back (:meth:`as_dict`, a ``--json`` object, a log's
        ``/statistics`` ``summary``); keys the summary does not have (``completed``, ...) are
        ignored."""
        wd = d.get("watchdog")
        truth = None
        if "tracking_error_true" in d:
            tip = d.get("tip_error_true_m")
            truth = TruthFigures(
                ErrorStats.from_dict(d["tracking_error_true"]),
                ErrorStats.from_dict(tip) if tip is not None else None,
                _opt(d.get("truth_alignment")),
            )
        arm_session = None
        if "arm" in d:
            arm = d["arm"]
            arm_session = ArmSession(
                d.get("schedule", {}), ArmFigures.from_dict(arm), arm.get("python_threads_realtime")
            )
        target = d.get("target")
        return cls(
            ended=EndReason.of(d["ended"]),
            ended_text=d["ended"],
            **{k: d[k] for k in _PLAIN},
            resync_reasons=ResyncReasons.from_dict(d["resync_reasons"]),
            anchors=d["anchors"],
            quality_seen=d["quality_seen"],
            state_seen=d["state_seen"],
            response_p50_s=d["response_p50_s"],
            response_p99_s=d["response_p99_s"],
            period_p99_s=d["period_p99_s"],
            tracking_error_est=ErrorStats.from_dict(d["tracking_error_est"]),
            peak_tau_d=d["peak_tau_d"],
            peak_tau_sent=d["peak_tau_sent"],
            fault=faults_of(d["faults"]),
            fault_other_joints=faults_of(d["faults_other_joints"]),
            client_errors=d["client_errors"],
            hook_errors=d["hook_errors"],
            log_rows_dropped=d["log_rows_dropped"],
            target_status_share=d["target_status_share"],
            watchdog=WatchdogFigures.from_dict(wd) if wd is not None else None,
            truth=truth,
            emulator=EmulatorFigures.from_dict(d["emulator"]) if "emulator" in d else None,
            loop=LoopKind(d.get("loop", "python")),
            realtime=d.get("realtime"),
            a1=A1Figures.from_dict(d) if arm_session is None and "ripple" in d else None,
            fri_version=d.get("fri_version"),
            target=TargetFigures.from_dict(target) if target is not None else None,
            arm_session=arm_session,
            other_params=d.get("other_params"),
            log=d.get("log"),
            target_stream=d.get("target_stream"),
            trajectory=d.get("trajectory"),
            controller=d.get("controller"),
            source=d.get("source"),
            arm_gains=d.get("gains") if arm_session is not None else None,
        )
