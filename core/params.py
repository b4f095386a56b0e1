"""One description and one coercion of tunable parameters (planners, controllers, the plant).

A parameter class is a frozen pydantic dataclass whose fields are made with :func:`param`
(default, help text, unit, bounds). From it come

* :func:`param_specs`: what the REST API lists, the GUI shows and the CLI names, read from
  pydantic's JSON schema of the class (type, default, help, unit, bounds, choices);
* :func:`parse_params`: the one coercion, pydantic's ``TypeAdapter`` in lax mode, so the
  strings of the CLI (``kp=1.5``), the numbers of the GUI (``2.0`` for an int) and JSON
  values of the API all become the same typed, range-checked value; a bad one raises a
  :class:`~core.errors.CargaError` whose message names the parameter, its bound and its unit.

Plain (stdlib) dataclasses work too (their ``__post_init__`` checks run), so
:class:`~core.sim.plant.PlantOptions` goes through the same path.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

from pydantic import ConfigDict, Field, TypeAdapter, ValidationError
from pydantic.json_schema import JsonDict

from core.errors import CargaError, InvalidParameter

ParamValue = float | int | str | bool
ParamKind = Literal["number", "integer", "boolean", "string"]
#: The config every parameter class uses: unknown keys and NaN/inf are refused.
PARAMS_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)

P = TypeVar("P")


def param(
    default: ParamValue | None,
    help: str,
    *,
    unit: str = "",
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> Any:
    """A parameter field: default, help text, unit (SI, or ``1/s``-style for gains), bounds.

    Args:
        default: the value when none is given; None means "the algorithm chooses" (e.g.
            scaled with the map).
        help: what it does, one line.
        unit: the unit of the value ("" for plain numbers and flags).
        ge, gt, le, lt: inclusive / exclusive bounds, checked on every construction.
    """
    extra: JsonDict | None = {"unit": unit} if unit else None
    bounds: dict[str, Any] = {"ge": ge, "gt": gt, "le": le, "lt": lt}
    return Field(default=default, description=help, json_schema_extra=extra, **bounds)


@dataclass(frozen=True)
class ParamSpec:
    """One tunable parameter as every front end shows it.

    Args:
        name: the key in ``key=value``, REST requests and the GUI.
        kind: its JSON type.
        default: its default (None: the algorithm chooses).
        help: what it does.
        unit: its unit ("" when it has none).
        minimum, maximum: its bounds (None: unbounded on that side).
        exclusive_minimum, exclusive_maximum: the bound itself is not allowed.
        choices: the allowed values of a string parameter, empty when free.
        nullable: None is allowed (and means "the algorithm chooses").
    """

    name: str
    kind: ParamKind
    default: ParamValue | None
    help: str = ""
    unit: str = ""
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    choices: tuple[str, ...] = ()
    nullable: bool = False

    def bounds_text(self) -> str:
        """The bounds as a reader writes them, e.g. ``> 0 and ≤ 30 s``."""
        parts = []
        if self.minimum is not None:
            parts.append(f"{'>' if self.exclusive_minimum else '≥'} {_num(self.minimum)}")
        if self.maximum is not None:
            parts.append(f"{'<' if self.exclusive_maximum else '≤'} {_num(self.maximum)}")
        return " and ".join(parts) + (f" {self.unit}" if parts and self.unit else "")


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


_ADAPTERS: dict[type, TypeAdapter[Any]] = {}
_SPECS: dict[type, tuple[ParamSpec, ...]] = {}


def _adapter(params_type: type) -> TypeAdapter[Any]:
    if params_type not in _ADAPTERS:
        _ADAPTERS[params_type] = TypeAdapter(params_type)
    return _ADAPTERS[params_type]


def _spec(name: str, prop: dict[str, Any]) -> ParamSpec:
    """A :class:`ParamSpec` from one property of pydantic's JSON schema."""
    variants = prop.get("anyOf", [prop])
    nullable = any(v.get("type") == "null" for v in variants)
    body = next((v for v in variants if v.get("type") != "null"), prop)
    kind: ParamKind = body.get("type", "string")
    lo, hi = body.get("minimum"), body.get("maximum")
    xlo, xhi = body.get("exclusiveMinimum"), body.get("exclusiveMaximum")
    return ParamSpec(
        name=name,
        kind=kind,
        default=prop.get("default"),
        help=prop.get("description", ""),
        unit=prop.get("unit", ""),
        minimum=xlo if xlo is not None else lo,
        maximum=xhi if xhi is not None else hi,
        exclusive_minimum=xlo is not None,
        exclusive_maximum=xhi is not None,
        choices=tuple(str(c) for c in body.get("enum", ()) if isinstance(c, str)),
        nullable=nullable,
    )


def param_specs(params_type: type) -> tuple[ParamSpec, ...]:
    """The parameter descriptions of a parameter dataclass, in field order."""
    if params_type not in _SPECS:
        props = _adapter(params_type).json_schema()["properties"]
        _SPECS[params_type] = tuple(_spec(name, prop) for name, prop in props.items())
    return _SPECS[params_type]


_KIND_WORDS = {
    "number": "a finite float (a number)",
    "integer": "an integer",
    "boolean": "true or false",
    "string": "a string",
}


def _explain(err: ValidationError, specs: Mapping[str, ParamSpec]) -> str:
    """One sentence per failed field: which parameter, what it must be, what it got."""
    lines = []
    for e in err.errors():
        name = str(e["loc"][0]) if e["loc"] else ""
        spec = specs.get(name)
        got = e.get("input")
        if spec is None or e["type"] == "value_error":  # a class's own cross-field check
            lines.append(str(e.get("ctx", {}).get("error", e["msg"])))
            continue
        kind = e["type"]
        if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            want = spec.bounds_text()
            limit = " (its limit)" if kind.startswith("less") else ""
            lines.append(f"parameter {name} must be {want}{limit}; got {got!r}")
        elif kind == "literal_error":
            lines.append(f"parameter {name} must be one of {', '.join(spec.choices)}; got {got!r}")
        else:
            lines.append(f"parameter {name} must be {_KIND_WORDS[spec.kind]}; got {got!r}")
    return "; ".join(lines)


def parse_params(
    params_type: type[P],
    values: Mapping[str, object],
    error: type[CargaError] = InvalidParameter,
) -> P:
    """Build a parameter dataclass from overrides (strings from the CLI, GUI or JSON values).

    Unknown keys, values of the wrong type and values out of bounds raise ``error`` (an
    :class:`~core.errors.InvalidParameter` unless the caller names another) with the known
    keys, the expected type or the bound.
    """
    specs = {s.name: s for s in param_specs(params_type)}
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise error(f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(specs))}")
    try:
        parsed: P = _adapter(params_type).validate_python(dict(values))
    except ValidationError as err:
        raise error(_explain(err, specs)) from None
    return parsed


def changed_params(params_type: type, values: Mapping[str, object]) -> dict[str, ParamValue]:
    """The coerced values of ``values`` that differ from their defaults (what a request sends).

    Raises like :func:`parse_params` on a bad value.
    """
    parsed: object = parse_params(params_type, values)
    out: dict[str, ParamValue] = {}
    for spec in param_specs(params_type):
        value = getattr(parsed, spec.name)
        if spec.name in values and value != spec.default and value is not None:
            out[spec.name] = value
    return out
