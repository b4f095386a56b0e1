"""Named stations (home, dock, pick-up, drop-off, goal) kept in ``<map>.stations.yaml``.

File format (poses in the map frame; x, y in metres, theta in radians)::

    stations:
      home:     {x: 0.35, y: 3.05, theta: 0.0, kind: home}
      pickup_1: {x: 4.0,  y: 2.0,  theta: 1.5708}        # kind from the name prefix

``kind`` is one of ``home``, ``dock``, ``pickup``, ``dropoff``, ``goal``; when left out it is
taken from the name (``home…``, ``dock…``, ``pickup…``, ``dropoff…``), else ``goal``.
``theta`` defaults to 0. ``load_map`` reads the file beside a map automatically.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal, cast, get_args

from core.geometry import Pose
from core.maps._yamldoc import read_yaml, yaml_float
from core.maps.grid import OccupancyGrid

StationKind = Literal["home", "dock", "pickup", "dropoff", "goal"]
STATION_KINDS: tuple[StationKind, ...] = get_args(StationKind)
STATIONS_SUFFIX = ".stations.yaml"
_PLAIN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")


@dataclass(frozen=True)
class Station:
    """A named pose on a map.

    Args:
        name: unique name, e.g. ``pickup_1``.
        x_m, y_m: position in the map frame in metres.
        theta_rad: heading the robot should end with, in radians.
        kind: what the station is for.
    """

    name: str
    x_m: float
    y_m: float
    theta_rad: float = 0.0
    kind: StationKind = "goal"

    @property
    def pose(self) -> Pose:
        """The station as a ``Pose``."""
        return Pose(self.x_m, self.y_m, self.theta_rad)


def infer_kind(name: str) -> StationKind:
    """The kind a station name implies by its prefix (``goal`` when none matches)."""
    low = name.lower()
    for kind in ("home", "dock", "pickup", "dropoff"):
        if low.startswith(kind):
            return cast(StationKind, kind)
    return "goal"


def stations_path_for(map_path: Path | str) -> Path:
    """Where the stations file of a map lives: ``<dir>/<stem>.stations.yaml``."""
    p = Path(map_path)
    return p.with_name(p.stem + STATIONS_SUFFIX)


def load_stations(path: Path | str) -> list[Station]:
    """Read a stations file; a malformed entry raises ``MapFormatError`` naming its line."""
    doc = read_yaml(path)
    if doc.data is None:
        return []
    entries = doc.mapping("stations") if doc.get("stations") is not None else None
    if entries is None:
        raise doc.error("expected a top-level key 'stations:' mapping names to poses")
    out: list[Station] = []
    for name in entries:
        if not isinstance(name, str) or not name:
            raise doc.error(f"station names must be texts, got {name!r}", "stations")
        doc.mapping("stations", name)
        kind = doc.text("stations", name, "kind", default=infer_kind(name))
        if kind not in STATION_KINDS:
            raise doc.error(
                f"station '{name}': kind must be one of {', '.join(STATION_KINDS)}; got {kind!r}",
                "stations",
                name,
                "kind",
            )
        out.append(
            Station(
                name,
                doc.number("stations", name, "x"),
                doc.number("stations", name, "y"),
                doc.number("stations", name, "theta", default=0.0),
                cast(StationKind, kind),
            )
        )
    return out


def save_stations(stations: Iterable[Station], path: Path | str, comment: str = "") -> None:
    """Write a stations file (one flow mapping per line, ``repr`` floats so it round-trips)."""
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [
        "# carga stations: x, y in metres and theta in radians, in the map frame",
        "stations:",
    ]
    for s in stations:
        # A JSON string is a valid YAML double-quoted scalar, so any name survives.
        key = s.name if _PLAIN_NAME.fullmatch(s.name) else json.dumps(s.name)
        lines.append(
            f"  {key}: "
            f"{{x: {yaml_float(s.x_m)}, y: {yaml_float(s.y_m)}, "
            f"theta: {yaml_float(s.theta_rad)}, kind: {s.kind}}}"
        )
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def grid_stations(grid: OccupancyGrid) -> list[Station]:
    """The grid's stations as ``Station`` values (kind inferred where the grid has none)."""
    out = []
    for name, (x, y, th) in grid.stations.items():
        kind = grid.station_kinds.get(name) or infer_kind(name)
        out.append(Station(name, x, y, th, cast(StationKind, kind)))
    return out


def with_stations(grid: OccupancyGrid, stations: Iterable[Station]) -> OccupancyGrid:
    """A copy of the grid with these stations added (replacing any of the same name)."""
    poses = dict(grid.stations)
    kinds = dict(grid.station_kinds)
    for s in stations:
        if not all(math.isfinite(v) for v in (s.x_m, s.y_m, s.theta_rad)):
            raise ValueError(f"station {s.name!r} has a non-finite pose")
        poses[s.name] = (s.x_m, s.y_m, s.theta_rad)
        kinds[s.name] = s.kind
    return replace(grid, stations=poses, station_kinds=kinds)
