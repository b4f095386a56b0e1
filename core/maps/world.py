"""The "true world": obstacles really in the room that the map may lack (``*.world.yaml``).

File format (metres, radians, metres per second; positions in the map frame)::

    map: courtyard.yaml          # optional: the map these obstacles add to (relative path)
    obstacles:
      - name: crate              # unique name
        shape: box               # box: size_m [along x, along y] before yaw
        x: 2.2
        y: 3.0
        size_m: [0.4, 0.4]
        yaw: 0.0                 # optional, radians
        height_m: 0.45           # sonars miss objects lower than their beams (P3-DX: 0.25 m)
      - name: bin
        shape: circle            # circle: radius_m
        x: 4.3
        y: 3.2
        radius_m: 0.2
        height_m: 0.6
        velocity_mps: [0.0, 0.1] # optional: moves in a straight line from t = 0

``World.rasterise(grid)`` draws the obstacles over a map (cells whose centre lies inside a shape,
plus the outline, see ``core.maps.raster``) for collision checks and ray casting.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from numpy.typing import NDArray

from core.maps._yamldoc import YamlDoc, read_yaml
from core.maps.grid import OccupancyGrid
from core.maps.raster import box_vertices, mark_disc, mark_polygon

ObstacleShape = Literal["circle", "box"]


@dataclass(frozen=True)
class Obstacle:
    """A circle or box standing on the floor.

    Args:
        name: unique name.
        shape: ``circle`` (uses ``radius_m``) or ``box`` (uses ``size_m`` and ``yaw``).
        x, y: centre in the map frame at t = 0, metres.
        height_m: height above the floor, metres.
        radius_m: circle radius, metres.
        size_m: box sides along its own x and y, metres.
        yaw: box rotation, radians.
        velocity_mps: constant velocity (vx, vy) in m/s; (0, 0) for a static obstacle.
    """

    name: str
    shape: ObstacleShape
    x: float
    y: float
    height_m: float
    radius_m: float = 0.0
    size_m: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    velocity_mps: tuple[float, float] = (0.0, 0.0)

    @property
    def moving(self) -> bool:
        """Whether the obstacle has a non-zero velocity."""
        return self.velocity_mps != (0.0, 0.0)

    def at(self, t_s: float) -> Obstacle:
        """The obstacle where it is at time ``t_s``."""
        if not self.moving:
            return self
        vx, vy = self.velocity_mps
        return replace(self, x=self.x + vx * t_s, y=self.y + vy * t_s)

    def contains(self, x_m: float, y_m: float) -> bool:
        """Whether the point lies inside the shape (boundary included)."""
        dx, dy = x_m - self.x, y_m - self.y
        if self.shape == "circle":
            return dx * dx + dy * dy <= self.radius_m**2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        return abs(lx) <= self.size_m[0] / 2 and abs(ly) <= self.size_m[1] / 2

    def distance_to(self, x_m: float, y_m: float) -> float:
        """Distance in metres from the point to the shape (0 inside)."""
        dx, dy = x_m - self.x, y_m - self.y
        if self.shape == "circle":
            return max(math.hypot(dx, dy) - self.radius_m, 0.0)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        lx, ly = abs(c * dx + s * dy), abs(-s * dx + c * dy)
        return math.hypot(max(lx - self.size_m[0] / 2, 0.0), max(ly - self.size_m[1] / 2, 0.0))

    def draw(
        self, cells: NDArray[np.uint8], origin_xy: tuple[float, float], resolution_m: float
    ) -> None:
        """Occupy the obstacle's cells in ``cells`` (in place)."""
        if self.shape == "circle":
            mark_disc(cells, origin_xy, resolution_m, (self.x, self.y), self.radius_m)
        else:
            verts = box_vertices(self.x, self.y, self.size_m[0], self.size_m[1], self.yaw)
            mark_polygon(cells, origin_xy, resolution_m, verts)


@dataclass(frozen=True)
class World:
    """Obstacles in the room, and the map they add to.

    Args:
        obstacles: the obstacles, static or moving.
        map_path: the map file these obstacles add to, if the world file names one.
        name: a label (usually the file stem).
    """

    obstacles: tuple[Obstacle, ...]
    map_path: Path | None = None
    name: str = "world"

    def at(self, t_s: float) -> World:
        """The world at time ``t_s`` (moving obstacles advanced)."""
        return replace(self, obstacles=tuple(o.at(t_s) for o in self.obstacles))

    def rasterise(
        self, grid: OccupancyGrid, t_s: float = 0.0, min_height_m: float = 0.0
    ) -> OccupancyGrid:
        """``grid`` with the obstacles at ``t_s`` drawn in: the true world.

        Args:
            grid: the map to draw on (not modified).
            t_s: time in seconds for moving obstacles.
            min_height_m: leave out obstacles lower than this (what a sensor at that height
                cannot see); 0 keeps all, which is right for collisions.
        """
        cells = np.ascontiguousarray(grid.cells.copy())
        for ob in self.at(t_s).obstacles:
            if ob.height_m >= min_height_m:
                ob.draw(cells, grid.origin_xy, grid.resolution_m)
        return grid.with_cells(cells)

    def load_map(self) -> OccupancyGrid:
        """The map named by the world file (``load_map`` on ``map_path``)."""
        if self.map_path is None:
            raise ValueError(f"world {self.name!r} names no map; pass a grid to rasterise()")
        from core.maps.io import load_map  # here, because io imports the loaders

        return load_map(self.map_path)

    def true_grid(self, t_s: float = 0.0, min_height_m: float = 0.0) -> OccupancyGrid:
        """The named map with the obstacles drawn in (see ``rasterise``)."""
        return self.rasterise(self.load_map(), t_s, min_height_m)


def _positive(doc: YamlDoc, value: float, what: str, *keys: str | int) -> float:
    if value <= 0:
        raise doc.error(f"{what} must be > 0, got {value}", *keys)
    return value


def _obstacle(doc: YamlDoc, i: int) -> Obstacle:
    base = ("obstacles", i)
    doc.mapping(*base)
    name = doc.text(*base, "name", default=f"obstacle_{i + 1}")
    shape = doc.text(*base, "shape")
    if shape not in ("circle", "box"):
        raise doc.error(f"obstacle {name!r}: shape must be circle or box, got {shape!r}", *base)
    x, y = doc.number(*base, "x"), doc.number(*base, "y")
    height = _positive(doc, doc.number(*base, "height_m"), "height_m", *base, "height_m")
    vel = (0.0, 0.0)
    if doc.get(*base, "velocity_mps") is not None:
        vx, vy = doc.numbers(*base, "velocity_mps", count=2)
        vel = (vx, vy)
    if shape == "circle":
        r = _positive(doc, doc.number(*base, "radius_m"), "radius_m", *base, "radius_m")
        return Obstacle(name, "circle", x, y, height, radius_m=r, velocity_mps=vel)
    sx, sy = doc.numbers(*base, "size_m", count=2)
    _positive(doc, min(sx, sy), "each side in size_m", *base, "size_m")
    yaw = doc.number(*base, "yaw", default=0.0)
    return Obstacle(name, "box", x, y, height, size_m=(sx, sy), yaw=yaw, velocity_mps=vel)


def load_world(path: Path | str) -> World:
    """Read a ``*.world.yaml``; malformed entries raise ``MapFormatError`` naming the line."""
    doc = read_yaml(path)
    if not isinstance(doc.data, dict):
        raise doc.error("expected a mapping with an 'obstacles' list")
    items = doc.get("obstacles")
    if not isinstance(items, list):
        raise doc.error("expected 'obstacles:' followed by a list of obstacles", "obstacles")
    obstacles = tuple(_obstacle(doc, i) for i in range(len(items)))
    names = [o.name for o in obstacles]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise doc.error(f"obstacle name {n!r} is used twice", "obstacles", i)
    map_path = None
    if doc.get("map") is not None:
        map_path = doc.path.parent / doc.text("map")
    stem = doc.path.name.removesuffix(".yaml").removesuffix(".yml").removesuffix(".world")
    return World(obstacles, map_path, stem)


def save_world(world: World, path: Path | str, comment: str = "") -> None:
    """Write a world file that ``load_world`` reads back to an equal ``World``."""
    items: list[dict[str, Any]] = []
    for o in world.obstacles:
        d: dict[str, Any] = {"name": o.name, "shape": o.shape, "x": o.x, "y": o.y}
        if o.shape == "circle":
            d["radius_m"] = o.radius_m
        else:
            d["size_m"] = list(o.size_m)
            d["yaw"] = o.yaw
        d["height_m"] = o.height_m
        if o.moving:
            d["velocity_mps"] = list(o.velocity_mps)
        items.append(d)
    out = [f"# {line}" for line in comment.splitlines()]
    out.append("# carga world: obstacles in the map frame (metres, radians, m/s)")
    if world.map_path is not None:
        out.append(f"map: {json.dumps(Path(world.map_path).name)}")
    out.append("obstacles:")
    for d in items:
        flow = yaml.safe_dump(d, sort_keys=False, default_flow_style=True, width=10_000)
        out.append(f"  - {flow.strip()}")
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")
