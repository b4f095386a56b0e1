"""The ``Controller`` protocol and the registry entry of a controller.

A controller is stepped once per robot cycle: it is handed the cycle time, the robot's
report (odometric pose, measured speeds) and the reference, and answers with the command to
send now. Parameters are a frozen pydantic dataclass per controller made with
:func:`core.params.param` (help, unit, bounds); :mod:`core.params` describes and coerces
them for the CLI, the REST API and the GUI alike.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from core.errors import InvalidParameter
from core.geometry import Pose
from core.messages import DriveCommand, Observation, WheelCommand
from core.params import ParamSpec, ParamValue, param, param_specs, parse_params
from core.robot import RobotModel
from core.trajectory import Reference

Command = DriveCommand | WheelCommand
__all__ = ["Command", "Controller", "ControllerSpec", "ParamSpec", "ParamValue", "param",
           "param_specs", "parse_params"]  # fmt: skip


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
class ControllerSpec:
    """A registry entry: how to build a controller by name.

    Args:
        name: the name the CLI, REST API and GUI use.
        summary: one line saying what the law is.
        params: the controller's parameter dataclass (fields made with ``param``).
        build: ``build(model, cycle_s, params) -> Controller``.
    """

    name: str
    summary: str
    params: type
    build: Callable[[RobotModel, float, Any], Controller]

    @property
    def param_specs(self) -> tuple[ParamSpec, ...]:
        """Parameter descriptions with their defaults, units and bounds."""
        return param_specs(self.params)

    def create(
        self,
        model: RobotModel,
        cycle_s: float = 0.1,
        overrides: Mapping[str, object] | None = None,
    ) -> Controller:
        """A fresh controller for ``model`` stepped every ``cycle_s`` with ``overrides``."""
        try:
            params: Any = parse_params(self.params, overrides or {})
            return self.build(model, cycle_s, params)
        except ValueError as err:
            raise InvalidParameter(f"controller {self.name}: {err}") from None
