"""``lbrtrack emulate``: run the FRI robot emulator (docs/emulator.md).

The emulator binds the FRI port and sends monitoring messages to the client every send period;
on exit (``--duration``, ``--max-cycles`` or Ctrl-C) it prints its statistics: cycles per session
state, connection quality, replies on time / late / lost, rejected and malformed datagrams, and
the response-time distribution measured on its side.
"""

from __future__ import annotations

import argparse
from typing import Any

from lbrtrack.cli.common import (
    add_json_argument,
    add_output_argument,
    add_payload_arguments,
    add_progress_argument,
    add_push_argument,
    add_robot_model_argument,
    finish,
    finite_float,
    nonnegative_float,
    positive_float,
    progress,
    pushes_from_args,
    seed_arg,
)
from lbrtrack.emulator import (
    ArmConfig,
    Emulator,
    EmulatorConfig,
    FaultConfig,
    FaultSpec,
    default_joint_configs,
)
from lbrtrack.emulator.config import robot_arm_limits
from lbrtrack.errors import ParameterError
from lbrtrack.fri.address import LOOPBACK_HOSTS, default_client_port, parse_address
from lbrtrack.fri.rt import RealtimeOptions
from lbrtrack.fri.schema import DEFAULT_FRI_VERSION

__all__ = [
    "DISTRIBUTION_EDGES_S",
    "MAX_TRACE_ROWS",
    "build_config",
    "print_report",
    "register",
    "report",
    "run",
]

#: Most rows ``--trace-capacity`` may preallocate (10 h at 1 kHz, 2.9 GB).
MAX_TRACE_ROWS = 36_000_000
#: Edges of the printed response-time distribution, s.
DISTRIBUTION_EDGES_S = (0.0, 50e-6, 100e-6, 200e-6, 500e-6, 1e-3, 2e-3, 5e-3, 10e-3)


def build_config(args: argparse.Namespace) -> EmulatorConfig:
    """The :class:`EmulatorConfig` the command-line arguments describe."""
    _check_options(args)
    host, client_port = parse_address(args.client, None, "--client")
    loopback = host in LOOPBACK_HOSTS and args.bind in ("0.0.0.0", "127.0.0.1", host)
    if loopback and client_port is None and args.port != 0:
        client_port = default_client_port(host, args.port)
    if loopback and client_port == args.port:
        other = default_client_port(host, args.port)
        raise ParameterError(
            f"--client {args.client}: a client on this machine cannot share the emulator's port"
            f" {args.port}; give it another one, e.g. --client 127.0.0.1:{other}"
        )
    spec = FaultSpec(
        drop=args.drop,
        delay=args.delay,
        duplicate=args.duplicate,
        reorder=args.reorder,
        delay_cycles=args.delay_cycles,
    )
    none = FaultSpec()
    faults = FaultConfig(
        to_client=spec if args.fault_direction in ("to_client", "both") else none,
        from_client=spec if args.fault_direction in ("from_client", "both") else none,
        restart_at_cycles=tuple(args.restart_at or ()),
        seed=args.seed,
    )
    arm = ArmConfig(
        joints=default_joint_configs(ideal=args.ideal),
        mode=args.mode,
        max_position_offset=args.max_position_offset,
        seed=args.seed,
        load_torque_error=_per_joint(args.load_torque_error, "--load-torque-error"),
        measured_torque_sign=args.measured_torque_sign,
        initial_position=_per_joint(args.start_pose, "--start-pose"),
        dynamics=args.arm_dynamics,
        **robot_arm_limits(args.robot_model),  # type: ignore[arg-type]
        payload_mass=args.payload_mass,
        payload_com=tuple(args.payload_com),
        load_error=args.load_error,
    )
    try:
        return _emulator_config(args, host, client_port, faults, arm)
    except ParameterError as exc:
        raise ParameterError(_option_message(str(exc))) from None


#: The option of each :class:`EmulatorConfig` field, for error messages.
_OPTIONS = {
    "port": "--port",
    "client_port": "--client",
    "send_period_ms": "--send-period",
    "receive_multiplier": "--receive-multiplier",
    "lockstep_timeout_s": "--lockstep-timeout",
    "lockstep_silence_s": "--lockstep-silence",
    "spin_s": "--spin-us",
    "command_delay_cycles": "--command-delay",
    "motion_cycles": "--motion-cycles",
    "max_cycles": "--max-cycles",
    "duration_s": "--duration",
    "trace_joint": "--trace-joint",
    "trace_capacity": "--trace-capacity",
}


def _option_message(message: str) -> str:
    """An :class:`EmulatorConfig` message in the command line's words: the option, not the
    class and field (``EmulatorConfig: 'spin_s' must ...`` -> ``--spin-us: must ...``)."""
    import re

    match = re.match(r"EmulatorConfig: (?:the )?'(\w+)' (.*)", message)
    if match and match.group(1) in _OPTIONS:
        return f"{_OPTIONS[match.group(1)]}: {match.group(2)}"
    return message.removeprefix("EmulatorConfig: ")


def _emulator_config(
    args: argparse.Namespace,
    host: str,
    client_port: int | None,
    faults: FaultConfig,
    arm: ArmConfig,
) -> EmulatorConfig:
    return EmulatorConfig(
        port=args.port,
        bind_host=args.bind,
        client_host=host,
        client_port=client_port,
        accept_any_sender=args.accept_any_sender,
        fri_version=args.fri_version,
        send_period_ms=args.send_period,
        receive_multiplier=args.receive_multiplier,
        clock="lockstep" if args.lockstep else "realtime",
        lockstep_timeout_s=args.lockstep_timeout,
        lockstep_silence_s=args.lockstep_silence if args.lockstep_silence > 0 else None,
        spin_s=args.spin_us * 1e-6,
        arm=arm,
        auto_command=not args.monitor_only,
        command_delay_cycles=args.command_delay,
        motion_cycles=args.motion_cycles,
        rearm=args.rearm,
        max_cycles=args.max_cycles,
        duration_s=args.duration,
        faults=faults,
        trace_joint=None if args.output is None else args.trace_joint - 1,
        trace_capacity=args.trace_capacity,
        realtime=RealtimeOptions(
            fifo_priority=args.fifo, cpus=tuple(args.cpu) if args.cpu else None, hold_gc=True
        ),
        pushes=pushes_from_args(args.push),
    )


def _check_options(args: argparse.Namespace) -> None:
    """Refuse option values the emulator cannot run with, naming the option."""
    from lbrtrack.emulator.config import SEND_PERIODS_MS
    from lbrtrack.fri.schema import FriVersion

    try:
        FriVersion.parse(args.fri_version)
    except ParameterError as exc:
        raise ParameterError(f"--fri-version: {exc}") from None
    if args.send_period not in SEND_PERIODS_MS:
        periods = ", ".join(str(p) for p in SEND_PERIODS_MS)
        raise ParameterError(f"--send-period must be one of {periods} ms, got {args.send_period}")
    if args.trace_capacity > MAX_TRACE_ROWS:
        raise ParameterError(
            f"--trace-capacity must be at most {MAX_TRACE_ROWS} rows (10 h at 1 kHz, preallocated),"
            f" got {args.trace_capacity}"
        )
    if not 0 <= args.port <= 65535:
        raise ParameterError(f"--port must be in 0..65535 (0: any free port), got {args.port}")


def report(emu: Emulator, fri_version: str | None = None) -> dict[str, Any]:
    """Configuration summary, statistics and final arm state of a finished run.

    ``fri_version`` is the version name as the user gave it (``1.16``); the configuration keeps
    only its wire format (``1.14``, shared by 1.14-1.16), reported as ``wire_format``.
    """
    cfg = emu.config
    stats = emu.stats.as_dict(cfg.period_s)
    stats["response_time"]["distribution"] = [
        {"from_s": lo, "to_s": hi, "count": n}
        for lo, hi, n in emu.stats.response.distribution(DISTRIBUTION_EDGES_S)
    ]
    return {
        "config": {
            "address": list(emu.address),
            "client": list(cfg.client_address),
            "fri_version": fri_version or cfg.fri_version.value,  # type: ignore[union-attr]
            "wire_format": cfg.fri_version.value,  # type: ignore[union-attr]
            "send_period_s": cfg.period_s,
            "clock": cfg.clock,
            "mode": cfg.arm.mode,
            "arm_dynamics": cfg.arm.dynamics,
            "robot_model": cfg.arm.robot_model,
            "load_error": cfg.arm.load_error,
            "pushes": [_push_dict(p) for p in cfg.pushes.pushes],
        },
        "stats": stats,
        "overruns": emu.clock.overruns,
        "realtime": emu.realtime_report.as_dict() if emu.realtime_report else None,
        "final_state": emu.state.name,
        "ended": emu.end_reason,
        "measured_position": list(emu.arm.measured_position),
        "measured_torque": list(emu.arm.measured_torque),
        "simulated_time_s": emu.arm.t,
    }


def _push_dict(push: Any) -> dict[str, Any]:
    """One push of the report: N m, s, s, joint 1-7."""
    return {
        "torque_nm": push.torque,
        "start_s": push.start,
        "duration_s": push.duration,
        "joint": push.joint + 1,
    }


def _counts(counts: dict[str, Any]) -> str:
    """``{"GOOD": 3, "POOR": 0}`` as ``GOOD 3`` (zero counts left out; ``none`` when empty)."""
    shown = [f"{k} {v}" for k, v in counts.items() if v]
    return ", ".join(shown) if shown else "none"


def print_report(rep: dict[str, Any]) -> None:
    """Human-readable form of :func:`report`."""
    c = rep["config"]
    s = rep["stats"]
    r = s["response_time"]
    print(
        f"FRI {c['fri_version']} (wire format {c['wire_format']}) emulator on"
        f" {c['address'][0]}:{c['address'][1]} -> "
        f"{c['client'][0]}:{c['client'][1]}, {c['send_period_s'] * 1e3:g} ms, {c['clock']},"
        f" {c['mode']} mode"
    )
    print(
        f"cycles {s['cycles']}  sent {s['monitoring_sent']}  received {s['received']}  "
        f"on time {s['replies_on_time']}  late {s['late_replies']}  lost {s['lost_cycles']}"
        f" ({s['lost_after_last_reply']} after the client's last reply)  "
        f"late fraction {s['late_fraction'] * 100:.4f} %"
    )
    print(
        f"unanswered before the client's first reply {s['warmup_cycles']} (warm-up: not late,"
        " not lost)"
    )
    print(
        f"malformed {s['malformed']}  rejected {s['rejected']} ({_counts(s['rejected_reasons'])})  "
        f"stale {s['stale']}  foreign {s['foreign_datagrams']}  safety stops {s['safety_stops']}"
        f"  restarts {s['restarts']}  overruns {rep['overruns']}"
    )
    for push in c.get("pushes", ()):
        print(
            f"push: {push['torque_nm']:g} N m on A{push['joint']} from {push['start_s']:g} s for"
            f" {push['duration_s']:g} s"
        )
    print(f"cycles per state: {_counts(s['state_cycles'])}")
    print(f"cycles per quality: {_counts(s['quality_cycles'])}")
    if s["faults"]:
        faults = s["faults"]
        print(f"faults injected: {_counts(faults) if isinstance(faults, dict) else faults}")
    print(
        f"response time: n {r['count']}  mean {r['mean_s'] * 1e6:.1f} us  p50 "
        f"{r['p50_s'] * 1e6:.0f} us  p99 {r['p99_s'] * 1e6:.0f} us  p99.9 {r['p999_s'] * 1e6:.0f}"
        f" us  max {r['max_s'] * 1e6:.0f} us"
    )
    w = s["cycle_cost"]
    print(
        f"own cost per cycle ({c['arm_dynamics']} {c['robot_model']} arm): mean"
        f" {w['mean_s'] * 1e6:.1f} us  p50 {w['p50_s'] * 1e6:.0f} us  p99 {w['p99_s'] * 1e6:.0f}"
        f" us  max {w['max_s'] * 1e6:.0f} us"
    )
    for row in r["distribution"]:
        hi = "inf" if row["to_s"] == float("inf") else f"{row['to_s'] * 1e6:.0f}"
        print(f"  {row['from_s'] * 1e6:6.0f} .. {hi:>6} us: {row['count']}")
    print("transitions:")
    for t in s["transitions"]:
        stop = "  [safety stop]" if t["safety_stop"] else ""
        print(f"  cycle {t['cycle']:8d}: {t['from']} -> {t['to']} ({t['reason']}){stop}")
    print(
        f"final state {rep['final_state']} after {rep['simulated_time_s']:.3f} s simulated"
        f" (ended: {rep['ended']})"
    )


def run(args: argparse.Namespace) -> int:
    """Run the emulator until its limit or Ctrl-C, then report."""
    emu = Emulator(build_config(args))
    if not args.json:
        print("emulating an LBR iiwa on the FRI port; Ctrl-C to stop", flush=True)
    with progress(args, "emulate", fraction=_fraction(emu), expected_s=args.duration):
        emu.run()
    rep = report(emu, args.fri_version)
    if args.output is not None and emu.trace is not None:
        emu.trace.save(
            args.output,
            metadata={
                "source": "lbrtrack emulate (ground truth)",
                "joint": f"A{args.trace_joint}",
                "send_period_s": str(emu.config.period_s),
                "mode": emu.config.arm.mode,
            },
        )
        rep["trace"] = {"file": args.output, "rows": emu.trace.count, "dropped": emu.trace.dropped}
    failures = []
    if rep.get("trace", {}).get("dropped"):
        failures.append(
            f"the ground-truth log {args.output} is incomplete: {rep['trace']['dropped']} rows"
            f" past --trace-capacity {args.trace_capacity} were dropped"
        )
    return finish("emulate", rep, failures, as_json=args.json, printer=print_report)


def _per_joint(values: list[float], option: str) -> tuple[float, ...]:
    """One value for every joint, or seven (A1..A7)."""
    if len(values) == 1:
        return (values[0],) * 7
    if len(values) != 7:
        raise ParameterError(f"{option}: give 1 or 7 values (A1..A7), got {len(values)}")
    return tuple(values)


def _fraction(emu: Emulator) -> Any:
    """The done fraction of a ``--max-cycles`` run (None: the wall time tells, or nothing)."""
    limit = emu.config.max_cycles
    if not limit:
        return None
    return lambda: emu.stats.cycles / limit


def _probability(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a probability in [0, 1]")
    return value


def _add_fault_arguments(p: argparse.ArgumentParser) -> None:
    """The emulator's datagram faults: drop, delay, duplicate, reorder and their direction."""
    p.add_argument(
        "--drop", type=_probability, default=0.0, metavar="P", help="fault: drop probability (0)"
    )
    p.add_argument(
        "--delay",
        type=_probability,
        default=0.0,
        metavar="P",
        help="fault: probability of delaying a datagram by --delay-cycles (0)",
    )
    p.add_argument(
        "--delay-cycles",
        type=int,
        default=3,
        metavar="N",
        help="fault: send periods a delayed datagram waits (3)",
    )
    p.add_argument(
        "--duplicate",
        type=_probability,
        default=0.0,
        metavar="P",
        help="fault: probability of sending a datagram twice (0)",
    )
    p.add_argument(
        "--reorder",
        type=_probability,
        default=0.0,
        metavar="P",
        help="fault: probability of swapping a datagram with the next (0)",
    )
    p.add_argument(
        "--fault-direction",
        choices=("from_client", "to_client", "both"),
        default="both",
        help="which datagrams the faults act on (both)",
    )


def _add_link_arguments(p: argparse.ArgumentParser) -> None:
    """The FRI link: ports, addresses, FRI version, send period, the clock (lockstep or
    wall time) and its busy-wait."""
    p.add_argument("--port", type=int, default=30200, help="FRI port to bind and send from (30200)")
    p.add_argument("--bind", default="0.0.0.0", metavar="HOST", help="address to bind (0.0.0.0)")
    p.add_argument(
        "--client",
        default="127.0.0.1",
        metavar="HOST[:PORT]",
        help="where monitoring messages go (default 127.0.0.1; port: --port, or --port + 1"
        " for a client on this machine, where lbrtrack run --robot 127.0.0.1 listens)",
    )
    p.add_argument(
        "--fri-version",
        default=DEFAULT_FRI_VERSION,
        metavar="V",
        help=f"FRI version: 1.11, 1.14-1.16, 2.5, 2.7 (default {DEFAULT_FRI_VERSION}, the version"
        " Sunrise.OS 1.16 ships)",
    )
    p.add_argument(
        "--send-period", type=int, default=1, metavar="MS", help="send period: 1, 2, 5 or 10 ms (1)"
    )
    p.add_argument(
        "--receive-multiplier",
        type=int,
        default=1,
        metavar="N",
        help="a command is expected every N send periods (1)",
    )
    p.add_argument(
        "--lockstep", action="store_true", help="advance one period per reply (no wall clock)"
    )
    p.add_argument(
        "--lockstep-timeout",
        type=float,
        default=0.5,
        metavar="S",
        help="--lockstep: s to wait for a reply before the cycle counts as lost (0.5)",
    )
    p.add_argument(
        "--lockstep-silence",
        type=nonnegative_float,
        default=2.0,
        metavar="S",
        help="--lockstep: end once the client, having answered, is silent S wall seconds (it"
        " has gone; 0: never) (2)",
    )
    p.add_argument(
        "--spin-us",
        type=float,
        default=0.0,
        metavar="US",
        help="busy-wait before each deadline, us (0)",
    )


def _add_arm_arguments(p: argparse.ArgumentParser) -> None:
    """The emulated arm: command mode, joint model, robot model, payload, pushes, load-data
    error, start pose, torque sign and the torque-mode position-offset limit."""
    p.add_argument(
        "--mode",
        choices=("torque", "position"),
        default="torque",
        help="client command mode the robot program expects (torque)",
    )
    p.add_argument("--ideal", action="store_true", help="joints without non-idealities")
    add_robot_model_argument(p)
    p.add_argument(
        "--arm-dynamics",
        choices=("independent", "coupled"),
        default="independent",
        help="seven independent joint models (default), or the joints coupled through the"
        " robot model's rigid-body link dynamics with the robot's gravity compensation",
    )
    add_payload_arguments(p, "coupled")
    add_push_argument(p)
    p.add_argument(
        "--load-torque-error",
        type=float,
        nargs="+",
        default=[0.0],
        metavar="NM",
        help="wrong tool load data: torque error of the gravity compensation, N m, one value or"
        " seven (A1..A7); drifts the arm at zero torque command and shows in the external-torque"
        " estimate (0)",
    )
    p.add_argument(
        "--start-pose",
        type=finite_float,
        nargs="+",
        default=[0.0],
        metavar="RAD",
        help="joint positions the arm starts at, rad, one value or seven (A1..A7); bend A2/A4"
        " for the coupled arm's gravity to load them (0: upright)",
    )
    p.add_argument(
        "--measured-torque-sign",
        type=float,
        choices=(1.0, -1.0),
        default=1.0,
        help="sign of the measuredTorque reported against tau_J = K (theta_m - theta_l): -1"
        " emulates a controller with the other convention, which a client's --torque-sign maps"
        " (+1)",
    )
    p.add_argument(
        "--max-position-offset",
        type=float,
        default=0.2,
        metavar="RAD",
        help="largest commanded-minus-measured joint position accepted in torque mode, rad (0.2)",
    )


def _add_program_arguments(p: argparse.ArgumentParser) -> None:
    """The robot program and the run's length: duration, cycles, when and how long it
    commands, re-arming and whose commands it accepts."""
    p.add_argument(
        "--duration",
        type=positive_float,
        default=None,
        metavar="S",
        help="stop after S s (default: Ctrl-C)",
    )
    p.add_argument(
        "--max-cycles", type=int, default=None, metavar="N", help="stop after N send periods"
    )
    p.add_argument("--monitor-only", action="store_true", help="never queue a commanding motion")
    p.add_argument(
        "--command-delay",
        type=int,
        default=100,
        metavar="CYCLES",
        help="send periods in MONITORING_READY before the robot program commands (100)",
    )
    p.add_argument(
        "--motion-cycles",
        type=int,
        default=None,
        metavar="N",
        help="send periods of COMMANDING_ACTIVE per motion (default: until the client stops)",
    )
    p.add_argument("--rearm", action="store_true", help="queue a new motion after each end/stop")
    p.add_argument(
        "--accept-any-sender",
        action="store_true",
        help="accept commands from any address (default: only from --client)",
    )


def _add_fault_and_restart_arguments(p: argparse.ArgumentParser) -> None:
    """Injected faults: the datagram faults, program restarts and their seed."""
    _add_fault_arguments(p)
    p.add_argument(
        "--restart-at",
        type=int,
        action="append",
        metavar="CYCLE",
        help="restart the robot program at this cycle (repeatable)",
    )
    p.add_argument(
        "--seed", type=seed_arg, default=0, help="seed of the faults and joint noise (0)"
    )


def _add_trace_and_realtime_arguments(p: argparse.ArgumentParser) -> None:
    """The ground-truth log (file, joint, capacity) and the real-time options (SCHED_FIFO,
    CPU pinning)."""
    add_output_argument(
        p,
        metavar="FILE.csv",
        help="write the ground-truth log of --trace-joint (CSV, SI units)",
        old=("--trace",),
    )
    p.add_argument(
        "--trace-joint",
        type=int,
        default=1,
        choices=range(1, 8),
        metavar="1-7",
        help="joint of the ground-truth log (1 = A1)",
    )
    p.add_argument(
        "--trace-capacity",
        type=int,
        default=600_000,
        metavar="ROWS",
        help="rows kept in the ground-truth log, one per send period (600000)",
    )
    p.add_argument("--fifo", type=int, default=None, metavar="PRIO", help="SCHED_FIFO 1-99")
    p.add_argument("--cpu", type=int, action="append", default=None, help="pin to this CPU")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``emulate`` subcommand."""
    p = sub.add_parser("emulate", help="run the FRI robot emulator (an LBR iiwa on UDP)")
    _add_link_arguments(p)
    _add_arm_arguments(p)
    _add_program_arguments(p)
    _add_fault_and_restart_arguments(p)
    _add_trace_and_realtime_arguments(p)
    add_progress_argument(p)
    add_json_argument(p)
    p.set_defaults(func=run)
