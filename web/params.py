"""What the GUI can tune: each planner's and controller's parameters, from core's registries."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from core.control.registry import CONTROLLERS
from core.planning import PLANNERS, PlanOptions

ParamValue = float | int | str | bool

#: Options with a fixed set of values (``PlanOptions`` types them as Literal).
_PLANNER_CHOICES: dict[str, tuple[str, ...]] = {"steering": ("straight", "dubins")}


@dataclass(frozen=True)
class Param:
    """One tunable value: its name, default (whose type is the parameter's), help and choices."""

    name: str
    default: ParamValue
    help: str = ""
    choices: tuple[str, ...] = ()


def planner_params(name: str) -> tuple[Param, ...]:
    """The options planner ``name`` reads that have a concrete default (None = "scaled with
    the map" is left to the planner)."""
    used = PLANNERS[name]().options_used
    defaults = PlanOptions()
    out = []
    for f in dataclasses.fields(PlanOptions):
        value = getattr(defaults, f.name)
        if f.name in used and isinstance(value, (bool, int, float, str)):
            out.append(Param(f.name, value, choices=_PLANNER_CHOICES.get(f.name, ())))
    return tuple(out)


def controller_params(name: str) -> tuple[Param, ...]:
    """The parameters of controller ``name`` with their defaults."""
    return tuple(Param(p.name, p.default, p.help, p.choices) for p in CONTROLLERS[name].params)


def changed(params: tuple[Param, ...], values: Mapping[str, ParamValue]) -> dict[str, ParamValue]:
    """The values that differ from their defaults, cast to the default's type."""
    out: dict[str, ParamValue] = {}
    for p in params:
        if p.name not in values:
            continue
        value = values[p.name]
        if isinstance(p.default, bool):
            value = bool(value)
        elif isinstance(p.default, int):
            value = int(value)
        elif isinstance(p.default, float):
            value = float(value)
        if value != p.default:
            out[p.name] = value
    return out
