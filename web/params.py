"""What the GUI can tune: each planner's and controller's parameters, from core's catalogue.

The descriptions (type, default, help, unit, bounds) are :mod:`core.params`' own, and what
the inputs hold is coerced by its :func:`~core.params.changed_params`: the same description
and coercion the REST API and the CLI use.
"""

from __future__ import annotations

from core.catalogue import CONTROLLERS, PLANNERS
from core.params import ParamSpec


def planner_params(name: str) -> tuple[ParamSpec, ...]:
    """The options planner ``name`` reads that have a concrete default (None, "the planner
    chooses", e.g. scaled with the map, has no GUI input and is left to the planner)."""
    return tuple(p for p in PLANNERS[name].param_specs if p.default is not None)


def controller_params(name: str) -> tuple[ParamSpec, ...]:
    """The parameters of controller ``name`` with their defaults."""
    return CONTROLLERS[name].param_specs
