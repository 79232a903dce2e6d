"""One exception hierarchy for rotorsmc.

Every error raised on bad input names the offending field and its value, so the CLI can print
one line and exit non-zero without a traceback.
"""

from __future__ import annotations


class RotorsmcError(Exception):
    """Base class of every error rotorsmc raises on purpose."""


class ConfigError(RotorsmcError, ValueError):
    """A parameter, scenario or sweep field is invalid.

    Parameters
    ----------
    field
        Dotted path of the field, e.g. ``"vehicle.mass"``.
    value
        The offending value (shown with ``repr``).
    reason
        What is wrong with it, phrased to follow "field = value: ".
    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field} = {value!r}: {reason}")


class DesignError(RotorsmcError):
    """A controller design (LMI) could not be solved; carries the solver status."""

    def __init__(self, message: str, status: str | None = None) -> None:
        self.status = status
        super().__init__(message if status is None else f"{message} (solver status: {status})")


class SimulationError(RotorsmcError):
    """A simulation could not be set up (divergence is a status, never this error)."""
