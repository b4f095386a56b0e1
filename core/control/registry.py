"""The controllers by name: the name is what the CLI, the REST API and the GUI use."""

from __future__ import annotations

from collections.abc import Mapping

from core.control import kanayama, kanayama_pred, pid, pid2dof
from core.control.base import Controller, ControllerSpec
from core.errors import InvalidParameter
from core.robot import P3DX, RobotModel

#: name → how to build it; ``pid`` and ``pid2dof`` are the thesis', the rest stronger laws.
CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec for spec in (pid.SPEC, pid2dof.SPEC, kanayama.SPEC, kanayama_pred.SPEC)
}

#: The thesis' two controllers; every other registered name is a "stronger" one.
THESIS_CONTROLLERS: tuple[str, ...] = ("pid", "pid2dof")


def controller_spec(name: str) -> ControllerSpec:
    """The registry entry of controller ``name``; an unknown name raises ``InvalidParameter``
    listing the known ones."""
    spec = CONTROLLERS.get(name)
    if spec is None:
        raise InvalidParameter(
            f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}"
        )
    return spec


def make_controller(
    name: str,
    model: RobotModel = P3DX,
    cycle_s: float = 0.1,
    params: Mapping[str, object] | None = None,
) -> Controller:
    """A fresh controller by registry name, with parameter overrides (``key → value``)."""
    return controller_spec(name).create(model, cycle_s, params)
