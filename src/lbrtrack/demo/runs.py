"""The demo's settings, results and the link to its emulated robot (below the pipeline, the
figures and the ripple step, which all read them).

- :class:`DemoConfig` (the demo's frozen settings), :class:`HandRun` (one controller's hand
  run), :class:`DemoResult` (everything the report shows);
- :func:`robot` (the link of one session: the in-process lockstep emulator or an
  ``lbrtrack emulate`` process), :func:`truth_from_trace`, :func:`read_emulator_stats`.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lbrtrack.control.design import FSFDesign
from lbrtrack.control.fsf import DEFAULT_DESIGN_CUTOFF_HZ, design_summary
from lbrtrack.core.modes import POSITION_MODE, is_position_mode
from lbrtrack.demo.metrics import (
    EndpointError,
    RobotEvents,
    endpoint_error,
)
from lbrtrack.demo.provenance import RunInfo
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.lawdefaults import LAW_FEEDFORWARD, PER_LAW
from lbrtrack.experiments.metrics import DEFAULT_BAND_HZ
from lbrtrack.fri.rt import RealtimeOptions
from lbrtrack.fri.schema import DEFAULT_FRI_VERSION
from lbrtrack.model.params import PAPER_A1, JointParams
from lbrtrack.recording import Log, read_log

if TYPE_CHECKING:
    from lbrtrack.live.result import SessionSummary

__all__ = [
    "CHIRP_ATTEMPTS",
    "CLIENT_FIFO_PRIORITY",
    "DEMO_CONTROLLERS",
    "LOCKSTEP_GAP_TIMEOUT_S",
    "ROBOT_FIFO_PRIORITY",
    "RUN_ATTEMPTS",
    "SETTLE_S",
    "DemoConfig",
    "DemoResult",
    "HandRun",
    "read_emulator_stats",
    "robot",
    "truth_from_trace",
]

#: SCHED_FIFO priorities of the real-time demo's emulator process and client loop, each pinned
#: to its own CPU; where the machine refuses them both run as ordinary processes (reported by
#: :mod:`lbrtrack.fri.rt`, never an error).
ROBOT_FIFO_PRIORITY = 80
CLIENT_FIFO_PRIORITY = 70

#: Tries of the chirp: a gap (a stalled machine) restarts it, a safety stop ends the session,
#: and then the robot program is started anew, as an operator would.
CHIRP_ATTEMPTS = 3
#: Runs per controller at most: one that drops out is re-armed and run again.
RUN_ATTEMPTS = 3

#: The first seconds of a hand run left out of its tip error: the arm settles onto the target.
SETTLE_S = 0.5

#: Controllers of the demo, in the order of Fig. 8, and the built-in position mode.
DEMO_CONTROLLERS = ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based", POSITION_MODE)


@dataclass(frozen=True)
class DemoConfig:
    """What the demo runs (immutable).

    ``quick``: lockstep emulator and short runs (seconds, for tests); otherwise the emulator runs
    on the 1 kHz wall clock. ``chirp_s``/``hand_s``: chirp log and hand motion lengths (s; None:
    16/6 quick, 24/20 otherwise). ``tip_radius``: m (A1 to the tip). ``tracker_latency``,
    ``tracker_processing``, ``tracker_noise``: the emulated optical tracker (s, s, m).
    ``poles_hz``, ``design_model``, ``design_cutoff_hz``: the FSF design placed on the
    identified joint (Hz; ``"table1"``/``"paper"``; Hz or None for ideal derivatives).
    ``feedforward``: every torque controller's reference feedforward (``"law"``: each law's
    own; else a :class:`lbrtrack.control.runtime.Feedforward` name), ``following_poles_hz``
    the model-following internal poles (Hz; None: the default).

    The hand's conditioning (:func:`lbrtrack.demo.pipeline.conditioning_config`):
    ``compensate_transit``: the tracker's network transit ``tracker_latency -
    tracker_processing`` (s), which the stream's timestamps cannot show, is given to the
    conditioner as its ``transit_floor`` (the tracker's latency calibrated once, as on a real
    set-up; False: only the latency the stream shows is predicted away). ``filter_bandwidth_hz``
    the conditioner's Kalman bandwidth (Hz; ``docs/targets.md``), ``measurement_noise`` the
    standard deviation of one mapped A1 sample it assumes (rad; None: the tracker's
    ``tracker_noise`` seen from the nearest hand, 0.6 m from the axis, 1.7e-4 rad; the tremor
    is the resonator's, not noise), ``tremor_hz`` the centre of its tremor resonator (Hz;
    None: none, the tremor partly passes into the target).
    ``score_tail``: also score the hold after the tracker's last frame (False: the tip error
    is measured from :data:`SETTLE_S` to the end of the hand's motion, while the tracker sees
    the hand).
    """

    out_dir: Path = Path("lbrtrack-report")
    quick: bool = False
    seed: int = 0
    controllers: tuple[str, ...] = DEMO_CONTROLLERS
    chirp_s: float | None = None
    hand_s: float | None = None
    tip_radius: float = 0.8
    tracker_latency: float = 0.012
    tracker_processing: float = 0.008
    tracker_noise: float = 1e-4
    fri_version: str = DEFAULT_FRI_VERSION
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ
    poles_hz: tuple[float | complex, ...] | None = None
    design_model: str = "table1"
    design_cutoff_hz: float | None = DEFAULT_DESIGN_CUTOFF_HZ
    feedforward: str = "law"
    following_poles_hz: tuple[float, ...] | None = None
    design_method: str | None = None
    compensate_transit: bool = True
    filter_bandwidth_hz: float = 4.0
    measurement_noise: float | None = None
    tremor_hz: float | None = 10.0
    score_tail: bool = False

    @property
    def chirp_seconds(self) -> float:
        return self.chirp_s if self.chirp_s is not None else (16.0 if self.quick else 24.0)

    @property
    def hand_seconds(self) -> float:
        return self.hand_s if self.hand_s is not None else (6.0 if self.quick else 20.0)

    def __post_init__(self) -> None:
        unknown = [c for c in self.controllers if c not in DEMO_CONTROLLERS]
        if unknown or not self.controllers:
            raise ParameterError(
                f"demo: unknown controller(s) {unknown}; expected some of {list(DEMO_CONTROLLERS)}"
            )
        if self.chirp_seconds < 16.0:
            raise ParameterError("demo: the chirp needs at least 16 s (two 8 s periods)")
        if not (math.isfinite(self.filter_bandwidth_hz) and self.filter_bandwidth_hz > 0.0):
            raise ParameterError(
                f"demo: filter_bandwidth_hz must be > 0 Hz, got {self.filter_bandwidth_hz!r}"
            )
        noise = self.measurement_noise
        if noise is not None and not (math.isfinite(noise) and noise > 0.0):
            raise ParameterError(f"demo: measurement_noise must be > 0 rad, got {noise!r}")
        if self.hand_seconds < 3.0:
            raise ParameterError("demo: the hand motion needs at least 3 s")
        if self.feedforward not in ("law", PER_LAW):
            from lbrtrack.control.runtime.feedforward import Feedforward

            Feedforward.parse(self.feedforward, "demo")

    def law_feedforward(self, name: str) -> str | None:
        """The feedforward name controller ``name`` runs with (None: the law's own, or the
        position mode): ``feedforward`` for every torque law, or with :data:`PER_LAW`
        ``experiment tracking``'s per-law defaults (:mod:`lbrtrack.experiments.lawdefaults`)."""
        if is_position_mode(name) or self.feedforward == "law":
            return None
        if self.feedforward == PER_LAW:
            ff = LAW_FEEDFORWARD.get(name)
            return None if ff is None else ff.value
        return self.feedforward

    def feedforward_summary(self, names: list[str]) -> dict[str, Any]:
        """What the summary says ran: the ``--feedforward`` choice and each torque law's
        feedforward among ``names`` (``"own"``: the law's own)."""
        return {
            "choice": self.feedforward,
            "laws": {n: self.law_feedforward(n) or "own" for n in names if not is_position_mode(n)},
        }

    @property
    def design_asked(self) -> bool:
        """Whether a design was asked for (poles, or a named design other than the sampled
        default): ``fsf`` and ``model-based`` then both run it, under :data:`PER_LAW` too."""
        return self.poles_hz is not None or self.design_method not in (None, "sampled")


@dataclass(frozen=True)
class HandRun:
    """One controller following the hand (signals on the log's active rows, SI units)."""

    name: str
    t: np.ndarray
    theta_hand: np.ndarray
    theta_des: np.ndarray
    theta_link: np.ndarray
    omega_m: np.ndarray
    tau_d: np.ndarray
    endpoint: EndpointError
    endpoint_vs_target: EndpointError
    band_velocity: float
    band_velocity_target: float
    band_torque: float
    peak_torque: float
    latency: float
    dropouts: int
    session: SessionSummary
    #: runs it took (a run that dropped out is re-armed and run again, as an operator would)
    attempts: int = 1
    #: drop-outs of the earlier, repeated runs
    earlier_dropouts: int = 0
    #: drop-outs and safety stops as the robot (the emulator's statistics) recorded them;
    #: ``dropouts`` is ``robot.dropouts``
    robot: RobotEvents | None = None
    #: the emulator's statistics of this run (``EmulatorStats.as_dict()``)
    emulator: dict[str, Any] | None = None
    #: the sensed joint torque on the active rows, N m
    tau_J: np.ndarray | None = None

    def endpoint_series(self, tip_radius: float) -> np.ndarray:
        """Tip error against the hand per sample, m."""
        return endpoint_error(self.theta_hand, self.theta_link, tip_radius)[0]

    def figures(self) -> dict[str, float]:
        """The table row of this controller (SI units)."""
        return {
            "max_endpoint_m": self.endpoint.max,
            "rms_endpoint_m": self.endpoint.rms,
            "max_vs_target_m": self.endpoint_vs_target.max,
            "rms_vs_target_m": self.endpoint_vs_target.rms,
            "band_velocity_rad_s": self.band_velocity,
            "band_velocity_target_rad_s": self.band_velocity_target,
            "band_torque_Nm": self.band_torque,
            "peak_torque_Nm": self.peak_torque,
            "latency_s": self.latency,
            "late_fraction": self.session.late_fraction,
            "commanding_s": self.session.active_s,
            "dropouts": self.dropouts,
            "safety_stops": self.robot.safety_stops if self.robot is not None else None,
            "safety_stop_reasons": list(self.robot.stops) if self.robot is not None else [],
            "attempts": self.attempts,
            "earlier_dropouts": self.earlier_dropouts,
        }


@dataclass
class DemoResult:
    """Everything the demo measured; :meth:`summary` is JSON-ready."""

    config: DemoConfig
    identified: JointParams
    identification: Any
    fsf: FSFDesign
    runs: list[HandRun] = field(default_factory=list)
    #: the laws that run their own design instead of ``fsf`` (``demo.pipeline.law_designs``)
    law_designs: dict[str, FSFDesign] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    report: Path | None = None
    #: the ripple step (``lbrtrack.demo.ripple.RippleDemo``), None if it was not run
    ripple: Any = None
    info: RunInfo | None = None
    #: the friction fitted to the torque-step session (None when the fit failed) and why not
    friction: Any = None
    friction_note: str = ""

    def realtime_summary(self) -> str:
        """Whether SCHED_FIFO was taken by the client loop and the emulator, over the runs."""
        if self.config.quick:
            return "not requested (lockstep emulator in this process)"
        n = len(self.runs)
        parts = []
        for who, reports in (
            ("client loop", [r.session.realtime for r in self.runs]),
            ("emulator", [(r.emulator or {}).get("realtime") for r in self.runs]),
        ):
            taken = sum(bool(rep and rep.get("fifo")) for rep in reports)
            notes = sorted({note for rep in reports if rep for note in rep.get("notes", [])})
            why = f" ({'; '.join(notes)})" if taken < n and notes else ""
            parts.append(f"SCHED_FIFO taken by the {who} in {taken} of {n} runs{why}")
        return "; ".join(parts)

    def run(self, name: str) -> HandRun:
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(name)

    @property
    def best(self) -> HandRun:
        """The torque-mode controller with the smallest RMS endpoint error (the accuracy over the
        whole motion; maxima of the FSF variants are set by the same few reaches and tie), among
        the runs that stayed commanding for the whole motion (all of them if none did)."""
        torque = [r for r in self.runs if not is_position_mode(r.name)]
        if not torque:
            raise ParameterError("demo: no torque-mode controller was run")
        complete = [r for r in torque if r.dropouts == 0] or torque
        return min(complete, key=lambda r: r.endpoint.rms)

    def identification_truth(self) -> dict[str, float]:
        """What the identification should find on the emulated A1: Table I, except ``bl`` when
        the time-domain refinement separated the link's Coulomb friction from its viscous slope
        (then ``bl`` is that slope, the emulated link friction's ``viscous``)."""
        truth = PAPER_A1.to_dict()
        if getattr(self.identification, "refined", False):
            from lbrtrack.emulator.robot import default_joint_configs

            link = default_joint_configs()[0].nonideal.link_friction
            if link.enabled:
                truth["bl"] = link.curve().viscous
        return truth

    def summary(self) -> dict[str, Any]:
        truth = self.identification_truth()
        ident = self.identified.to_dict()
        return {
            "mode": "quick (lockstep)" if self.config.quick else "real time (1 kHz wall clock)",
            "identified": ident,
            "identification_error": {
                k: ident[k] / truth[k] - 1.0 for k in ("Jc", "bc", "Jl", "bl", "K")
            },
            "friction_and_ripple": _friction_summary(self.identification),
            "fsf_gains": self.fsf.gains.as_dict(),
            "fsf_poles_hz": list(self.fsf.poles_hz),
            "design": design_summary(self.fsf),
            "feedforward": self.config.feedforward_summary([r.name for r in self.runs]),
            "law_designs": {
                name: design_summary(d, self.identified) for name, d in self.law_designs.items()
            },
            "gains": {r.name: r.session.gains for r in self.runs},
            "controllers": {r.name: r.figures() for r in self.runs},
            "best": self.best.name,
            "timings_s": self.timings,
            "ripple": None if self.ripple is None else self.ripple.summary(),
            "report": str(self.report) if self.report else None,
            "run": self.info.as_dict() if self.info is not None else None,
            "friction": (
                {k: v for k, v in self.friction.as_dict().items() if k != "points"}
                if self.friction is not None
                else None
            ),
            "friction_note": self.friction_note or None,
        }


def _friction_summary(identification: Any) -> dict[str, Any] | None:
    """Identified friction and ripple beside the emulated A1's (model terms), or None."""
    gb = getattr(identification, "greybox", None)
    if gb is None:
        return None
    from lbrtrack.demo.friction_report import emulated_truth
    from lbrtrack.emulator import default_joint_configs

    truth = emulated_truth(default_joint_configs()[0])
    return {key: {"emulated": truth[key], "identified": gb.estimates[key].value} for key in truth}


def _free_ports(n: int) -> list[int]:
    """``n`` distinct free UDP ports on 127.0.0.1 (held open together while they are chosen)."""
    with contextlib.ExitStack() as stack:
        socks = [
            stack.enter_context(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) for _ in range(n)
        ]
        for sock in socks:
            sock.bind(("127.0.0.1", 0))
        return [int(sock.getsockname()[1]) for sock in socks]


#: Quick mode's FRI gap timeout (s): only a process stalled this long resyncs the client.
LOCKSTEP_GAP_TIMEOUT_S = 30.0


@contextlib.contextmanager
def robot(config: DemoConfig, name: str, mode: str = "torque") -> Iterator[tuple[Any, Path | None]]:
    """The link to the emulated robot for one session, and where its ground truth will be.

    Quick: the in-process lockstep emulator (truth in the session result, path None). Otherwise
    an ``lbrtrack emulate`` process on the wall clock, stopped with SIGINT on exit, when it
    writes its trace (the returned path, readable after the ``with`` block) and its statistics
    (``emulator-NAME.json`` beside it).
    """
    from lbrtrack.harness.emulated import EMULATED, default_emulator
    from lbrtrack.live.link import LinkSettings

    if config.quick:
        # lockstep: robot time waits for the client, so wall-clock silence (a stalled process on
        # a loaded machine) is no gap; a real one shows in the sequence counter
        yield (
            LinkSettings(
                emulator=default_emulator(seed=config.seed),
                harness=EMULATED,
                fri_version=config.fri_version,
                gap_timeout_s=LOCKSTEP_GAP_TIMEOUT_S,
            ),
            None,
        )
        return
    robot_port, client_port = _free_ports(2)
    trace = config.out_dir / f"truth-{name}.csv"
    command = [
        sys.executable, "-m", "lbrtrack.cli.main", "emulate",
        "--port", str(robot_port), "--bind", "127.0.0.1",
        "--client", f"127.0.0.1:{client_port}", "--fri-version", config.fri_version,
        "--mode", mode, "--seed", str(config.seed), "-o", str(trace), "--json",
        "--fifo", str(ROBOT_FIFO_PRIORITY), "--cpu", "1",
    ]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        yield (
            LinkSettings(
                robot=f"127.0.0.1:{robot_port}",
                local_port=client_port,
                bind_host="127.0.0.1",
                fri_version=config.fri_version,
                realtime=RealtimeOptions(fifo_priority=CLIENT_FIFO_PRIORITY, cpus=(0,)),
            ),
            trace,
        )
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=30.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        (config.out_dir / f"emulator-{name}.json").write_text(out or "{}", encoding="utf-8")
        if proc.returncode not in (0, -signal.SIGINT) or not trace.is_file():
            raise ParameterError(
                f"demo: the emulator process failed (exit {proc.returncode}): {err.strip()[-500:]}"
            )


def truth_from_trace(
    trace: Path, log: Log, period: float = 1e-3
) -> tuple[dict[str, np.ndarray], float]:
    """Ground truth of the emulator's trace file at the rows of a session ``log``, and the
    offset (s) to add to the log's time to get the emulator's.

    The client's robot time starts at its first received message, which in a separate process
    need not be the emulator's first, so the time offset between the two clocks is found first:
    the trace rows whose sensed ``theta_m`` equals the log's at its fastest-moving sample are the
    candidates, and the offset under which the whole log matches the trace exactly wins.
    """
    from lbrtrack.harness.emulated import align_truth

    recorded = read_log(trace, sampling_tolerance=math.inf)
    truth, match = align_truth(log.t, log.theta_m, recorded.columns, period)
    best: tuple[float, dict[str, np.ndarray], float] = (match, truth, 0.0)
    if match < 0.99:
        step = np.abs(np.diff(log.theta_m))
        step[np.abs(np.diff(log.t) - period) > 0.25 * period] = 0.0  # not across a gap
        i_ref = int(np.argmax(step)) + 1
        for j in np.flatnonzero(recorded.theta_m == log.theta_m[i_ref])[:50]:
            offset = recorded.t[j] - log.t[i_ref] + period
            truth, match = align_truth(log.t + offset, log.theta_m, recorded.columns, period)
            if match > best[0]:
                best = (match, truth, float(offset))
    if best[0] < 0.99:
        raise ParameterError(
            f"demo: {trace} does not line up with the session log (best match {best[0]:.3f})"
        )
    return best[1], best[2]


def read_emulator_stats(path: Path) -> dict[str, Any]:
    """The ``stats`` of an ``lbrtrack emulate --json`` report the demo saved (``EmulatorStats``
    as a dict) and its ``realtime`` report under ``"realtime"``."""
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
        stats = dict(report["stats"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ParameterError(f"demo: {path}: no emulator statistics ({exc})") from None
    stats["realtime"] = report.get("realtime")
    return stats
