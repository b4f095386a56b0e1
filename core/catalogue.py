"""The one catalogue of algorithms: every planner and controller by name, and the defaults.

The REST literals, the settings' validation, the GUI's dropdowns, ``/planners`` and
``/controllers`` and the CLI choices are all generated from here, so a new planner or
controller is added in one place (its module's spec, listed in its registry).

``PlannerName`` and ``ControllerName`` are ``Literal`` types of the registered names for
pydantic (schemas, settings); static type checkers see ``str``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from core.control.base import ControllerSpec
from core.control.registry import CONTROLLERS, controller_spec
from core.planning.base import PlannerSpec
from core.planning.registry import PLANNERS, planner_spec

#: The planner of a mission unless the request names one.
DEFAULT_PLANNER = "hybrid_astar"
#: The controller of a mission unless the request names one.
DEFAULT_CONTROLLER = "kanayama-pred"

__all__ = [
    "CONTROLLERS",
    "DEFAULT_CONTROLLER",
    "DEFAULT_PLANNER",
    "PLANNERS",
    "ControllerName",
    "ControllerSpec",
    "PlannerName",
    "PlannerSpec",
    "controller_names",
    "controller_spec",
    "planner_names",
    "planner_spec",
]


def planner_names() -> tuple[str, ...]:
    """The planners' names, in catalogue order."""
    return tuple(PLANNERS)


def controller_names() -> tuple[str, ...]:
    """The controllers' names, in catalogue order."""
    return tuple(CONTROLLERS)


if TYPE_CHECKING:
    PlannerName = str
    ControllerName = str
else:
    PlannerName = Literal[planner_names()]
    ControllerName = Literal[controller_names()]

for _name, _names in ((DEFAULT_PLANNER, PLANNERS), (DEFAULT_CONTROLLER, CONTROLLERS)):
    if _name not in _names:  # a renamed algorithm must not leave a dangling default
        raise ImportError(f"catalogue default {_name!r} is not registered")
