"""The built-in position mode as one named strategy instead of a string compared everywhere.

A run's ``controller`` is either a tracking (torque) controller (``"pd"``, ``"fsf"``, ...) or the
robot's built-in position mode (:data:`POSITION_MODE`, FRI's POSITION client command mode: the
robot's own interpolator and stiff joint loop, the paper's Fig. 2 baseline).
:func:`command_mode` is the FRI command mode a controller name needs.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = [
    "BUILTIN_CONTROLLERS",
    "POSITION_MODE",
    "SessionCommandMode",
    "command_mode",
    "is_position_mode",
]


class SessionCommandMode(StrEnum):
    """The FRI client command mode a session runs in (its value the configuration's name, so
    that it reads as the string it replaces)."""

    POSITION = "position"
    TORQUE = "torque"


#: The ``controller`` name of the robot's built-in position mode.
POSITION_MODE = "position-mode"
#: The built-in tracking controllers' names, in the order of Fig. 8 (+ the model-based one):
#: :data:`lbrtrack.control.runtime.factory.CONTROLLER_NAMES` (here, below the factory, so that a
#: user's law can be checked against them without importing it).
BUILTIN_CONTROLLERS = ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based")


def is_position_mode(controller: str) -> bool:
    """True when ``controller`` names the built-in position mode."""
    return controller == POSITION_MODE


def command_mode(controller: str) -> SessionCommandMode:
    """FRI command mode of a controller name.

    Parameters
    ----------
    controller : str
        A tracking controller name or :data:`POSITION_MODE`.

    Returns
    -------
    SessionCommandMode
        ``POSITION`` for the built-in position mode, ``TORQUE`` otherwise.
    """
    if is_position_mode(controller):
        return SessionCommandMode.POSITION
    return SessionCommandMode.TORQUE
