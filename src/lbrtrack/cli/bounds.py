"""The bound of every numeric option of every command, checked before the command runs.

Each duration, period, count, amplitude, frequency, gain or coordinate an option takes has an
upper bound on its magnitude here (:data:`BOUNDS`), keyed by the option (``--duration``) or,
where one spelling means different things, by the command and the option (``identify
--period``: rad of motor travel; ``excite --period``: s). :func:`check_option_bounds` runs after
the command line is parsed and before the command's ``run``: a value beyond its bound ends the
command with exit status 2 and one line naming the option and the bound (the ``--json`` error
object with ``--json``), before anything is allocated, simulated or sent; so does a NaN or an
infinity. Options whose bound is
already in their argparse type (``--duration``: at most 3600 s) say the same number in both.
A few options have no magnitude that could be absurd (:data:`UNBOUNDED`: a seed, a tolerance
whose ``inf`` turns a check off); ``tests/cli/test_option_bounds.py`` walks every command's
parser and fails on a numeric option in neither table.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from dataclasses import dataclass

from lbrtrack.cli.common import MAX_HALF_PERIOD_S, MAX_RUN_S
from lbrtrack.errors import ParameterError

__all__ = [
    "BOUNDS",
    "FIELD_BOUNDS",
    "UNBOUNDED",
    "Bound",
    "bound_of",
    "check_option_bounds",
    "chosen_actions",
]


@dataclass(frozen=True)
class Bound:
    """The largest magnitude an option's value may have.

    Attributes:
        high: the bound (in ``unit``).
        unit: the unit of the value as the option takes it (``s``, ``Hz``, ``N m``, ``count``).
        why: why the bound is there, in a few words (in the error).
    """

    high: float
    unit: str
    why: str

    @property
    def limit(self) -> str:
        """The bound as written in the error: an integer in full (``3600000``), else ``%g``."""
        whole = float(self.high).is_integer() and abs(self.high) < 1e15
        return str(int(self.high)) if whole else f"{self.high:g}"

    def text(self) -> str:
        """``at most 3600 s (the log is preallocated at 1 kHz)``."""
        unit = "" if self.unit in ("count", "") else f" {self.unit}"
        return f"at most {self.limit}{unit} ({self.why})"


#: About three times the iiwa 14's largest joint torque (320 N m, A1 and A2), N m: room for a
#: deliberately saturating experiment, none for a typo's 1e9.
MAX_TORQUE_NM = 1000.0
#: One turn, rad: no angle option goes beyond it.
TURN_RAD = 2.0 * math.pi
#: The loop's Nyquist frequency at 1 kHz, Hz.
NYQUIST_HZ = 500.0
#: One hour of 1 kHz cycles, the longest run (:data:`~lbrtrack.cli.common.MAX_RUN_S`).
RUN_CYCLES = round(MAX_RUN_S * 1000.0)

_RUN = "the log is preallocated at 1 kHz"
_WAIT = "a wait longer than the longest run"
_SIM = "the simulated run is tabulated at 1 kHz"
_TORQUE = "about three times the iiwa 14's largest joint torque"
_ANGLE = "one turn"

#: Option (or ``"command option"``) -> its bound.
BOUNDS: dict[str, Bound] = {
    # durations and periods, s
    "--duration": Bound(MAX_RUN_S, "s", _RUN),
    "--chirp-seconds": Bound(MAX_RUN_S, "s", _RUN),
    "--hand-seconds": Bound(MAX_RUN_S, "s", _RUN),
    "--half-period": Bound(MAX_HALF_PERIOD_S, "s", "whole periods are tabulated at 1 kHz"),
    "--rise-time": Bound(MAX_HALF_PERIOD_S, "s", "a corner of one half-period"),
    "--move-time": Bound(MAX_RUN_S, "s", _RUN),
    "--start": Bound(MAX_RUN_S, "s", _RUN),
    "excite --period": Bound(MAX_RUN_S, "s", _RUN),
    "--hold": Bound(MAX_HALF_PERIOD_S, "s", "the steps are tabulated at 1 kHz"),
    "--total": Bound(MAX_RUN_S, "s", _SIM),
    "--ramp-time": Bound(MAX_RUN_S, "s", _SIM),
    "--settle": Bound(60.0, "s", _SIM + " for each of --points"),
    "--latency": Bound(1.0, "s", "a tracker's latency is milliseconds"),
    "--saturation-time": Bound(MAX_RUN_S, "s", "the longest run"),
    "--connect-timeout": Bound(MAX_RUN_S, "s", _WAIT),
    "--view-wait": Bound(MAX_RUN_S, "s", _WAIT),
    "--lockstep-timeout": Bound(60.0, "s", "a wait per cycle"),
    "--lockstep-silence": Bound(MAX_RUN_S, "s", _WAIT),
    "--spin-us": Bound(1000.0, "us", "one send period"),
    # counts
    "--cycles": Bound(100_000, "count", "periods tabulated at 1 kHz"),
    "monitor --cycles": Bound(RUN_CYCLES, "count", "one hour of monitoring messages"),
    "doctor --cycles": Bound(RUN_CYCLES, "count", "one hour of monitoring messages"),
    "--max-cycles": Bound(1_000_000_000, "count", "11.6 days of 1 ms send periods"),
    "--motion-cycles": Bound(1_000_000_000, "count", "11.6 days of 1 ms send periods"),
    "--restart-at": Bound(1_000_000_000, "count", "11.6 days of 1 ms send periods"),
    "--command-delay": Bound(RUN_CYCLES, "count", "one hour of send periods"),
    "--delay-cycles": Bound(1000, "count", "one second of send periods"),
    "--trace-capacity": Bound(36_000_000, "count", "rows preallocated: 10 hours at 1 kHz"),
    "--points": Bound(50, "count", "torques per sign, each simulated for --settle"),
    "--receive-multiplier": Bound(10, "count", "FRI's largest receive multiplier"),
    "--send-period": Bound(10, "ms", "FRI's longest send period"),
    "--harmonics": Bound(50, "count", "harmonics of the ripple fit"),
    "--delay": Bound(100, "samples", "a sensor delay of 0.1 s at 1 kHz"),
    "analyze --delay-samples": Bound(100, "samples", "a delay of 0.1 s at 1 kHz"),
    "design fsf --delay-samples": Bound(100, "samples", "a delay of 0.1 s at 1 kHz"),
    # probabilities and fractions
    "emulate --delay": Bound(1.0, "", "a probability"),
    "--drop": Bound(1.0, "", "a probability"),
    "--duplicate": Bound(1.0, "", "a probability"),
    "--reorder": Bound(1.0, "", "a probability"),
    "--min-coherence": Bound(1.0, "", "a coherence"),
    "--load-error": Bound(10.0, "", "a relative error of the load data"),
    # amplitudes, torques and rates
    "excite --amplitude": Bound(MAX_TORQUE_NM, "N m", _TORQUE),
    "--amplitude": Bound(100.0, "rad/s^2 or rad", "the guard's joint limits"),
    "--acceleration": Bound(100.0, "rad/s^2", "the guard's joint limits"),
    "--levels": Bound(MAX_TORQUE_NM, "N m", _TORQUE),
    "--max-torque": Bound(MAX_TORQUE_NM, "N m", _TORQUE),
    "--load-torque-error": Bound(MAX_TORQUE_NM, "N m", _TORQUE),
    "--rest-torque-limit": Bound(MAX_TORQUE_NM, "N m", _TORQUE),
    "--rate": Bound(2000.0, "N m/s", "the torque mode's slew-rate limit"),
    "--rates": Bound(2000.0, "N m/s", "the torque mode's slew-rate limit"),
    # frequencies, Hz
    "--f0": Bound(NYQUIST_HZ, "Hz", "the Nyquist frequency at 1 kHz"),
    "--f1": Bound(NYQUIST_HZ, "Hz", "the Nyquist frequency at 1 kHz"),
    "--frequency": Bound(NYQUIST_HZ, "Hz", "the Nyquist frequency at 1 kHz"),
    "--band": Bound(NYQUIST_HZ, "Hz", "the Nyquist frequency at 1 kHz"),
    "--fixed-band": Bound(NYQUIST_HZ, "Hz", "the Nyquist frequency at 1 kHz"),
    "--following-poles-hz": Bound(NYQUIST_HZ, "Hz", "the Nyquist frequency at 1 kHz"),
    "--cutoff-hz": Bound(10_000.0, "Hz", "ten times the sample rate"),
    "--design-cutoff-hz": Bound(10_000.0, "Hz", "ten times the sample rate"),
    "--sample-rate-hz": Bound(100_000.0, "Hz", "a hundred times FRI's fastest rate"),
    # angles, velocities, gains and inertias
    "identify --period": Bound(TURN_RAD, "rad", _ANGLE),
    "--max-position": Bound(TURN_RAD, "rad", _ANGLE),
    "--max-position-offset": Bound(TURN_RAD, "rad", _ANGLE),
    "--bias-range": Bound(TURN_RAD, "rad", _ANGLE),
    "--start-pose": Bound(TURN_RAD, "rad", _ANGLE),
    "--error-bound": Bound(TURN_RAD, "rad", _ANGLE),
    "--bias-velocity": Bound(10.0, "rad/s", "several times the joints' speed limits"),
    "--loop-kp": Bound(1e4, "N m/rad", "a weak loop far below the joint's stiffness"),
    "--bias-gain": Bound(1e4, "N m s/rad", "a velocity loop far below the motor's damping"),
    "--added-inertia": Bound(1e4, "kg m^2", "the plausible range of Jl"),
    "--ke": Bound(1e10, "N m/rad", "the plausible range of Ke"),
    # places and masses
    "--payload-mass": Bound(100.0, "kg", "seven times the iiwa 14's payload"),
    "--payload-com": Bound(10.0, "m", "ten times the arm's reach"),
    "--offset": Bound(100.0, "m", "a motion-capture volume"),
    "--tip-radius": Bound(10.0, "m", "ten times the arm's reach"),
    # system
    "--port": Bound(65535, "count", "UDP ports are 0..65535"),
    "--fifo": Bound(99, "count", "SCHED_FIFO priorities are 1-99"),
    "--cpu": Bound(4095, "count", "the kernel's CPU numbers"),
}

#: Options of several numbers in words (``--push TORQUE START DURATION [JOINT]``): the bound of
#: each field by its place; a word that is not a number is left to the option's own reader.
FIELD_BOUNDS: dict[str, tuple[tuple[str, Bound], ...]] = {
    "--push": (
        ("TORQUE", Bound(MAX_TORQUE_NM, "N m", _TORQUE)),
        ("START", Bound(MAX_RUN_S, "s", "the longest run")),
        ("DURATION", Bound(MAX_RUN_S, "s", "the longest run")),
    ),
}

#: Numeric options without a magnitude bound, and why none is needed.
UNBOUNDED: dict[str, str] = {
    "--seed": "any integer >= 0 seeds the generators; nothing is sized by it",
    "--sampling-tolerance": "a tolerance; inf turns the sampling check off",
}


def bound_of(command: str, option: str) -> Bound | None:
    """The bound of ``option`` in ``command`` (``"sim link"``), or None when it has none."""
    return BOUNDS.get(f"{command} {option}", BOUNDS.get(option))


def chosen_actions(
    parser: argparse.ArgumentParser, args: argparse.Namespace, path: tuple[str, ...] = ()
) -> Iterator[tuple[str, argparse.Action]]:
    """``(command path, action)`` of every optional argument of the parsers the command line
    chose (the top parser, the command's, a sub-command's); ``args``: what ``parser`` parsed,
    ``path``: the commands above ``parser``."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            chosen = getattr(args, action.dest, None)
            if chosen in action.choices:
                yield from chosen_actions(action.choices[chosen], args, (*path, chosen))
        elif action.option_strings:
            yield " ".join(path), action


def _numbers(value: object) -> list[float]:
    """The numbers in an option's value (one, or the items of a list or tuple)."""
    items = value if isinstance(value, list | tuple) else [value]
    out: list[float] = []
    for item in items:
        if isinstance(item, list | tuple):
            out.extend(_numbers(item))
        elif isinstance(item, int | float) and not isinstance(item, bool):
            out.append(float(item))
    return out


def check_option_bounds(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse a parsed command line whose numeric option is beyond its bound: a
    :class:`~lbrtrack.errors.ParameterError` naming the option, the value and the bound.

    ``parser``: the ``lbrtrack`` parser; ``args``: what it parsed. A NaN or an infinity is
    refused too (``--amplitude: must be finite, got nan``); the options of :data:`UNBOUNDED`
    keep theirs (``--sampling-tolerance inf`` turns the sampling check off)."""
    for command, action in chosen_actions(parser, args):
        if action.option_strings[-1] in FIELD_BOUNDS:
            _check_fields(action.option_strings[-1], getattr(args, action.dest, None))
            continue
        bound = bound_of(command, action.option_strings[-1])
        if bound is None:
            continue
        option = action.option_strings[-1]
        for number in _numbers(getattr(args, action.dest, None)):
            if not math.isfinite(number):
                raise ParameterError(f"{option}: must be finite, got {number:g}")
            if abs(number) > bound.high:
                raise ParameterError(f"{option} {number:g}: {bound.text()}")


def _check_fields(option: str, given: object) -> None:
    """The :data:`FIELD_BOUNDS` of each occurrence of ``option`` (a list of word lists)."""
    if not isinstance(given, list):
        return
    for i, words in enumerate(given, start=1):
        for (name, bound), word in zip(FIELD_BOUNDS[option], words, strict=False):
            try:
                number = float(word)
            except (TypeError, ValueError):
                continue
            if math.isfinite(number) and abs(number) > bound.high:
                raise ParameterError(f"{option} #{i} ({' '.join(words)}): {name} {bound.text()}")
