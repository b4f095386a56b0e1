"""The ``Controller`` protocol and the parameter descriptions every controller publishes.

A controller is stepped once per robot cycle: it is handed the cycle time, the robot's
report (odometric pose, measured speeds) and the reference, and answers with the command to
send now. Parameters are a frozen dataclass per controller whose fields carry a ``help``
text in their metadata; :func:`param_specs` turns them into the list the CLI and the server
show, and :func:`parse_params` builds them from ``key=value`` strings.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, get_args, get_type_hints

from core.errors import InvalidParameter
from core.geometry import Pose
from core.messages import DriveCommand, Observation, WheelCommand
from core.robot import RobotModel
from core.trajectory import Reference

Command = DriveCommand | WheelCommand
ParamValue = float | int | str | bool


class Controller(Protocol):
    """A trajectory-tracking law stepped once per cycle."""

    def reset(self, start: Pose) -> None:
        """Forget all state; the robot is at rest at ``start``."""

    def command(self, t_s: float, obs: Observation, ref: Reference) -> Command:
        """The command to send at time ``t_s`` (s since the reference started).

        Args:
            t_s: time on the reference's clock for which the command is computed.
            obs: the robot's latest report (odometric pose, measured speeds).
            ref: the reference being tracked (controllers may sample it ahead of ``t_s``).
        """
        ...


@dataclass(frozen=True)
class ParamSpec:
    """One tunable parameter: what the server lists and the CLI accepts.

    Args:
        name: key used in ``key=value`` and in REST requests.
        default: default value (its type is the parameter's type).
        help: what it does, with its unit.
        choices: allowed values of a string parameter, empty when free.
    """

    name: str
    default: ParamValue
    help: str
    choices: tuple[str, ...] = ()


P = TypeVar("P")


def param(default: ParamValue, help: str) -> Any:
    """A dataclass field with a ``help`` text (use in a controller's parameter class)."""
    return dataclasses.field(default=default, metadata={"help": help})


def param_specs(params_type: type) -> tuple[ParamSpec, ...]:
    """The parameter descriptions of a controller's parameter dataclass."""
    hints = get_type_hints(params_type)
    specs = []
    for f in dataclasses.fields(params_type):
        choices = tuple(str(c) for c in get_args(hints[f.name]) if isinstance(c, str))
        specs.append(ParamSpec(f.name, f.default, f.metadata.get("help", ""), choices))  # type: ignore[arg-type]
    return tuple(specs)


def _coerce(name: str, raw: object, default: ParamValue, choices: tuple[str, ...]) -> ParamValue:
    """``raw`` (a string from the CLI or a JSON value) as the type of ``default``."""
    try:
        if isinstance(default, bool):
            if isinstance(raw, str):
                if raw.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(raw)
                return raw.lower() in ("true", "1", "yes")
            return bool(raw)
        if isinstance(default, int):
            return int(str(raw))
        if isinstance(default, float):
            value = float(str(raw))
            if not math.isfinite(value):
                raise ValueError(raw)
            return value
    except ValueError:
        kind = type(default).__name__
        raise InvalidParameter(f"parameter {name} must be a finite {kind}; got {raw!r}") from None
    text = str(raw)
    if choices and text not in choices:
        raise InvalidParameter(
            f"parameter {name} must be one of {', '.join(choices)}; got {text!r}"
        )
    return text


def parse_params(params_type: type[P], values: Mapping[str, object]) -> P:
    """Build a parameter dataclass from overrides (strings or values).

    Unknown keys and bad values raise :class:`~core.errors.InvalidParameter` naming the
    known keys or the expected type; works for any dataclass of plain fields (also
    :class:`~core.sim.plant.PlantOptions`).
    """
    specs = {s.name: s for s in param_specs(params_type)}
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise InvalidParameter(
            f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(specs))}"
        )
    kwargs = {k: _coerce(k, v, specs[k].default, specs[k].choices) for k, v in values.items()}
    try:
        return params_type(**kwargs)
    except ValueError as err:  # a dataclass's own range check
        raise InvalidParameter(str(err)) from None


@dataclass(frozen=True)
class ControllerSpec:
    """A registry entry: how to build a controller by name.

    Args:
        name: the name the CLI, REST API and GUI use.
        summary: one line saying what the law is.
        params_type: the controller's parameter dataclass.
        build: ``build(model, cycle_s, params) -> Controller``.
    """

    name: str
    summary: str
    params_type: type
    build: Callable[[RobotModel, float, Any], Controller]

    @property
    def params(self) -> tuple[ParamSpec, ...]:
        """Parameter descriptions with their defaults."""
        return param_specs(self.params_type)

    def create(
        self,
        model: RobotModel,
        cycle_s: float = 0.1,
        overrides: Mapping[str, object] | None = None,
    ) -> Controller:
        """A fresh controller for ``model`` stepped every ``cycle_s`` with ``overrides``."""
        try:
            params: Any = parse_params(self.params_type, overrides or {})
            return self.build(model, cycle_s, params)
        except ValueError as err:
            raise InvalidParameter(f"controller {self.name}: {err}") from None
