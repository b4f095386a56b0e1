"""MobileSim / Mapper3 / ARIA ``.map`` files: read, rasterise, write.

Facts used (ARIA's ``ArMap`` format, AriaCoda ``src/ArMap.cpp`` "MapFileFormat" and
``src/ArMapObject.cpp``): the first line is ``2D-Map`` (or ``2D-Map-Ex``…``-Ex4``); header lines
are ``Keyword: values``; ``LINES`` holds ``x1 y1 x2 y2`` segments and ``DATA`` holds ``x y``
points, all integers in **millimetres**; ``Cairn: Type x y theta "desc" icon "label" [x1 y1 x2 y2]``
are map objects with θ in **degrees**. A ``ForbiddenArea``'s rectangle corners are rotated by its
θ about the map origin (``ArMapObject::setFromTo``). Counts and bounds in the header are not
trusted; everything is computed from the data.

Rasterised at a chosen resolution: wall lines, points, ``ForbiddenLine`` and filled
``ForbiddenArea`` become OCCUPIED. ``Goal``/``GoalWithHeading`` (and types declared with
``MapInfo: GoalType``), ``Dock`` and ``RobotHome`` become stations. Sections with a sensor
prefix (``Name_LINES``, ``Name_DATA`` of the -Ex formats) are checked but not drawn.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from core.maps._yamldoc import map_error
from core.maps.grid import FREE, OccupancyGrid
from core.maps.limits import check_grid_cells
from core.maps.raster import mark_lines, mark_points, mark_polygon
from core.maps.stations import Station, StationKind, infer_kind, with_stations

FORMAT_TAGS = ("2D-Map", "2D-Map-Ex", "2D-Map-Ex2", "2D-Map-Ex3", "2D-Map-Ex4")
DEFAULT_RESOLUTION_M = 0.05


@dataclass(frozen=True)
class Cairn:
    """One ``Cairn:`` map object, in the file's units (mm, degrees)."""

    type: str
    x_mm: float
    y_mm: float
    theta_deg: float
    description: str = ""
    icon: str = "ICON"
    label: str = ""
    from_to_mm: tuple[float, float, float, float] | None = None
    line: int = 0

    def region_mm(self) -> NDArray[np.float64]:
        """The 4 corners (4×2 mm) of a from/to rectangle, rotated by θ about the map origin."""
        if self.from_to_mm is None:
            raise ValueError(f"{self.type} {self.label!r} has no from/to corners")
        fx, fy, tx, ty = self.from_to_mm
        corners = np.array([[fx, fy], [tx, fy], [tx, ty], [fx, ty]], dtype=np.float64)
        a = math.radians(self.theta_deg)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        return np.asarray(corners @ rot.T, dtype=np.float64)


@dataclass(frozen=True)
class MobileSimMap:
    """The content of a ``.map`` file (mm, degrees), before rasterisation."""

    path: Path | None
    format_tag: str
    lines_mm: NDArray[np.float64]
    points_mm: NDArray[np.float64]
    cairns: tuple[Cairn, ...]
    map_info: tuple[str, ...] = ()
    resolution_mm: float | None = None

    def _types(self, klass: str, builtin: tuple[str, ...]) -> set[str]:
        names = set(builtin)
        for info in self.map_info:
            parts = info.split()
            if parts and parts[0] == klass:
                names |= {p[5:] for p in parts[1:] if p.startswith("Name=")}
        return names | {n + "WithHeading" for n in names}

    def stations(self) -> list[Station]:
        """Goals, docks and the home as stations (metres, radians), with unique names."""
        goal_types = self._types("GoalType", ("Goal",))
        dock_types = self._types("DockType", ("Dock",))
        out: list[Station] = []
        used: set[str] = set()
        for c in self.cairns:
            kind: StationKind
            if c.type in goal_types:
                implied = infer_kind(c.label)
                kind = implied if implied in ("pickup", "dropoff") else "goal"
            elif c.type in dock_types:
                kind = "dock"
            elif c.type == "RobotHome":
                kind = "home"
            else:
                continue
            name = base = c.label or kind
            n = 2
            while name in used:
                name, n = f"{base}_{n}", n + 1
            used.add(name)
            th = math.radians(c.theta_deg)
            out.append(Station(name, c.x_mm / 1000.0, c.y_mm / 1000.0, th, kind))
        return out

    def obstacle_segments_mm(self) -> NDArray[np.float64]:
        """Wall lines plus ``ForbiddenLine`` segments (K×4 mm)."""
        extra = [c.from_to_mm for c in self.cairns if c.type == "ForbiddenLine" and c.from_to_mm]
        if not extra:
            return self.lines_mm
        return np.vstack([self.lines_mm, np.asarray(extra, dtype=np.float64)])

    def forbidden_areas_mm(self) -> list[NDArray[np.float64]]:
        """Each ``ForbiddenArea`` as its 4 corners (4×2 mm)."""
        return [c.region_mm() for c in self.cairns if c.type == "ForbiddenArea" and c.from_to_mm]

    def bounds_mm(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of every line, point, area and cairn, in mm."""
        xy = [self.lines_mm[:, 0:2], self.lines_mm[:, 2:4], self.points_mm]
        xy += self.forbidden_areas_mm()
        xy.append(np.array([[c.x_mm, c.y_mm] for c in self.cairns]).reshape(-1, 2))
        seg = self.obstacle_segments_mm()
        xy += [seg[:, 0:2], seg[:, 2:4]]
        allxy = np.vstack([a.reshape(-1, 2) for a in xy])
        if len(allxy) == 0:
            raise map_error(self.path or "<map>", None, "the map has no lines, points or cairns")
        lo, hi = allxy.min(axis=0), allxy.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def to_grid(
        self, resolution_m: float = DEFAULT_RESOLUTION_M, margin_m: float | None = None
    ) -> OccupancyGrid:
        """Rasterise at ``resolution_m``; the grid spans the content plus ``margin_m``.

        The origin is a multiple of the resolution, so one file gives the same cells each time.
        ``margin_m`` defaults to one cell.

        Raises:
            MapFormatError: the grid would exceed ``MAX_GRID_CELLS`` (the message gives the
                extent and a resolution that fits).
        """
        if not (math.isfinite(resolution_m) and resolution_m > 0):
            raise ValueError(f"resolution_m must be > 0; got {resolution_m}")
        res = float(resolution_m)
        pad = res if margin_m is None else float(margin_m)
        x0, y0, x1, y1 = (v / 1000.0 for v in self.bounds_mm())
        # Rounded so the origin prints cleanly (-5.6, not -5.6000000000000005).
        ox = round(math.floor((x0 - pad) / res) * res, 9)
        oy = round(math.floor((y0 - pad) / res) * res, 9)
        nx = math.floor((x1 + pad - ox) / res) + 1
        ny = math.floor((y1 + pad - oy) / res) + 1
        check_grid_cells(self.path or "<map>", nx, ny, res)
        cells = np.full((ny, nx), FREE, dtype=np.uint8)
        origin = (ox, oy)
        mark_lines(cells, origin, res, self.obstacle_segments_mm() / 1000.0)
        mark_points(cells, origin, res, self.points_mm / 1000.0)
        for poly in self.forbidden_areas_mm():
            mark_polygon(cells, origin, res, poly / 1000.0)
        name = self.path.stem if self.path else "map"
        return with_stations(OccupancyGrid(cells, res, origin, name=name), self.stations())


def _numbers(path: Path, lineno: int, tokens: list[str], count: int, what: str) -> list[float]:
    if len(tokens) != count:
        raise map_error(
            path, lineno, f"expected {what} ({count} numbers), got {' '.join(tokens)!r}"
        )
    try:
        values = [float(t) for t in tokens]
    except ValueError as exc:
        raise map_error(
            path, lineno, f"expected {what} as numbers, got {' '.join(tokens)!r}"
        ) from exc
    if not all(math.isfinite(v) for v in values):
        raise map_error(path, lineno, f"expected finite numbers for {what}")
    return values


def _cairn(path: Path, lineno: int, rest: str) -> Cairn:
    try:
        tok = shlex.split(rest, posix=True)
    except ValueError as exc:
        raise map_error(path, lineno, f"unbalanced quotes in Cairn: {exc}") from exc
    if len(tok) < 7:
        raise map_error(
            path, lineno, 'expected Cairn: Type x y theta "desc" icon "label" [x1 y1 x2 y2]'
        )
    x, y, th = _numbers(path, lineno, tok[1:4], 3, "the cairn's x y theta")
    from_to = None
    if len(tok) >= 11:
        fx, fy, tx, ty = _numbers(path, lineno, tok[7:11], 4, "the cairn's x1 y1 x2 y2")
        from_to = (fx, fy, tx, ty)
    elif tok[0] in ("ForbiddenLine", "ForbiddenArea"):
        raise map_error(path, lineno, f"a {tok[0]} needs its 4 corner numbers x1 y1 x2 y2")
    return Cairn(tok[0], x, y, th, tok[4], tok[5], tok[6], from_to, lineno)


def read_mobilesim_map(path: Path | str) -> MobileSimMap:
    """Parse a ``.map`` file; malformed input raises ``MapFormatError`` naming the line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="latin-1")
    except OSError as exc:
        raise map_error(p, None, f"cannot read the file ({exc})") from exc
    rows = text.splitlines()
    tag = rows[0].strip() if rows else ""
    if tag not in FORMAT_TAGS:
        raise map_error(p, 1, f"expected the format tag '2D-Map' (or 2D-Map-Ex…), got {tag!r}")
    lines: list[list[float]] = []
    points: list[list[float]] = []
    cairns: list[Cairn] = []
    info: list[str] = []
    resolution: float | None = None
    section = "header"
    for lineno, raw in enumerate(rows[1:], start=2):
        s = raw.strip()
        if not s:
            continue
        if s in ("LINES", "DATA") or (" " not in s and s.endswith(("_LINES", "_DATA"))):
            section = s
            continue
        if section == "header":
            key, sep, rest = s.partition(":")
            if not sep or " " in key:
                raise map_error(
                    p, lineno, f"expected 'Keyword: values' or a LINES/DATA tag, got {s[:60]!r}"
                )
            if key == "Cairn":
                cairns.append(_cairn(p, lineno, rest))
            elif key == "MapInfo":
                info.append(rest.strip())
            elif key == "Resolution":
                resolution = _numbers(p, lineno, rest.split(), 1, "Resolution in mm")[0]
        elif section == "LINES":
            lines.append(_numbers(p, lineno, s.split(), 4, "a line x1 y1 x2 y2 in mm"))
        elif section == "DATA":
            points.append(_numbers(p, lineno, s.split(), 2, "a point x y in mm"))
        else:
            n = 4 if section.endswith("_LINES") else 2
            _numbers(p, lineno, s.split(), n, f"a {section} entry")
    return MobileSimMap(
        p,
        tag,
        np.asarray(lines, dtype=np.float64).reshape(-1, 4),
        np.asarray(points, dtype=np.float64).reshape(-1, 2),
        tuple(cairns),
        tuple(info),
        resolution,
    )


def load_mobilesim_map(
    path: Path | str, resolution_m: float = DEFAULT_RESOLUTION_M
) -> OccupancyGrid:
    """Read and rasterise a ``.map`` file at ``resolution_m`` (stations from its cairns)."""
    return read_mobilesim_map(path).to_grid(resolution_m)


def station_cairn(station: Station) -> Cairn:
    """The cairn that stands for a station: RobotHome, Dock or GoalWithHeading (label = name)."""
    kind_type = {"home": "RobotHome", "dock": "Dock"}.get(station.kind, "GoalWithHeading")
    return Cairn(
        kind_type,
        round(station.x_m * 1000.0),
        round(station.y_m * 1000.0),
        math.degrees(station.theta_rad),
        label=station.name,
    )


def write_mobilesim_map(
    path: Path | str,
    lines_mm: NDArray[np.float64],
    cairns: tuple[Cairn, ...] | list[Cairn] = (),
    points_mm: NDArray[np.float64] | None = None,
) -> None:
    """Write a ``2D-Map`` file: header with computed bounds and counts, cairns, LINES, DATA.

    Coordinates are rounded to whole millimetres, as the format requires.
    """
    segs = np.rint(np.asarray(lines_mm, dtype=np.float64).reshape(-1, 4)).astype(np.int64)
    pts = np.rint(np.asarray(points_mm if points_mm is not None else [], dtype=np.float64))
    pts = pts.reshape(-1, 2).astype(np.int64)
    out = ["2D-Map"]
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        out += [f"MinPos: {lo[0]} {lo[1]}", f"MaxPos: {hi[0]} {hi[1]}", f"NumPoints: {len(pts)}"]
    if len(segs):
        ends = np.vstack([segs[:, 0:2], segs[:, 2:4]])
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        out += [f"LineMinPos: {lo[0]} {lo[1]}", f"LineMaxPos: {hi[0]} {hi[1]}"]
        out.append(f"NumLines: {len(segs)}")
    for c in cairns:
        for field_text in (c.description, c.label):
            if any(ch in field_text for ch in '#%"'):
                raise ValueError(f'cairn text {field_text!r} must not contain #, % or "')
        row = (
            f'Cairn: {c.type} {c.x_mm:.0f} {c.y_mm:.0f} {c.theta_deg:f} "{c.description}" '
            f'{c.icon} "{c.label}"'
        )
        if c.from_to_mm is not None:
            row += " " + " ".join(f"{v:.0f}" for v in c.from_to_mm)
        out.append(row)
    out.append("LINES")
    out += [f"{a} {b} {c} {d}" for a, b, c, d in segs]
    out.append("DATA")
    out += [f"{a} {b}" for a, b in pts]
    Path(path).write_text("\n".join(out) + "\n", encoding="ascii")
