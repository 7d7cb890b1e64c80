"""Helpers shared by the subcommands: JSON output, parameter arguments, error reporting."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from lbrtrack.model.params import PRESETS

__all__ = [
    "TRAJECTORY_AMPLITUDE",
    "DeprecatedAlias",
    "ProgressLine",
    "add_acceleration_feedforward_argument",
    "add_deprecated_alias",
    "add_json_argument",
    "add_log_argument",
    "add_output_argument",
    "add_params_argument",
    "add_payload_arguments",
    "add_progress_argument",
    "add_robot_model_argument",
    "add_schedule_argument",
    "emit_json",
    "error_object",
    "finish",
    "finite_float",
    "format_mapping",
    "load_fraction",
    "naming_options",
    "nonnegative_float",
    "one_line",
    "outputs_removed_on_failure",
    "positive_float",
    "progress",
    "seed_arg",
    "to_jsonable",
    "warning_printer",
]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, complex numbers and tuples into JSON-ready values.

    Complex numbers become ``{"re": ..., "im": ...}``; non-finite floats become ``None``
    (JSON has no NaN), so that the output is always strict JSON.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, complex | np.complexfloating):
        return {"re": to_jsonable(float(obj.real)), "im": to_jsonable(float(obj.imag))}
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        value = float(obj)
        return value if math.isfinite(value) else None
    if hasattr(obj, "as_dict"):
        return to_jsonable(obj.as_dict())
    return obj


def emit_json(obj: Any) -> None:
    """Print ``obj`` as one strict JSON object on stdout (the ``--json`` contract)."""
    sys.stdout.write(json.dumps(to_jsonable(obj), allow_nan=False, indent=2) + "\n")


def seed_arg(text: str) -> int:
    """argparse type of a ``--seed``: an integer >= 0 (numpy's generators refuse negatives)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _checked_float(
    text: str, bound: str = "", within: Callable[[float], bool] | None = None
) -> float:
    """``text`` as a finite number for which ``within`` (if given) holds; else an argparse
    error that says what was expected (``bound``: the range in words, " > 0")."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number{bound}, got {text!r}") from None
    if not math.isfinite(value) or (within is not None and not within(value)):
        raise argparse.ArgumentTypeError(f"expected a finite number{bound}, got {text}")
    return value


def positive_float(text: str) -> float:
    """argparse type of a duration, period, frequency or amplitude: a finite number > 0."""
    return _checked_float(text, " > 0", lambda v: v > 0.0)


#: Longest run, track, excitation or emulation an option may ask for, s: their logs and
#: ground truth are preallocated at 1 kHz (a run about 0.3 MB per second), so a larger value
#: is refused before anything is allocated.
MAX_RUN_S = 3600.0
#: Longest half-period of a square-wave or sinusoidal trajectory, s (the experiments
#: tabulate whole periods at 1 kHz).
MAX_HALF_PERIOD_S = 60.0
#: Each trajectory kind's default ``--amplitude`` (``run``, ``track``, ``experiment
#: tracking``): the Sec. V square wave's 1.2 rad/s^2, a 0.2 rad sinusoid (0.5 Hz: 0.63 rad/s,
#: 2.0 rad/s^2), a 0.5 rad minimum-jerk move.
TRAJECTORY_AMPLITUDE = {"accel-square": 1.2, "sinusoid": 0.2, "minimum-jerk": 0.5}


def bounded_float(high: float, why: str) -> Callable[[str], float]:
    """argparse type of a duration or period with an upper bound: a finite number > 0 and
    <= ``high`` (s); ``why`` says why the bound is there (in the error)."""

    def parse(text: str) -> float:
        value = positive_float(text)
        if value > high:
            raise argparse.ArgumentTypeError(f"expected at most {high:g} s ({why}), got {text}")
        return value

    parse.__name__ = "duration"
    return parse


def bounded_int(high: int, why: str) -> Callable[[str], int]:
    """argparse type of a count with an upper bound: an integer <= ``high`` (``why`` says
    why the bound is there, in the error; the lower bound is the consumer's, which names it)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value > high:
            raise argparse.ArgumentTypeError(f"expected at most {high} ({why}), got {text}")
        return value

    parse.__name__ = "count"
    return parse


def check_trajectory_length(trajectory: Any, options: str) -> Any:
    """``trajectory`` when it lasts at most :data:`MAX_RUN_S`; else a ParameterError naming
    ``options`` (the ones that set its length), before anything is tabulated or run."""
    from lbrtrack.errors import ParameterError

    duration = float(trajectory.duration)
    if not duration <= MAX_RUN_S:
        raise ParameterError(
            f"{options}: the trajectory lasts {duration:g} s; at most {MAX_RUN_S:g} s (it is"
            " tabulated and logged at 1 kHz)"
        )
    return trajectory


#: ``--duration`` of a run, a track or an excitation (its log is preallocated).
run_duration = bounded_float(MAX_RUN_S, "the log is preallocated at 1 kHz")
#: ``--half-period`` of a trajectory.
half_period = bounded_float(MAX_HALF_PERIOD_S, "whole periods are tabulated at 1 kHz")


def nonnegative_float(text: str) -> float:
    """argparse type of a mass or an offset in time: a finite number >= 0."""
    return _checked_float(text, " >= 0", lambda v: v >= 0.0)


def finite_float(text: str) -> float:
    """argparse type of a coordinate (m) or a signed value: a finite number."""
    return _checked_float(text)


def load_fraction(text: str) -> float:
    """argparse type of ``--load-error``: a finite relative error > -1 (the load stays > 0)."""
    value = finite_float(text)
    if value <= -1.0:
        raise argparse.ArgumentTypeError(f"expected a fraction > -1, got {text}")
    return value


def naming_options(options: dict[str, str]) -> Any:
    """Decorate a command's ``run(args)`` so that a :class:`~lbrtrack.errors.FieldError` about
    a field in ``options`` (field name -> option) names the option the user typed
    (``--duration: must be > 0 s, got -1``) instead of the settings class."""
    from functools import wraps

    from lbrtrack.errors import FieldError, ParameterError

    def wrap(func: Any) -> Any:
        @wraps(func)
        def run(args: argparse.Namespace) -> int:
            try:
                return func(args)
            except FieldError as exc:
                option = options.get(exc.field)
                if option is None:
                    raise
                raise ParameterError(f"{option}: {exc.problem}") from exc

        return run

    return wrap


def add_params_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--params PRESET|FILE`` (default: the paper's joint A1)."""
    parser.add_argument(
        "--params",
        default="paper-a1",
        metavar="PRESET|FILE",
        help=f"joint parameters: a preset ({', '.join(sorted(PRESETS))}) or a TOML file"
        " (default: paper-a1)",
    )


def add_robot_model_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--robot-model NAME``: the arm whose limits the controllers, the command guard and
    the emulator use (:func:`lbrtrack.model.robot.load_robot_model`)."""
    from lbrtrack.model.robot import DEFAULT_ROBOT_MODEL, ROBOT_MODEL_NAMES

    parser.add_argument(
        "--robot-model",
        default=DEFAULT_ROBOT_MODEL,
        choices=ROBOT_MODEL_NAMES,
        help="the arm: joint ranges (rad), speeds (rad/s) and torques (N m) for the controllers,"
        f" the command guard and the emulator (default: {DEFAULT_ROBOT_MODEL})",
    )


def add_payload_arguments(parser: Any, applies: str) -> None:
    """Add ``--payload-mass KG``, ``--payload-com X Y Z`` (m, flange frame) and ``--load-error
    FRACTION`` (the relative error of the load data the emulated robot's gravity compensation
    uses) to ``parser`` (a parser or an argument group); ``applies`` says when they act."""
    parser.add_argument(
        "--payload-mass",
        type=nonnegative_float,
        default=0.0,
        metavar="KG",
        help=f"tool mass at the flange, kg ({applies}; 0)",
    )
    parser.add_argument(
        "--payload-com",
        type=finite_float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help=f"tool centre of mass in the flange frame, m ({applies}; 0 0 0)",
    )
    parser.add_argument(
        "--load-error",
        type=load_fraction,
        default=0.0,
        metavar="FRACTION",
        help="relative error of the load data the emulated robot's gravity compensation uses"
        f" ({applies}; 0.2: tool mass and centre of mass 20 %% too large; 0)",
    )


def add_schedule_argument(parser: Any) -> None:
    """Add ``--schedule live|start|off``: the whole arm's gains on the pose (M(q))."""
    parser.add_argument(
        "--schedule",
        choices=("live", "start", "off"),
        default="live",
        help="the arm's FSF gains and feedforward inertia on M(q) (kg m^2): live (every 1 ms"
        " cycle at the link estimates), start (once, at the start pose) or off (the joint"
        " parameters' design); wrist joints lighter than their motors keep their design (live)",
    )


def add_acceleration_feedforward_argument(parser: Any, scope: str = "") -> None:
    """Add ``--acceleration-feedforward auto|on|off``: the arm targets' acceleration
    (:func:`lbrtrack.live.arm_session.arm_conditioning`); ``scope`` prefixes the help."""
    parser.add_argument(
        "--acceleration-feedforward",
        choices=("auto", "on", "off"),
        default="auto",
        help=f"{scope}the joint targets carry their acceleration (rad/s^2, at most 12) and the"
        " hand prediction's per-sample corrections are smoothed (5 Hz); auto: on for fsf,"
        " fsf-aggressive and model-based, off for the PD laws and the position mode",
    )


def add_log_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--log FILE``: a live session's log, CSV or MCAP by the extension."""
    parser.add_argument(
        "--log",
        type=Path,
        metavar="FILE",
        help="write the session log: CSV, or MCAP when FILE ends in .mcap (docs/logs.md)",
    )


def add_push_argument(parser: Any, scope: str = "") -> None:
    """``--push TORQUE START DURATION [JOINT]`` (repeatable): a push on a link of the emulated
    arm (:class:`lbrtrack.simulation.disturbance.Push`); ``scope`` prefixes the help."""
    parser.add_argument(
        "--push",
        nargs="+",
        action="append",
        default=None,
        metavar="VALUE",
        help=f"{scope}push a link: TORQUE START DURATION [JOINT] (N m, s of robot time, s;"
        " joint 1-7, default 1 = A1); repeatable, overlapping pushes add up",
    )


def pushes_from_args(values: Sequence[Sequence[str]] | None) -> Any:
    """The :class:`~lbrtrack.simulation.disturbance.PushSchedule` of ``--push`` options
    (``NO_PUSHES`` without any); a wrong value raises naming ``--push`` and the field."""
    from lbrtrack.errors import ParameterError
    from lbrtrack.simulation.disturbance import NO_PUSHES, PushSchedule, parse_push
    from lbrtrack.simulation.errors import SimulationInputError

    if not values:
        return NO_PUSHES
    pushes = []
    for i, given in enumerate(values, start=1):
        where = f"--push #{i} ({' '.join(given)})"
        if len(given) not in (3, 4):
            raise ParameterError(
                f"{where}: expected TORQUE START DURATION [JOINT] (N m, s, s, 1-7), got"
                f" {len(given)} values"
            )
        joint = 0
        if len(given) == 4:
            try:
                joint = int(given[3]) - 1
            except ValueError:
                joint = -1
            if not 0 <= joint < 7:
                raise ParameterError(f"{where}: JOINT must be 1-7, got {given[3]!r}")
        try:
            pushes.append(parse_push(given[:3], joint=joint))
        except SimulationInputError as exc:
            raise ParameterError(f"{where}: {exc}") from None
    return PushSchedule.of(pushes)


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--json``: print one JSON object on stdout and nothing else."""
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object (SI units) and nothing else"
    )


def finish(
    command: str,
    summary: dict[str, Any],
    failures: Sequence[str],
    *,
    as_json: bool,
    printer: Any = None,
    err: TextIO | None = None,
) -> int:
    """Report a job's outcome; the exit status: 0 when it was done, 1 when it was not.

    ``summary`` gains ``"completed"`` (bool) and ``"failures"`` (the reasons, strings); it is
    printed as JSON (``as_json``) or by ``printer(summary)``; each failure goes to stderr as
    ``lbrtrack COMMAND: failed: REASON`` either way.
    """
    summary["completed"] = not failures
    summary["failures"] = list(failures)
    if as_json:
        emit_json(summary)
    elif printer is not None:
        printer(summary)
    stream = sys.stderr if err is None else err
    for reason in failures:
        print(f"lbrtrack {command}: failed: {reason}", file=stream)
    return 1 if failures else 0


def _fingerprint(path: Path) -> tuple[int, int] | None:
    """``(mtime_ns, size)`` of ``path``, or None when it does not exist."""
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size)


@contextlib.contextmanager
def outputs_removed_on_failure(*paths: str | Path | None) -> Iterator[None]:
    """Delete the output files the block wrote (or changed) when it raises.

    A command that fails leaves no output file behind: a parameter file written before a
    failing ``--plot`` would otherwise look like the result of a successful run. Files that were
    there before and that the block did not touch are kept.
    """
    targets = [Path(p) for p in paths if p is not None]
    before = {p: _fingerprint(p) for p in targets}
    try:
        yield
    except BaseException:
        for p in targets:
            now = _fingerprint(p)
            if now is not None and now != before[p]:
                p.unlink(missing_ok=True)
        raise


# -- one command line: deprecated spellings, errors, warnings, progress ----------------------


class DeprecatedAlias(argparse.Action):
    """A hidden old spelling of an option: stores into the new option's ``dest`` and says once,
    on stderr, which spelling replaces it (scripts and other branches keep working)."""

    def __init__(self, option_strings: Sequence[str], dest: str, *, new: str, **kwargs: Any):
        self.new = new
        kwargs.setdefault("default", argparse.SUPPRESS)
        super().__init__(option_strings, dest, help=argparse.SUPPRESS, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        print(
            f"{parser.prog}: note: {option_string} is deprecated, use {self.new}",
            file=sys.stderr,
        )
        setattr(namespace, self.dest, values)


def add_deprecated_alias(
    parser: argparse.ArgumentParser, old: str, *, dest: str, new: str, **kwargs: Any
) -> None:
    """Accept ``old`` as a hidden, deprecated spelling of the option ``new`` (same ``dest``).

    ``kwargs`` are those of the new option that matter for parsing (``type``, ``metavar``).
    """
    parser.add_argument(old, dest=dest, action=DeprecatedAlias, new=new, **kwargs)


def add_output_argument(
    parser: argparse.ArgumentParser,
    *,
    help: str,
    metavar: str = "FILE",
    default: Any = None,
    required: bool = False,
    type: Any = None,
    old: Sequence[str] = (),
) -> None:
    """Add ``-o/--output``, the command's main output, and its old spellings as hidden aliases."""
    kwargs: dict[str, Any] = {"metavar": metavar, "help": help, "default": default}
    if required:
        kwargs["required"] = True
    if type is not None:
        kwargs["type"] = type
    parser.add_argument("-o", "--output", **kwargs)
    for spelling in old:
        extra = {"type": type} if type is not None else {}
        add_deprecated_alias(
            parser, spelling, dest="output", new="-o/--output", metavar=metavar, **extra
        )


def format_mapping(values: dict[str, Any]) -> str:
    """``{"kind": "x", "a": 1.2}`` as ``kind x, a 1.2`` for human output (no dict reprs);
    floats with up to 6 significant digits."""

    def text(v: Any) -> str:
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    return ", ".join(f"{k} {text(v)}" for k, v in values.items())


def error_object(command: str | None, message: str, exit_status: int = 2) -> dict[str, Any]:
    """The one shape of a ``--json`` error on stdout: ``{"error", "exit", "command"}``."""
    return {"error": message, "exit": exit_status, "command": command}


def one_line(message: object) -> str:
    """``message`` as one line (a multi-line text keeps its first line)."""
    lines = str(message).strip().splitlines()
    return lines[0] if lines else ""


def warning_printer(command: str | None, stream: TextIO | None = None) -> Any:
    """A ``warnings.showwarning`` replacement: ``lbrtrack COMMAND: warning: TEXT`` on stderr,
    one line, without the file, line number and source line of Python's default format."""
    prefix = "lbrtrack" if command is None else f"lbrtrack {command}"

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        out = stream if stream is not None else sys.stderr
        print(f"{prefix}: warning: {one_line(message)}", file=out)

    return show


def add_progress_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--progress``: the progress line on stderr even when it is not a terminal."""
    parser.add_argument(
        "--progress",
        action="store_true",
        help="show the progress line (elapsed / remaining s) on stderr even when it is not a"
        " terminal (default: only on a terminal)",
    )


class ProgressLine:
    """A line on stderr with the elapsed and, when known, the remaining time of a long job.

    Nothing is written for jobs shorter than ``delay`` s. ``fraction`` (a callable returning
    the done fraction in [0, 1], read from a background thread) gives the remaining time as
    ``elapsed (1 - f) / f``; without it ``expected_s`` (the planned wall time) does; with
    neither, only the elapsed time is shown. Use as a context manager.
    """

    def __init__(
        self,
        label: str,
        *,
        enabled: bool,
        fraction: Any = None,
        expected_s: float | None = None,
        delay: float = 2.0,
        interval: float = 0.5,
        stream: TextIO | None = None,
        clock: Any = None,
    ):
        import threading
        import time

        self.label = label
        self.enabled = enabled
        self.fraction = fraction
        self.expected_s = expected_s
        self.delay = delay
        self.interval = interval
        self.stream = sys.stderr if stream is None else stream
        self.clock = time.monotonic if clock is None else clock
        self.started = self.clock()
        self.lines = 0
        self._stop: Any = None
        self._thread: Any = None
        self._lock = threading.Lock()

    def text(self, now: float | None = None) -> str:
        """The line for time ``now`` (default: the clock): ``LABEL: 3.0 s elapsed, ~4.1 s left``."""
        elapsed = (self.clock() if now is None else now) - self.started
        remaining = None
        if self.fraction is not None:
            try:
                f = float(self.fraction())
            except Exception:  # a fraction read mid-update: show elapsed only this time
                f = 0.0
            if 0.0 < f <= 1.0:
                remaining = elapsed * (1.0 - f) / f
        elif self.expected_s is not None:
            remaining = max(self.expected_s - elapsed, 0.0)
        left = "" if remaining is None else f", ~{remaining:.1f} s left"
        return f"{self.label}: {elapsed:.1f} s elapsed{left}"

    def _write(self, final: bool = False) -> None:
        with self._lock:
            line = self.text()
            if self._tty():
                self.stream.write("\r\033[K" + ("" if final else line))
            elif not final:
                self.stream.write(line + "\n")
            self.stream.flush()
            self.lines += 0 if final else 1

    def say(self, message: str) -> None:
        """Print ``message`` as its own line on the stream (the progress line is redrawn after
        it on the next tick); the stage messages of a long job go through here."""
        with self._lock:
            if self.lines and self._tty():
                self.stream.write("\r\033[K")
            self.stream.write(message + "\n")
            self.stream.flush()

    def _run(self) -> None:
        if self._stop.wait(self.delay):
            return
        while True:
            self._write()
            if self._stop.wait(self.interval if self._tty() else max(self.interval, 5.0)):
                return

    def _tty(self) -> bool:
        return bool(getattr(self.stream, "isatty", lambda: False)())

    def __enter__(self) -> ProgressLine:
        import threading

        self.started = self.clock()
        if self.enabled:
            self._stop = threading.Event()
            self._thread = threading.Thread(target=self._run, name="progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            if self.lines and self._tty():
                self._write(final=True)


def progress(
    args: argparse.Namespace,
    label: str,
    *,
    fraction: Any = None,
    expected_s: float | None = None,
) -> ProgressLine:
    """The progress line of a command: on when stderr is a terminal or with ``--progress``.

    It is written on stderr only, so ``--json`` stdout stays one JSON object.
    """
    enabled = bool(getattr(args, "progress", False)) or sys.stderr.isatty()
    return ProgressLine(label, enabled=enabled, fraction=fraction, expected_s=expected_s)
