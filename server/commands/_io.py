"""Output conventions shared by every sub-command.

With ``--json`` stdout holds exactly one JSON object; progress and logs always go to stderr.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from typing import Any

import numpy as np

from core.errors import InvalidOption
from core.maps import OccupancyGrid

log = logging.getLogger("carga")


def _plain(value: Any) -> Any:
    """Make numpy scalars/arrays and non-finite floats JSON-safe (NaN/inf become null)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def emit_json(obj: dict[str, Any]) -> None:
    """Print one JSON object on stdout."""
    sys.stdout.write(json.dumps(_plain(obj)) + "\n")
    sys.stdout.flush()


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """Add the standard ``--json`` flag."""
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def parse_floats(text: str, count: tuple[int, ...], what: str) -> tuple[float, ...]:
    """Parse ``"x,y[,θ]"``-style arguments, with an error that says what is expected."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{what}: expected numbers separated by commas, got {text!r}"
        ) from None
    if len(values) not in count:
        raise argparse.ArgumentTypeError(
            f"{what}: expected {' or '.join(map(str, count))} comma-separated numbers, got {text!r}"
        )
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{what}: numbers must be finite, got {text!r}")
    return values


def pose_or_station_arg(text: str) -> tuple[float, ...] | str:
    """``x,y[,theta]`` in metres / radians, or a station name resolved once the map is loaded."""
    parts = text.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        if len(parts) == 1 and text.strip():
            return text.strip()
        raise argparse.ArgumentTypeError(
            f"expected x,y[,theta] in metres/radians or a station name, got {text!r}"
        ) from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected 2 or 3 finite numbers, got {text!r}")
    return values


def resolve_station(
    value: tuple[float, ...] | str, grid: OccupancyGrid, what: str
) -> tuple[float, ...]:
    """Numbers as given; a station name as its (x, y, theta) on ``grid``."""
    if not isinstance(value, str):
        return value
    if value not in grid.stations:
        known = ", ".join(sorted(grid.stations)) or "none"
        raise InvalidOption(f"--{what} {value!r}: no such station on the map (stations: {known})")
    return tuple(grid.stations[value])
