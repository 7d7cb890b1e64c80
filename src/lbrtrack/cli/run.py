"""``lbrtrack run``: a tracking controller on the robot's A1 through FRI, one trajectory.

``lbrtrack run --robot HOST[:PORT] --controller fsf --trajectory accel-square|sinusoid|
minimum-jerk|csv:PATH [--amplitude A] [--half-period T] [--fri-version V] [--duration S]
[--log FILE] [--json]``; ``--emulate`` (or ``--robot emulator``) runs against an in-process
lockstep emulator and also reports the true link error from its ground truth
(``docs/live.md``).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, TextIO

from lbrtrack.cli.common import (
    TRAJECTORY_AMPLITUDE,
    ProgressLine,
    add_json_argument,
    add_log_argument,
    add_params_argument,
    add_progress_argument,
    add_push_argument,
    add_robot_model_argument,
    bounded_int,
    check_trajectory_length,
    finish,
    half_period,
    naming_options,
    nonnegative_float,
    positive_float,
    pushes_from_args,
    run_duration,
    seed_arg,
)
from lbrtrack.cli.designargs import add_design_arguments, design_from_args, design_options
from lbrtrack.cli.feedforwardargs import add_feedforward_arguments, feedforward_options
from lbrtrack.cli.rippleargs import add_ripple_argument, ripple_from_args
from lbrtrack.control.design import FSFDesign
from lbrtrack.control.runtime import CONTROLLER_NAMES
from lbrtrack.control.runtime.factory import DESIGN_CONTROLLERS
from lbrtrack.control.runtime.limits import A1_LIMITS
from lbrtrack.core.modes import POSITION_MODE, is_position_mode
from lbrtrack.errors import ParameterError
from lbrtrack.fri.probe import parse_version_option
from lbrtrack.fri.rt import RealtimeOptions
from lbrtrack.fri.schema import DEFAULT_FRI_VERSION
from lbrtrack.live.link import LinkSettings, is_emulator, parse_robot
from lbrtrack.live.result import A1Figures, ErrorStats, SessionSummary
from lbrtrack.live.settings import RunSettings
from lbrtrack.live.verdict import session_failures
from lbrtrack.model.paramfile import ParamFile, resolve_param_file
from lbrtrack.trajectories import (
    AccelSquareWave,
    MinimumJerk,
    Sinusoid,
    Trajectory,
    load_csv_trajectory,
)
from lbrtrack.trajectories.feasibility import check_trajectory_limits

__all__ = [
    "OPTION_OF_FIELD",
    "TRAJECTORIES",
    "ProgressStatus",
    "add_link_arguments",
    "add_view_arguments",
    "build_trajectory",
    "finish_session",
    "link_from_args",
    "planned_duration",
    "print_summary",
    "register",
    "run",
    "run_progress",
    "session_design",
    "view_from_args",
]


TRAJECTORIES = ("accel-square", "sinusoid", "minimum-jerk", "csv:PATH")
_DEFAULT_AMPLITUDE = TRAJECTORY_AMPLITUDE


def add_link_arguments(p: argparse.ArgumentParser) -> None:
    """``--robot``, ``--emulate``, ``--robot-model``, ``--fri-version``, ports, real-time
    options."""
    add_robot_model_argument(p)
    p.add_argument(
        "--robot",
        metavar="HOST[:PORT]",
        help="the robot controller's address (FRI port 30200 by default); 'emulator' = --emulate",
    )
    p.add_argument(
        "--emulate",
        action="store_true",
        help="run against an in-process lockstep emulator on 127.0.0.1 (ground truth reported)",
    )
    p.add_argument(
        "--fri-version",
        default=DEFAULT_FRI_VERSION,
        type=parse_version_option,
        help=f"FRI version of the robot controller ({DEFAULT_FRI_VERSION}, the version Sunrise.OS"
        " 1.16 ships; 2.5 or 2.7 for Sunrise.OS 2.x; auto: the robot's, read off its first valid"
        " message)",
    )
    p.add_argument(
        "--port",
        type=int,
        default=None,
        help="local UDP port (default: the robot's FRI port; + 1 for a robot on this machine,"
        " where lbrtrack emulate sends by default)",
    )
    p.add_argument("--bind", default="0.0.0.0", metavar="HOST", help="local address (0.0.0.0)")
    p.add_argument(
        "--connect-timeout",
        type=positive_float,
        default=30.0,
        help="s for the robot's first datagram, then to reach COMMANDING_ACTIVE (30)",
    )
    p.add_argument(
        "--fifo",
        type=int,
        metavar="PRIO",
        help="SCHED_FIFO priority 1-99 for the loop (--arm: its Python threads at PRIO - 1)",
    )
    p.add_argument("--cpu", type=int, action="append", help="pin the loop to this CPU")
    p.add_argument(
        "--torque-sign",
        type=float,
        choices=(1.0, -1.0),
        default=1.0,
        help="sign of FRI's measured torque against tau_J = K (theta_m - theta_l) (+1)",
    )
    p.add_argument(
        "--other-params",
        metavar="PRESET|FILE",
        help="A2-A7's parameters: an arm preset (iiwa14-a2a7, the default on a real robot) or"
        " an arm file ([arm.A2] ... [arm.A7]); --emulate default: the emulator's joints",
    )
    p.add_argument("--ideal", action="store_true", help="--emulate: joints without non-idealities")
    p.add_argument("--seed", type=seed_arg, default=0, help="--emulate: simulator seed")
    add_push_argument(p, "--emulate: ")


def add_watchdog_arguments(p: argparse.ArgumentParser) -> None:
    """``--saturation-time`` and ``--error-bound``: when the saturation watchdog ends
    commanding (:mod:`lbrtrack.control.runtime.watchdog`)."""
    p.add_argument(
        "--saturation-time",
        type=positive_float,
        default=0.05,
        metavar="S",
        help="s a command may stay at the torque or slew limit before commanding ends (0.05)",
    )
    p.add_argument(
        "--error-bound",
        type=positive_float,
        default=0.2,
        metavar="RAD",
        help="A1 link tracking error, rad, beyond which commanding ends and the run fails (0.2)",
    )


def watchdog_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~lbrtrack.control.runtime.watchdog.WatchdogConfig` of the command line."""
    from lbrtrack.control.runtime.watchdog import WatchdogConfig

    return WatchdogConfig(saturation_time=args.saturation_time, error_bound=args.error_bound)


def add_view_arguments(p: argparse.ArgumentParser) -> None:
    """``--view`` and ``--view-address``: the live view (Foxglove WebSocket, docs/logs.md)."""
    p.add_argument(
        "--view",
        action="store_true",
        help="stream the run to Foxglove (WebSocket; Open connection ws://HOST:PORT), fed at"
        " 20 Hz from the drained log rows, never from the 1 kHz loop",
    )
    p.add_argument(
        "--view-address",
        default="127.0.0.1:8765",
        metavar="HOST:PORT",
        help="where --view serves (127.0.0.1:8765; 0.0.0.0:PORT for the network)",
    )
    p.add_argument(
        "--view-wait",
        type=nonnegative_float,
        default=0.0,
        metavar="S",
        help="--view: wait up to S seconds for a viewer to subscribe before the run starts"
        " (default 0: start at once); an emulated run with --view is paced to the wall clock",
    )


def add_law_argument(p: argparse.ArgumentParser) -> None:
    """``--law FILE.py:CLASS``: your own control law (an ``OwnLaw``, docs/logs.md)."""
    p.add_argument(
        "--law",
        metavar="FILE.py:CLASS",
        help="run your own control law instead of --controller: CLASS, an OwnLaw subclass in"
        " FILE.py (lbrtrack.control.runtime.own, docs/logs.md), on the Python path with the"
        " same log, truth and summary",
    )


def law_from_args(args: argparse.Namespace) -> str | None:
    """Load and register ``--law`` (None without it); the controller name it runs under.
    ParameterError naming the file and class when it cannot."""
    spec_text = getattr(args, "law", None)
    if not spec_text:
        return None
    import importlib.util
    from pathlib import Path

    from lbrtrack.control.runtime.own import OwnLaw, register_law

    file, _, name = spec_text.rpartition(":")
    if not file or not name:
        raise ParameterError(f"--law {spec_text!r}: expected FILE.py:CLASS")
    path = Path(file)
    if not path.is_file():
        raise ParameterError(f"--law {spec_text!r}: no file {file}")
    spec = importlib.util.spec_from_file_location(f"lbrtrack_law_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ParameterError(f"--law {spec_text!r}: {file} is not a Python file")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's file: its error, named
        raise ParameterError(f"--law {spec_text!r}: {file} failed to load ({exc!r})") from None
    law = getattr(module, name, None)
    if not (isinstance(law, type) and issubclass(law, OwnLaw)):
        raise ParameterError(f"--law {spec_text!r}: {file} has no OwnLaw subclass {name!r}")
    controller = str(getattr(law, "name", name)) or name
    if controller == "own":
        controller = name
    register_law(controller, law)
    return controller


@contextlib.contextmanager
def view_from_args(args: argparse.Namespace) -> Iterator[Any]:
    """The started :class:`~lbrtrack.recording.view.LiveView` of ``--view`` (None without it),
    closed when the block ends; its address is printed on stderr."""
    if not args.view:
        yield None
        return
    from lbrtrack.live.client import LOG_EXTRA
    from lbrtrack.recording import REQUIRED_COLUMNS
    from lbrtrack.recording.view import LiveView, foxglove_layout_path, parse_view_address

    host, port = parse_view_address(args.view_address)
    robot_model = getattr(args, "robot_model", None) or "iiwa14"
    view = LiveView(REQUIRED_COLUMNS + LOG_EXTRA, host=host, port=port, robot_model=robot_model)
    view.start()
    print(
        f"live view: {view.url} (Foxglove: Open connection; layout {foxglove_layout_path()})",
        file=sys.stderr,
    )
    wait = float(getattr(args, "view_wait", 0.0))
    if wait > 0.0:
        print(f"live view: waiting up to {wait:g} s for a viewer ...", file=sys.stderr)
        found = view.wait_viewer(wait)
        said = "viewer connected" if found else "no viewer"
        print(f"live view: {said}, starting", file=sys.stderr)
    try:
        yield view
    finally:
        view.close()


def link_from_args(args: argparse.Namespace, command_delay_cycles: int = 50) -> LinkSettings:
    """The :class:`LinkSettings` of the command line (robot or in-process emulator, whose robot
    program starts commanding ``command_delay_cycles`` after MONITORING_READY)."""
    robot = args.robot
    if args.emulate:
        if robot is not None and not is_emulator(robot):
            raise ParameterError("--emulate and --robot HOST exclude each other")
        robot = None
    elif robot is None:
        raise ParameterError("give --robot HOST[:PORT] or --emulate")
    if robot is not None and not is_emulator(robot):
        parse_robot(robot)
    if args.connect_timeout <= 0 or not math.isfinite(args.connect_timeout):
        raise ParameterError("--connect-timeout must be > 0 s")
    emulator = harness = None
    pushes = pushes_from_args(getattr(args, "push", None))
    if pushes and not is_emulator(robot):
        raise ParameterError("--push needs --emulate (it pushes the emulated arm)")
    if is_emulator(robot):
        from lbrtrack.harness.emulated import EMULATED, default_emulator

        harness = EMULATED

        emulator = default_emulator(
            ideal=args.ideal,
            seed=args.seed,
            command_delay_cycles=command_delay_cycles,
            robot_model=args.robot_model,
            pushes=pushes,
        )
    from lbrtrack.fri.guard import robot_guard_limits
    from lbrtrack.model.robot import load_robot_model

    return LinkSettings(
        robot=robot,
        emulator=emulator,
        harness=harness,
        local_port=args.port,
        bind_host=args.bind,
        fri_version=args.fri_version,
        realtime=RealtimeOptions(
            fifo_priority=args.fifo, cpus=tuple(args.cpu) if args.cpu else None
        ),
        connect_timeout=args.connect_timeout,
        torque_sign=args.torque_sign,
        guard=robot_guard_limits(load_robot_model(args.robot_model)),
    )


def build_trajectory(args: argparse.Namespace):
    """The A1 trajectory of ``--trajectory`` (relative: it starts where A1 is)."""
    kind = args.trajectory
    if kind.startswith("csv:"):
        path = kind[4:]
        if not path:
            raise ParameterError("--trajectory csv:PATH needs a file")
        return load_csv_trajectory(Path(path))
    if kind not in _DEFAULT_AMPLITUDE:
        raise ParameterError(f"--trajectory {kind!r}: expected one of {list(TRAJECTORIES)}")
    amplitude = _DEFAULT_AMPLITUDE[kind] if args.amplitude is None else args.amplitude
    if kind == "accel-square":
        return check_trajectory_length(_accel_square(args, amplitude), "--half-period/--cycles")
    if kind == "sinusoid":
        return check_trajectory_length(_sinusoid(args, amplitude), "--frequency/--cycles")
    return check_trajectory_length(
        MinimumJerk(0.0, amplitude, args.move_time, start=args.start), "--move-time"
    )


def _accel_square(args: argparse.Namespace, amplitude: float) -> AccelSquareWave:
    return AccelSquareWave(
        amplitude,
        args.half_period,
        cycles=args.cycles,
        start=args.start,
        rise_time=args.rise_time,
    )


def _sinusoid(args: argparse.Namespace, amplitude: float) -> Sinusoid:
    return Sinusoid(
        amplitude,
        args.frequency,
        phase=-0.5 * math.pi,
        offset=amplitude,
        start=args.start,
        duration=args.cycles / args.frequency,
    )


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run a controller on the robot (or emulator) through FRI")
    p.add_argument(
        "--controller",
        choices=(*CONTROLLER_NAMES, POSITION_MODE),
        default="fsf",
        help="a tracking controller (torque mode) or the built-in position mode (fsf)",
    )
    p.add_argument(
        "--trajectory",
        default="accel-square",
        metavar="|".join(TRAJECTORIES),
        help="A1's desired motion, relative to where it is at the start (accel-square)",
    )
    p.add_argument(
        "--amplitude",
        type=float,
        default=None,
        help="accel-square rad/s^2 (1.2); sinusoid rad (0.2); minimum-jerk move rad (0.5)",
    )
    p.add_argument("--half-period", type=half_period, default=0.5, help="accel-square, s (0.5)")
    p.add_argument(
        "--cycles",
        type=bounded_int(100_000, "the trajectory is tabulated"),
        default=1,
        help="accel-square / sinusoid periods (1)",
    )
    p.add_argument("--rise-time", type=float, default=0.0, help="accel-square corner ramp, s")
    p.add_argument("--frequency", type=positive_float, default=0.5, help="sinusoid, Hz (0.5)")
    p.add_argument("--move-time", type=positive_float, default=2.0, help="minimum-jerk, s (2)")
    p.add_argument(
        "--start", type=nonnegative_float, default=0.2, help="s of rest before the motion (0.2)"
    )
    p.add_argument(
        "--duration",
        type=run_duration,
        default=None,
        help="s of COMMANDING_ACTIVE, at most 3600 (default: the trajectory + 0.5 s)",
    )
    add_log_argument(p)
    p.add_argument(
        "--quiet", action="store_true", help="no status line (shown only when stderr is a terminal)"
    )
    add_view_arguments(p)
    add_law_argument(p)
    add_link_arguments(p)
    add_watchdog_arguments(p)
    add_params_argument(p)
    add_design_arguments(p)
    add_feedforward_arguments(p)
    add_ripple_argument(p)
    add_progress_argument(p)
    add_json_argument(p)
    p.set_defaults(func=run)


class ProgressStatus:
    """The ``status`` callback of a run with ``--progress``: keeps the client's commanding time
    (s, read by the progress line's thread as the done fraction of ``planned_s``) and passes
    the call on to the status printer, if any."""

    def __init__(self, printer: Any, planned_s: float) -> None:
        self.printer = printer
        self.planned_s = planned_s
        self.elapsed = 0.0

    def __call__(self, client: Any, session: Any) -> None:
        self.elapsed = float(client.elapsed)
        if self.printer is not None:
            self.printer(client, session)

    def fraction(self) -> float:
        """Done fraction of the planned commanding time (0 before commanding starts)."""
        return min(self.elapsed / self.planned_s, 1.0) if self.planned_s > 0 else 0.0


def run_progress(
    args: argparse.Namespace, label: str, printer: Any, planned_s: float
) -> tuple[ProgressLine, Any]:
    """The progress line of ``run``/``track`` and the status callback to hand to the session.

    The status line (a terminal, not ``--quiet``) already shows the time left; the progress
    line is written with ``--progress`` when that line is off (stderr redirected, or an
    emulated ``run``), on stderr like every command's progress line."""
    enabled = bool(getattr(args, "progress", False)) and printer is None
    if not enabled:
        return ProgressLine(label, enabled=False), printer
    status = ProgressStatus(printer, planned_s)
    return ProgressLine(label, enabled=True, fraction=status.fraction), status


def session_design(
    args: argparse.Namespace,
) -> tuple[ParamFile, FSFDesign | None, dict[str, object]]:
    """The ``--params`` file, the FSF design A1 runs with (``--poles-hz`` or ``[design]``) and
    the controller options of the other FSF placements.

    A design is used by ``fsf`` and ``model-based``; ``--poles-hz`` with another controller is
    an error. ``fsf-aggressive`` (its own pole set) and A2-A7 are placed with
    ``--design-model`` and ``--design-cutoff-hz``.
    """
    source = resolve_param_file(args.params)
    options = design_options(args)
    controller_options: dict[str, object] = {
        "design_model": options["model"],
        "design_cutoff_hz": options["derivative_cutoff_hz"],
        **feedforward_options(args),
        "design_method": options["method"],
    }
    if args.controller not in DESIGN_CONTROLLERS:
        if args.poles_hz:
            raise ParameterError(
                f"--poles-hz applies to {list(DESIGN_CONTROLLERS)}, not to --controller"
                f" {args.controller}"
            )
        return source, None, controller_options
    return source, design_from_args(args, source), controller_options


def _resync_detail(summary: SessionSummary) -> str:
    """`` (session start 1, entering commanding 1, after gaps 0)``."""
    r = summary.resync_reasons
    return f" (session start {r.start}, entering commanding {r.commanding}, after gaps {r.gaps})"


def _error_text(e: ErrorStats | None, scale: float = 1e3, unit: str = "mrad") -> str:
    """``max ... , RMS ...`` of an error in ``unit`` (``scale`` from SI), ``-`` without one."""
    if e is None or e.max is None or e.rms is None:
        return "-"
    return f"max {e.max * scale:.3f} {unit}, RMS {e.rms * scale:.3f} {unit}"


def print_summary(summary: SessionSummary, out: TextIO | None = None) -> None:
    """The human-readable summary of a session (on ``out``, default stdout)."""
    out = sys.stdout if out is None else out
    print(f"ended: {summary.ended_text} after {summary.wall_s:.1f} s wall", file=out)
    if str(summary.fri_version or "").startswith("auto"):
        print(f"FRI version {summary.fri_version} (detected)", file=out)
    print(
        f"cycles {summary.cycles} (active {summary.active_cycles},"
        f" {summary.active_s:.2f} s), late {summary.late}"
        f" ({summary.late_fraction * 100:.3f} %), missed {summary.missed},"
        f" resyncs {summary.resyncs}{_resync_detail(summary)}, re-anchors {summary.anchors}",
        file=out,
    )
    quality = ", ".join(f"{k} {v}" for k, v in summary.quality_seen.items())
    print(f"quality seen: {quality}", file=out)
    p50, p99 = summary.response_p50_s, summary.response_p99_s
    if p50 is not None and p99 is not None:
        print(f"response: p50 {p50 * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms", file=out)
    est = _error_text(summary.tracking_error_est)
    print(f"link error (des - estimate, eq. 3): {est}", file=out)
    truth = summary.truth
    if truth is not None:
        print(f"link error (des - TRUE, emulator): {_error_text(truth.tracking_error)}", file=out)
        if truth.tip_error_m is not None:
            print(f"tip error (TRUE): {_error_text(truth.tip_error_m, 1e3, 'mm')}", file=out)
    if summary.a1 is not None:
        _print_a1(summary.a1, out)
    print(f"peak tau_d: {summary.peak_tau_d:.2f} N m", file=out)
    faults = summary.faults + [f"A2-A7: {f}" for f in summary.faults_other_joints]
    print(f"faults: {', '.join(faults) if faults else 'none'}", file=out)
    e = summary.emulator
    if e is not None:
        print(
            f"emulator: commands applied {e.commands_applied}, lost {e.lost_cycles},"
            f" rejected {e.rejected}, safety stops {e.safety_stops}",
            file=out,
        )
    t = summary.target
    if t is not None:
        share = ", ".join(f"{k} {v * 100:.1f} %" for k, v in summary.target_status_share.items())
        print(f"target: last status: {t.status}; active time by status: {share}", file=out)
        lat = t.latency or {}
        if lat.get("median") is not None and math.isfinite(lat["median"]):
            print(f"target latency: median {lat['median'] * 1e3:.1f} ms", file=out)
    if summary.log is not None:
        print(f"log: {summary.log}", file=out)
    if summary.target_stream is not None:
        print(f"target stream: {summary.target_stream}", file=out)


def _print_a1(a1: A1Figures, out: TextIO) -> None:
    """A1's gains, design, sampled loop and ripple compensation (those it ran with)."""
    if a1.gains:
        gains = ", ".join(f"{k} {v:.6g}" for k, v in a1.gains.items())
        print(f"A1 gains: {gains}", file=out)
    if a1.design:
        print(f"A1 design: {a1.design['name']}, poles {a1.design['poles_hz']} Hz", file=out)
    if a1.sampled_loop:
        loop = a1.sampled_loop
        poles = ", ".join(f"{p['hz']:.1f}/{p['zeta']:.2f}" for p in loop["sampled_poles_hz"])
        print(
            f"A1 sampled loop (1 kHz, delay 1): gain margin {loop['gain_margin_db']:.2f} dB,"
            f" phase margin {loop['phase_margin_deg']:.1f} deg, delay margin"
            f" {loop['delay_margin_samples']:.2f} samples; poles {poles} Hz/zeta",
            file=out,
        )
    if a1.ripple_compensation != "none" and a1.ripple is not None:
        r = a1.ripple
        print(
            f"A1 ripple compensation: {a1.ripple_compensation} (period {r['period']:.6g}"
            f" rad, harmonics {r['harmonics']})",
            file=out,
        )


def finish_session(
    command: str,
    summary: SessionSummary,
    failures: Sequence[str],
    *,
    as_json: bool,
    printer: Callable[[SessionSummary], None],
) -> int:
    """:func:`~lbrtrack.cli.common.finish` of a session: its JSON written from the typed
    ``summary`` (:meth:`SessionSummary.as_dict`), or ``printer(summary)``.

    Parameters
    ----------
    command : str
        The command's name (``run``, ``track``).
    summary : SessionSummary
        The session's figures.
    failures : sequence of str
        Why it did not complete (empty: it did).
    as_json : bool
        Print the JSON object instead.
    printer : callable
        The human-readable summary.
    """
    return finish(
        command, summary.as_dict(), failures, as_json=as_json, printer=lambda _: printer(summary)
    )


#: The settings' and the trajectories' fields that ``run`` and ``track`` options set.
OPTION_OF_FIELD = {
    "controller": "--controller",
    "duration": "--duration",
    "params": "--params",
    "other_params": "--other-params",
    "ripple": "--ripple-compensation",
    "ripple_compensation": "--ripple-compensation",
    "log_path": "--log",
    "amplitude": "--amplitude",
    "end_pos": "--amplitude",
    "half_period": "--half-period",
    "cycles": "--cycles",
    "rise_time": "--rise-time",
    "frequency_hz": "--frequency",
    "move_time": "--move-time",
    "start": "--start",
}


@naming_options(OPTION_OF_FIELD)
def run(args: argparse.Namespace) -> int:
    from lbrtrack.live.session import run_tracking_session
    from lbrtrack.live.status import status_printer

    link = link_from_args(args)
    trajectory = build_trajectory(args)
    check_trajectory_limits(trajectory, A1_LIMITS)
    source, design, controller_options = session_design(args)
    law = law_from_args(args)  # --law: the user's law, on the Python path
    controller = law or args.controller
    planned_s = planned_duration(args, trajectory)
    printer = status_printer(args.quiet or link.emulated, planned_s=planned_s)
    line, status = run_progress(args, "run", printer, planned_s)
    with contextlib.ExitStack() as stack:
        view = stack.enter_context(view_from_args(args))
        if printer is not None:
            stack.callback(printer.close)
        stack.enter_context(line)
        result = run_tracking_session(
            controller,
            trajectory,
            link=link,
            params=source.joint,
            other_params=args.other_params,
            design=None if law else design,
            controller_options=None if is_position_mode(args.controller) else controller_options,
            friction=source.friction,
            ripple=ripple_from_args(args, source),
            ripple_compensation=args.ripple_compensation,
            duration=args.duration,
            log_path=args.log,
            status=status,
            view=view,
            watchdog=watchdog_from_args(args),
            pace=True if view is not None and link.emulated else None,  # watchable
            native=False if law else None,
        )
    summary = replace(result.summary, trajectory=trajectory.describe(), controller=controller)
    failures = session_failures(summary, planned_s=planned_s)
    return finish_session("run", summary, failures, as_json=args.json, printer=print_summary)


def planned_duration(args: argparse.Namespace, trajectory: Trajectory) -> float:
    """Seconds of COMMANDING_ACTIVE the run needs: ``--duration`` or the trajectory + settle."""
    if args.duration is not None:
        return float(args.duration)
    return float(trajectory.duration) + RunSettings.settle
