"""Errors the engine raises on purpose (bad scenes raise pydantic.ValidationError)."""

from __future__ import annotations


class Tsunami2DError(Exception):
    """Base of the engine's own errors."""


class SceneFileError(Tsunami2DError, ValueError):
    """A scene file that cannot be read as JSON; the message names the file, line and column.
    (A ValueError, as json.JSONDecodeError was, for callers that caught that.)"""


class SceneTooLarge(Tsunami2DError):
    """A scene too big for this machine (memory) or for the stated time limit; the message
    gives the estimate and the fix."""


class NumericalInstability(Tsunami2DError):
    """The run went numerically wrong and was stopped before writing garbage.

    ``report`` holds the diagnosis: quantity, value, limit, time, step, zones, time step, fix.
    """

    def __init__(self, message: str, report: dict[str, object]) -> None:
        super().__init__(message)
        self.report = report


class TurnOnFailed(NumericalInstability):
    """Gravity turn-on did not reach an acceptable equilibrium."""
