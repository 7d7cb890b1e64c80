"""``lbrtrack track``: A1 follows a tracked hand through FRI.

``lbrtrack track --robot HOST[:PORT] --source natnet:SERVER|udp:PORT|csv:PATH|synthetic[:SEED]
[--body NAME] --controller fsf [--duration S] [--log FILE]``: source -> A1 pointing map ->
conditioner in a background thread -> latest target read by the 1 kHz loop without waiting.
A status line on stderr (about 5 per second) shows cycle timing, connection quality, tracking
error and the target's status; the log (CSV) and the target stream (``FILE.targets.csv``)
keep the whole session. ``--emulate`` runs against an in-process emulator (lockstep, paced to
the wall clock) and adds the true link and tip errors (``docs/live.md``).

``--arm``: all seven joints follow, the flange at ``--offset`` from the hand with its
orientation held, through the arm's differential inverse kinematics (``docs/arm.md``); with
``--emulate`` the emulated arm is the coupled rigid-body one (``--payload-mass``,
``--load-error``) and ``--lockstep-targets`` makes the run deterministic.
"""

from __future__ import annotations

import argparse
import contextlib
from dataclasses import replace
from pathlib import Path

from lbrtrack.cli.common import (
    add_acceleration_feedforward_argument,
    add_json_argument,
    add_log_argument,
    add_params_argument,
    add_payload_arguments,
    add_progress_argument,
    add_schedule_argument,
    finite_float,
    naming_options,
    positive_float,
    run_duration,
)
from lbrtrack.cli.designargs import add_design_arguments
from lbrtrack.cli.feedforwardargs import (
    LIVE_TARGET_FEEDFORWARD,
    add_feedforward_arguments,
    feedforward_options,
)
from lbrtrack.cli.rippleargs import add_ripple_argument, ripple_from_args
from lbrtrack.cli.run import (
    OPTION_OF_FIELD,
    add_law_argument,
    add_link_arguments,
    add_view_arguments,
    add_watchdog_arguments,
    finish_session,
    law_from_args,
    link_from_args,
    print_summary,
    run_progress,
    session_design,
    view_from_args,
    watchdog_from_args,
)
from lbrtrack.control.runtime import CONTROLLER_NAMES
from lbrtrack.core.modes import POSITION_MODE, is_position_mode
from lbrtrack.errors import ParameterError
from lbrtrack.harness.emulated import LIVE_COMMAND_DELAY_CYCLES
from lbrtrack.live.result import SessionSummary
from lbrtrack.live.verdict import session_failures, target_failures

__all__ = [
    "register",
    "run",
]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("track", help="make A1 follow a tracked hand through FRI")
    p.add_argument(
        "--source",
        default="synthetic:0",
        metavar="natnet:SERVER|vicon:HOST|qualisys:HOST|udp:PORT|csv:PATH|synthetic[:SEED]",
        help="the tracker (docs/targets.md; vicon/qualisys/mocap:TYPE need lbrtrack[mocap]);"
        " default synthetic:0",
    )
    p.add_argument(
        "--body", help="rigid body: NatNet name or id, Vicon/Qualisys name (UDP: body id)"
    )
    p.add_argument(
        "--allow",
        metavar="HOST[:PORT]",
        help="udp: accept datagrams only from this sender (others are dropped and counted)",
    )
    p.add_argument(
        "--controller",
        choices=(*CONTROLLER_NAMES, POSITION_MODE),
        default="fsf",
        help="a tracking controller (torque mode) or the built-in position mode (fsf)",
    )
    p.add_argument(
        "--duration", type=run_duration, default=20.0, help="s of tracking, at most 3600 (20)"
    )
    add_log_argument(p)
    p.add_argument(
        "--targets",
        type=Path,
        metavar="FILE",
        help="write the target stream here (default: FILE.targets.csv next to --log)",
    )
    p.add_argument(
        "--tip-radius", type=positive_float, default=0.8, help="tip distance from A1, m (0.8)"
    )
    p.add_argument(
        "--latency", type=float, default=0.012, help="synthetic/CSV source latency, s (0.012)"
    )
    p.add_argument(
        "--local", default="0.0.0.0", help="this machine's address on the tracker network"
    )
    p.add_argument(
        "--quiet", action="store_true", help="no status line (shown only when stderr is a terminal)"
    )
    arm = p.add_argument_group("whole arm")
    arm.add_argument(
        "--arm",
        action="store_true",
        help="all seven joints follow: the flange at --offset from the hand, orientation held"
        " (differential IK)",
    )
    arm.add_argument(
        "--offset",
        type=finite_float,
        nargs=3,
        default=(0.0, 0.0, 0.10),
        metavar=("X", "Y", "Z"),
        help="the flange's place relative to the hand, robot base frame, m (0 0 0.10)",
    )
    add_payload_arguments(arm, "--arm")
    add_schedule_argument(arm)
    add_acceleration_feedforward_argument(arm)
    arm.add_argument(
        "--lockstep-targets",
        action="store_true",
        help="drive the synthetic hand and the IK from the loop on the robot clock"
        " (--emulate: deterministic, not paced)",
    )
    add_view_arguments(p)
    add_law_argument(p)
    add_progress_argument(p)
    add_link_arguments(p)
    add_watchdog_arguments(p)
    add_params_argument(p)
    add_design_arguments(p)
    add_feedforward_arguments(p, default=LIVE_TARGET_FEEDFORWARD)
    add_ripple_argument(p)
    add_json_argument(p)
    p.set_defaults(func=run)


def _target_source(args: argparse.Namespace) -> object:
    """The ``--source`` spec, or the UDP source opened here when ``--allow`` binds a sender."""
    if args.allow is None:
        return args.source
    from lbrtrack.targets.sources.factory import open_source

    return open_source(args.source, body=args.body, local=args.local, allowed_sender=args.allow)


@naming_options(
    {
        **OPTION_OF_FIELD,
        "latency": "--latency",
        "local": "--local",
        "body": "--body",
        "source": "--source",
        "stream_path": "--targets",
    }
)
def run(args: argparse.Namespace) -> int:
    from lbrtrack.live.session import TargetSettings, run_tracking_session
    from lbrtrack.live.status import status_printer
    from lbrtrack.targets import A1PointingMapping

    if not args.duration > 0:
        raise ParameterError("--duration must be > 0 s")
    if args.source.partition(":")[0].strip().lower() in ("synthetic", "synthetic3d"):
        from lbrtrack.targets.sources.factory import synthetic_seed

        synthetic_seed(args.source)
    if args.arm:
        return _run_arm(args)
    link = link_from_args(args, command_delay_cycles=LIVE_COMMAND_DELAY_CYCLES)
    source, design, controller_options = session_design(args)
    law = law_from_args(args)  # --law: the user's law, on the Python path
    mapping = A1PointingMapping(tip_radius=args.tip_radius)
    settings = TargetSettings(
        source=_target_source(args),
        body=args.body,
        mapping=mapping,
        latency=args.latency,
        local=args.local,
    )
    printer = status_printer(args.quiet, tip_radius=args.tip_radius, planned_s=args.duration)
    line, status = run_progress(args, "track", printer, args.duration)
    with contextlib.ExitStack() as stack:
        view = stack.enter_context(view_from_args(args))
        if printer is not None:
            stack.callback(printer.close)
        stack.enter_context(line)
        result = run_tracking_session(
            law or args.controller,
            settings,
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
            stream_path=args.targets,
            status=status,
            view=view,
            watchdog=watchdog_from_args(args),
            native=False if law else None,
        )
    summary = replace(result.summary, controller=law or args.controller, source=args.source)
    failures = [
        *session_failures(summary, planned_s=float(args.duration)),
        *target_failures(summary),
    ]
    return finish_session("track", summary, failures, as_json=args.json, printer=print_summary)


def _run_arm(args: argparse.Namespace) -> int:
    """``track --arm``: seven joints follow the hand through the arm's differential IK."""
    from lbrtrack.model.rigid import require_pinocchio

    require_pinocchio("track --arm")
    from lbrtrack.live.arm_session import ArmTargetSettings, arm_conditioning, run_arm_session
    from lbrtrack.live.settings import RunSettings, TargetSettings

    if args.poles_hz or args.params != "paper-a1":
        raise ParameterError("--arm places each joint's gains on M(q): no --poles-hz/--params")
    if getattr(args, "law", None):
        raise ParameterError("--law runs in the A1 sessions (run, track), not with --arm")
    link = link_from_args(args, command_delay_cycles=LIVE_COMMAND_DELAY_CYCLES)
    if args.lockstep_targets and not link.emulated:
        raise ParameterError("--lockstep-targets needs --emulate")
    source = args.source
    if source.split(":")[0] == "synthetic":
        source = "synthetic3d" + source[len("synthetic") :]
    arm = ArmTargetSettings(
        robot_model=args.robot_model,
        conditioning=arm_conditioning(
            args.controller, args.acceleration_feedforward, offset=tuple(args.offset)
        ),
        payload_mass=args.payload_mass,
        payload_com=tuple(args.payload_com),
        load_error=args.load_error,
        schedule=args.schedule,
        lockstep=args.lockstep_targets,
    )
    from lbrtrack.live.status import status_printer

    printer = status_printer(args.quiet, tip_radius=args.tip_radius, planned_s=args.duration)
    line, status = run_progress(args, "track --arm", printer, args.duration)
    with contextlib.ExitStack() as stack:
        view = stack.enter_context(view_from_args(args))
        if printer is not None:
            stack.callback(printer.close)
        stack.enter_context(line)
        settings = RunSettings(
            args.controller,
            TargetSettings(source=source, body=args.body, latency=args.latency, local=args.local),
            link=link,
            other_params=args.other_params,
            duration=args.duration,
            log_path=args.log,
            stream_path=args.targets,
            view=view,
            pace=True if view is not None and link.emulated else None,  # --view: paced
            watchdog=watchdog_from_args(args),
            native=None,  # the native loop when built; LBRTRACK_PYTHON_PATH=1: the Python path
            controller_options=feedforward_options(args) or None,
        )
        result = run_arm_session(settings, arm, status=status)
    summary = replace(result.summary, controller=args.controller, source=source)
    failures = session_failures(summary, planned_s=float(args.duration))
    return finish_session("track", summary, failures, as_json=args.json, printer=_print_arm)


def _print_arm(summary: SessionSummary) -> None:
    """The human-readable summary of ``track --arm``."""
    print(f"{summary.controller}: {summary.ended_text}, {summary.active_s:.2f} s tracked")
    arm = summary.arm
    if arm is None:
        print("the arm never reached COMMANDING_ACTIVE: no flange figures")
        return
    if not arm.max_flange_target_m >= 0.0:  # NaN: no row after the settling time
        print("no flange figures: commanding ended within the settling time")
        return
    if arm.hand is not None:
        print(
            f"flange vs hand offset point: max {1e3 * arm.hand.max_flange_m:.2f} mm,"
            f" RMS {1e3 * arm.hand.rms_flange_m:.2f} mm"
        )
    print(
        f"flange vs its target: max {1e3 * arm.max_flange_target_m:.2f} mm,"
        f" RMS {1e3 * arm.rms_flange_target_m:.2f} mm;"
        f" limited {100 * arm.limited_share:.1f} %"
    )
