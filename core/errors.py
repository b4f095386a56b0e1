"""The one exception family of carga; the API and the CLI map these to statuses in one place.

Each error also subclasses the builtin it refines, so callers that know nothing of carga
still catch it as a ``ValueError``, ``RuntimeError`` or ``TimeoutError``.
"""

from __future__ import annotations


class CargaError(Exception):
    """Base of every error carga raises on purpose; the message says what to fix."""

    @property
    def kind(self) -> str:
        """The error's class name, as reported in JSON (``{"kind": "NoPath"}``)."""
        return type(self).__name__


class MapFormatError(CargaError, ValueError):
    """A map file is malformed; the message names the file, the line and what was expected."""


class PlanningError(CargaError):
    """Base of the planners' failures."""


class StartOccupied(PlanningError, ValueError):
    """The start pose lies in an occupied (or inflated) cell."""


class GoalOccupied(PlanningError, ValueError):
    """The goal pose lies in an occupied (or inflated) cell."""


class OutOfMap(PlanningError, ValueError):
    """The start or the goal lies outside the map."""


class NoPath(PlanningError, RuntimeError):
    """No collision-free path joins start and goal."""


class PlanningTimeout(PlanningError, TimeoutError):
    """The planner's time or iteration budget ran out before a path was found."""


class RobotLinkError(CargaError, ConnectionError):
    """The link to the robot failed or was lost."""


class InvalidOption(PlanningError, ValueError):
    """A planning option is unknown to the chosen planner or out of its range."""


class InvalidParameter(CargaError, ValueError):
    """A controller, plant, identification or design parameter is unknown or out of range."""
