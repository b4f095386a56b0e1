"""What a client sends, checked on the server before use.

viser applies any value a client sends (a dropdown value outside its options, a number
outside its min/max, NaN); the panel reads its inputs through these checks, which raise a
:class:`~core.errors.CargaError` that names the value and what it must be. The algorithm
parameters go through core's own coercion (:func:`core.params.changed_params`: the bounds,
types and finiteness of the catalogue, the same the REST API and the CLI use).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import viser

from core.errors import InvalidParameter, OutOfMap
from core.geometry import Pose
from core.params import ParamSpec, ParamValue, changed_params


def checked_choice(value: str, options: Sequence[str], what: str) -> str:
    """``value`` if it is one of ``options``; else InvalidParameter naming them."""
    if value not in options:
        raise InvalidParameter(f"{what} {value!r} is not one of {', '.join(options)}")
    return value


def checked_number(handle: viser.GuiNumberHandle, what: str) -> float:
    """A number input's value, finite and within the input's own min/max."""
    value = float(handle.value)
    low, high = handle.min, handle.max
    if not math.isfinite(value):
        raise InvalidParameter(f"{what} must be a finite number; got {value}")
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = [f"≥ {low:g}"] if low is not None else []
        bounds += [f"≤ {high:g}"] if high is not None else []
        raise InvalidParameter(f"{what} must be {' and '.join(bounds)}; got {value:g}")
    return value


def pose_of(
    x: viser.GuiNumberHandle, y: viser.GuiNumberHandle, deg: viser.GuiNumberHandle, what: str
) -> Pose:
    """The pose three inputs (x m, y m, heading °) describe, each checked."""
    for handle, name in ((x, "x (m)"), (y, "y (m)")):
        if not math.isfinite(float(handle.value)):
            raise OutOfMap(f"{what} {name} must be a finite number; got {handle.value}")
    heading_deg = checked_number(deg, f"{what} θ (°)")
    return Pose(float(x.value), float(y.value), math.radians(heading_deg))


class ParamBox:
    """The inputs of one algorithm's parameters inside a folder, rebuilt on a new choice."""

    def __init__(self, gui: viser.GuiApi, folder: viser.GuiFolderHandle) -> None:
        self._gui = gui
        self._folder = folder
        self._params_type: type | None = None
        self._inputs: dict[str, Any] = {}

    def show(self, params_type: type, params: tuple[ParamSpec, ...]) -> None:
        """Inputs for ``params`` (some fields of ``params_type``), at their defaults."""
        for handle in self._inputs.values():
            handle.remove()
        self._inputs = {}
        self._params_type = params_type
        with self._folder:
            for p in params:
                self._inputs[p.name] = self._input(p)

    def _input(self, p: ParamSpec) -> Any:
        hint = (p.help + (f" ({p.unit})" if p.unit else "")) or None
        if p.kind == "boolean":
            return self._gui.add_checkbox(p.name, bool(p.default), hint=hint)
        if p.kind == "string":
            options = p.choices or (str(p.default),)
            return self._gui.add_dropdown(p.name, options, initial_value=str(p.default), hint=hint)
        step = 1 if p.kind == "integer" else 0.001
        value = float(p.default) if p.default is not None else 0.0
        return self._gui.add_number(
            p.name, value, min=p.minimum, max=p.maximum, step=step, hint=hint
        )

    def values(self) -> dict[str, ParamValue]:
        """The values that differ from the defaults, coerced and checked against their
        bounds by core: a bad one raises a CargaError naming the parameter and its bound."""
        if self._params_type is None:
            return {}
        return changed_params(self._params_type, {n: h.value for n, h in self._inputs.items()})
