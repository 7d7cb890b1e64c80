"""Exception types shared by every subpackage.

Every error a user can cause (a bad file, a bad key, an impossible request) is an
:class:`LbrtrackError`; the command line prints its message to stderr and exits non-zero.
"""

__all__ = [
    "DesignError",
    "FieldError",
    "FitError",
    "LbrtrackError",
    "LogError",
    "ParameterError",
]


class LbrtrackError(Exception):
    """Base class of every error that a user's input can cause."""


class ParameterError(LbrtrackError, ValueError):
    """A parameter set, parameter file or configuration value is invalid."""


class DesignError(LbrtrackError, ValueError):
    """A controller design request cannot be met (e.g. unstable or too few poles)."""


class LogError(LbrtrackError, ValueError):
    """A recorded log (CSV) is malformed or unusable for the requested analysis."""


class FitError(LbrtrackError):
    """A fit that cannot succeed on the data it was given (the log's content is not what the
    model describes: parameters outside physics, a diverging fit). The command line exits with
    :attr:`exit_status` 1 (it ran, and did not do its job), not the 2 of a bad input."""

    exit_status = 1


class FieldError(ParameterError):
    """A ParameterError about one named field of a description (``field``: its name;
    ``problem``: what is wrong, without the owner's name, e.g. ``"must be > 0 s, got -1"``), so
    the command line can name its own option instead: ``--duration: must be > 0 s, got -1``."""

    def __init__(self, message: str, *, field: str, problem: str) -> None:
        super().__init__(message)
        self.field = field
        self.problem = problem
