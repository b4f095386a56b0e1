"""Plant options from the command line (``--plant-option key=value``, ``--payload-kg``)."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence

from core.control.base import param_specs, parse_params
from core.errors import InvalidParameter
from core.sim.plant import PlantOptions


def add_plant_flags(parser: argparse.ArgumentParser) -> None:
    """Add ``--payload-kg`` and repeatable ``--plant-option key=value``."""
    names = ", ".join(s.name for s in param_specs(PlantOptions))
    parser.add_argument("--payload-kg", type=float, default=None, help="carried mass (kg)")
    parser.add_argument(
        "--plant-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"simulator option (repeatable, on top of the plant profile); keys: {names}",
    )


def split_pairs(pairs: Sequence[str], what: str) -> dict[str, str]:
    """``["a=1", "b=x"]`` → ``{"a": "1", "b": "x"}`` with an error naming a bad item."""
    out: dict[str, str] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InvalidParameter(f"{what}: expected KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def plant_options(args: argparse.Namespace, base: PlantOptions | None = None) -> PlantOptions:
    """The :class:`PlantOptions` the flags ask for, on top of ``base`` (defaults otherwise).

    Pass a profile as ``base`` (``plant_profile(args.plant)``) so that ``--plant-option``
    values refine it instead of being replaced by it.
    """
    values: dict[str, object] = dataclasses.asdict(base) if base is not None else {}
    values.update(split_pairs(args.plant_option, "--plant-option"))
    if args.payload_kg is not None:
        values["payload_kg"] = args.payload_kg
    return parse_params(PlantOptions, values)
