"""Shared vocabulary one layer below the trajectories, the targets and the controllers.

- :class:`~lbrtrack.core.reference.Reference`: the desired link sample handed to a controller.
- :mod:`~lbrtrack.core.modes`: :data:`POSITION_MODE`, :func:`command_mode`.
"""

from lbrtrack.core.modes import POSITION_MODE, command_mode, is_position_mode
from lbrtrack.core.reference import Reference

__all__ = ["POSITION_MODE", "Reference", "command_mode", "is_position_mode"]
