"""The optional extras of ``pyproject.toml`` and the one way an optional import fails.

A module that only some commands need (pinocchio for the arm, natnet / motioncapture for
tracker sources, mcap / mcap-ros2-support / foxglove-sdk for MCAP logs and the live view) is
imported through :func:`require_extra`: present, it is returned; missing, the command ends with
one line naming what needed it, the extra and its install line (exit status 2), e.g.
``track --arm needs the 'arm' extra (pinocchio): pip install 'lbrtrack[arm]' (or pip install
'pin>=2.7')``. :data:`EXTRAS` mirrors ``[project.optional-dependencies]`` (a test keeps the two
equal; ``dev`` is the test tool set, not an extra a command needs).
"""

from __future__ import annotations

import enum
import importlib
from dataclasses import dataclass
from types import ModuleType

from lbrtrack.errors import LogError, ParameterError

__all__ = [
    "EXTRAS",
    "Extra",
    "ExtraSpec",
    "MissingExtraError",
    "install_line",
    "require_extra",
]


class Extra(enum.Enum):
    """An optional extra of the package (``value``: its name in ``pip install 'lbrtrack[...]'``)."""

    ARM = "arm"
    DYNAMICS = "dynamics"
    NATNET = "natnet"
    MOCAP = "mocap"
    LOGS = "logs"


@dataclass(frozen=True)
class ExtraSpec:
    """One extra: its requirements (as in ``pyproject.toml``) and the module each provides.

    Attributes:
        requirements: the pip requirement strings, in ``pyproject.toml``'s order.
        modules: importable top-level module per requirement (``pin`` provides ``pinocchio``).
    """

    requirements: tuple[str, ...]
    modules: tuple[str, ...]

    def requirement_of(self, module: str) -> str:
        """The requirement that provides ``module`` (its top-level name)."""
        top = module.split(".")[0]
        for requirement, provided in zip(self.requirements, self.modules, strict=True):
            if provided == top:
                return requirement
        raise KeyError(module)


#: Every optional extra with its requirements and the modules they provide.
EXTRAS: dict[Extra, ExtraSpec] = {
    Extra.ARM: ExtraSpec(("pin>=2.7",), ("pinocchio",)),
    Extra.DYNAMICS: ExtraSpec(("pin>=2.7",), ("pinocchio",)),
    Extra.NATNET: ExtraSpec(("natnet>=0.3",), ("natnet",)),
    Extra.MOCAP: ExtraSpec(("motioncapture>=1.1",), ("motioncapture",)),
    Extra.LOGS: ExtraSpec(
        ("mcap>=1.1", "mcap-ros2-support>=0.5", "foxglove-sdk>=0.30"),
        ("mcap", "mcap_ros2", "foxglove"),
    ),
}


class MissingExtraError(ParameterError, LogError):
    """An optional module is missing: ``extra`` names the extra, ``module`` the module.

    A :class:`~lbrtrack.errors.ParameterError` and a :class:`~lbrtrack.errors.LogError` (the
    MCAP readers and writers raised the latter before), so the command line prints one line
    and exits with status 2."""

    def __init__(self, message: str, *, extra: Extra, module: str) -> None:
        super().__init__(message)
        self.extra = extra
        self.module = module


def install_line(extra: Extra) -> str:
    """``pip install 'lbrtrack[EXTRA]'`` for ``extra``."""
    return f"pip install 'lbrtrack[{extra.value}]'"


def require_extra(module: str, extra: Extra, what: str) -> ModuleType:
    """Import ``module`` (a dotted name is fine) of ``extra``; missing, a
    :class:`MissingExtraError` in one line naming ``what`` (the command or feature that needs
    it), the extra, the module and both install lines."""
    try:
        return importlib.import_module(module)
    except ImportError:
        spec = EXTRAS[extra]
        top = module.split(".")[0]
        requirement = spec.requirement_of(top)
        raise MissingExtraError(
            f"{what} needs the '{extra.value}' extra ({top}): {install_line(extra)}"
            f" (or pip install '{requirement}')",
            extra=extra,
            module=top,
        ) from None
