"""``--feedforward`` and ``--following-poles-hz``: the reference feedforward of every law.

Shared by ``experiment tracking``, ``run``, ``track`` and ``demo``
(:mod:`lbrtrack.control.runtime.feedforward`). ``law`` keeps each law's own feedforward
(``inertial`` for pd, pd-stiffness, fsf, fsf-aggressive; ``model`` for model-based). The
defaults are the ones measured best (docs/controllers.md): ``model-following`` for a planned
trajectory (``experiment tracking``, ``run``; faster internal poles when the gearing ripple is
compensated), ``model`` for a live target (``track``, ``demo --arm``: the hand's estimated jerk
and snap are noisy, and the internal loop then only adds lag); the A1 ``demo`` and ``experiment
tracking`` default to ``per-law`` (each law its own choice, ``lbrtrack.experiments.lawdefaults``).
"""

from __future__ import annotations

import argparse

from lbrtrack.cli.common import positive_float

__all__ = [
    "DEFAULT_FEEDFORWARD",
    "FEEDFORWARD_CHOICES",
    "LIVE_TARGET_FEEDFORWARD",
    "RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ",
    "add_feedforward_arguments",
    "feedforward_options",
]

#: ``--feedforward`` choices (``law``: each law's own) and the defaults chosen by measurement:
#: a planned trajectory (``experiment tracking``, ``run``) and a live target (``track``, ``demo``).
FEEDFORWARD_CHOICES = ("law", "none", "inertial", "model", "model-following")
DEFAULT_FEEDFORWARD = "model-following"
LIVE_TARGET_FEEDFORWARD = "model"
#: The internal poles when the gearing ripple is compensated (``--ripple-compensation`` not
#: ``none``), Hz: with the ripple cancelled the band velocity leaves room for a faster
#: corner recovery. 8.5 Hz is the fastest that keeps every law's 15-32 Hz band velocity
#: below that of the uncompensated default (fsf 2.59 vs 2.80 mrad/s; 9 Hz: 2.79, 10 Hz: 3.15)
#: with every law <= 0.2x the position mode (fsf 0.185x, pd 0.195x; docs/controllers.md).
RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ = (8.5, 8.5, 8.5, 8.5)


def add_feedforward_arguments(
    parser: argparse.ArgumentParser,
    *,
    default: str = DEFAULT_FEEDFORWARD,
    extra: tuple[tuple[str, str], ...] = (),
) -> None:
    """Add ``--feedforward`` (default ``default``) and ``--following-poles-hz`` to ``parser``;
    ``extra``: further ``(choice, help text)`` pairs a command offers (``experiment tracking``'s
    ``per-law``)."""
    from lbrtrack.control.runtime.feedforward import DEFAULT_FOLLOWING_POLES_HZ

    parser.add_argument(
        "--feedforward",
        choices=FEEDFORWARD_CHOICES + tuple(c for c, _ in extra),
        default=default,
        help="reference feedforward of every torque controller: none, inertial (Jl q''),"
        " model (the series-elastic inverse of the identified joint), model-following (that"
        " inverse driving an internal joint within the torque and torque-rate limits),"
        + "".join(f" {c} ({h})," for c, h in extra)
        + f" or law (each law's own); default {default}",
    )
    parser.add_argument(
        "--following-poles-hz",
        type=positive_float,
        nargs=4,
        metavar="HZ",
        default=None,
        help="model-following: the internal loop's four critically damped poles, Hz"
        f" (default {' '.join(f'{p:g}' for p in DEFAULT_FOLLOWING_POLES_HZ)}; with"
        " --ripple-compensation "
        f"{' '.join(f'{p:g}' for p in RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ)})",
    )


def feedforward_options(args: argparse.Namespace) -> dict[str, object]:
    """The :class:`~lbrtrack.control.runtime.ControllerSettings` fields of the parsed
    ``--feedforward`` options.

    ``args``: the parsed arguments of a command that took :func:`add_feedforward_arguments`.
    """
    out: dict[str, object] = {}
    choice = getattr(args, "feedforward", "law")
    if choice in FEEDFORWARD_CHOICES and choice != "law":
        from lbrtrack.control.runtime.feedforward import Feedforward

        out["feedforward"] = Feedforward(choice)
    if choice not in FEEDFORWARD_CHOICES:  # a command's own choice (``per-law``)
        choice = "model-following"
        out["feedforward"] = _model_following()
    poles = getattr(args, "following_poles_hz", None)
    if poles is not None and choice != "model-following":
        from lbrtrack.errors import ParameterError

        raise ParameterError(
            f"--following-poles-hz applies to --feedforward model-following, not {choice!r}"
        )
    if poles is not None:
        out["following_poles_hz"] = tuple(float(p) for p in poles)
    elif getattr(args, "ripple_compensation", "none") != "none":
        out["following_poles_hz"] = RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ
    return out


def _model_following() -> object:
    from lbrtrack.control.runtime.feedforward import Feedforward

    return Feedforward.MODEL_FOLLOWING
