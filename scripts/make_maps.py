"""Regenerate the maps in ``maps/``: ``.venv/bin/python scripts/make_maps.py``.

Writes courtyard.{yaml,png,map,stations.yaml,world.yaml}, courtyard-true.map,
warehouse.{yaml,png,stations.yaml,world.yaml}. Deterministic: running it twice gives the same
bytes. The constraints the maps must meet are checked in tests/core/maps/test_maps_dir.py.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from core.maps import OCCUPIED, OccupancyGrid, Station, save_map
from core.maps.mobilesim import Cairn, station_cairn, write_mobilesim_map
from core.maps.raster import box_vertices, mark_polygon
from core.maps.stations import with_stations
from core.maps.world import Obstacle, World, save_world

#: Where the generated maps are committed.
MAPS_DIR = Path(__file__).resolve().parents[1] / "maps"
RES = 0.05

Box = tuple[float, float, float, float]  # x_min, y_min, x_max, y_max in metres


def _frame(inner: Box, wall_m: float) -> tuple[NDArray[np.uint8], tuple[float, float]]:
    """A free room ``inner`` with walls ``wall_m`` thick around it (cells, origin)."""
    x0, y0, x1, y1 = inner
    ox, oy = x0 - wall_m, y0 - wall_m
    nx = round((x1 - x0 + 2 * wall_m) / RES)
    ny = round((y1 - y0 + 2 * wall_m) / RES)
    w = round(wall_m / RES)
    cells = np.zeros((ny, nx), dtype=np.uint8)
    cells[:w, :] = cells[-w:, :] = OCCUPIED
    cells[:, :w] = cells[:, -w:] = OCCUPIED
    return cells, (round(ox, 9), round(oy, 9))


def _boxes(cells: NDArray[np.uint8], origin: tuple[float, float], boxes: list[Box]) -> None:
    for x0, y0, x1, y1 in boxes:
        verts = box_vertices((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0)
        mark_polygon(cells, origin, RES, verts)


def _outline_mm(box: Box) -> list[list[float]]:
    x0, y0, x1, y1 = (v * 1000.0 for v in box)
    return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


# --- courtyard (thesis digest §9) -------------------------------------------------------------
# Room interior x ∈ [-0.3, 8.5], y ∈ [0, 6]: the thesis' start (0.35, 3.05) and goal (7.87, 2.98)
# then sit 0.65 m and 0.63 m from the side walls and 2.95 m+ from the others.
COURTYARD_INNER: Box = (-0.3, 0.0, 8.5, 6.0)
COURTYARD_MAPPED: list[Box] = [
    (2.2, 1.0, 3.4, 2.0),  # bench, 1.0 m below the start–goal line
    (4.9, 4.1, 5.9, 5.1),  # planter, 1.1 m above it
]
COURTYARD_UNMAPPED = (
    # On or within a robot radius of the straight line start → goal; each leaves ≥ 0.9 m free
    # on at least one side, so a planner on the true world finds a way round.
    Obstacle("box", "box", 2.0, 3.1, 0.45, size_m=(0.4, 0.4)),
    Obstacle("bin", "circle", 4.1, 2.85, 0.6, radius_m=0.2),
    Obstacle("crate", "box", 6.1, 3.2, 0.35, size_m=(0.5, 0.3)),
)
COURTYARD_STATIONS = [
    Station("home", 0.35, 3.05, 0.0, "home"),
    Station("goal", 7.87, 2.98, 0.0, "goal"),
]


def courtyard() -> OccupancyGrid:
    cells, origin = _frame(COURTYARD_INNER, 0.1)
    _boxes(cells, origin, COURTYARD_MAPPED)
    grid = OccupancyGrid(cells, RES, origin, name="courtyard")
    return with_stations(grid, COURTYARD_STATIONS)


def courtyard_map_lines_mm(with_unmapped: bool) -> NDArray[np.float64]:
    """Wall and obstacle outlines for the MobileSim files (the mapped ones, or all five)."""
    lines = _outline_mm(COURTYARD_INNER)
    for b in COURTYARD_MAPPED:
        lines += _outline_mm(b)
    if with_unmapped:
        for ob in COURTYARD_UNMAPPED:
            if ob.shape == "box":
                v = box_vertices(ob.x, ob.y, ob.size_m[0], ob.size_m[1], ob.yaw) * 1000.0
            else:
                a = np.linspace(0.0, 2 * math.pi, 17)[:-1]
                v = np.c_[ob.x + ob.radius_m * np.cos(a), ob.y + ob.radius_m * np.sin(a)] * 1000
            lines += [[*v[i], *v[(i + 1) % len(v)]] for i in range(len(v))]
    return np.asarray(lines, dtype=np.float64)


# --- warehouse ---------------------------------------------------------------------------------
# 30 × 20 m hall: four rows of back-to-back pallet racks (1.1 m deep) split by a 2 m cross
# aisle, 2.4 m aisles between rows, building pillars, a staging area with pallets and a
# conveyor by the east wall, and an office in the north-west corner with a 1.5 m door.
WAREHOUSE_INNER: Box = (0.0, 0.0, 30.0, 20.0)
_RACK_ROWS = [(2.6, 3.7), (6.1, 7.2), (9.6, 10.7), (13.1, 14.2)]
WAREHOUSE_BOXES: list[Box] = (
    [(2.0, y0, 9.5, y1) for y0, y1 in _RACK_ROWS]
    + [(11.5, y0, 19.0, y1) for y0, y1 in _RACK_ROWS]
    + [(20.8, y - 0.2, 21.2, y + 0.2) for y in (4.0, 8.0, 12.0, 16.0)]  # pillars
    + [(24.4, y - 0.5, 25.6, y + 0.5) for y in (3.0, 6.0, 9.0)]  # staged pallets
    + [(28.5, 2.0, 29.5, 12.0)]  # conveyor
    + [(0.0, 16.5, 3.0, 16.65), (4.5, 16.5, 7.0, 16.65), (7.0, 16.5, 7.15, 20.0)]  # office
    + [(0.7, 18.4, 2.3, 19.2)]  # office desk
)
WAREHOUSE_STATIONS = [
    Station("dock", 29.0, 17.5, 0.0, "dock"),
    Station("pickup_1", 5.0, 4.9, -math.pi / 2, "pickup"),
    Station("pickup_2", 15.0, 8.4, math.pi / 2, "pickup"),
    Station("pickup_3", 6.0, 11.9, -math.pi / 2, "pickup"),
    Station("pickup_4", 16.0, 4.9, math.pi / 2, "pickup"),
    Station("pickup_5", 8.0, 1.5, math.pi / 2, "pickup"),
    Station("pickup_6", 13.0, 15.2, -math.pi / 2, "pickup"),
    Station("dropoff_1", 23.4, 3.0, 0.0, "dropoff"),
    Station("dropoff_2", 23.4, 6.0, 0.0, "dropoff"),
    Station("dropoff_3", 23.4, 9.0, 0.0, "dropoff"),
    Station("dropoff_office", 3.75, 18.5, math.pi / 2, "dropoff"),
]
WAREHOUSE_UNMAPPED = (
    Obstacle("stray_pallet", "box", 14.0, 11.6, 0.15, size_m=(1.2, 0.8)),  # below the sonars
    Obstacle("walker", "circle", 10.5, 1.0, 1.7, radius_m=0.3, velocity_mps=(0.0, 0.5)),
)


def warehouse() -> OccupancyGrid:
    cells, origin = _frame(WAREHOUSE_INNER, 0.2)
    _boxes(cells, origin, WAREHOUSE_BOXES)
    grid = OccupancyGrid(cells, RES, origin, name="warehouse")
    return with_stations(grid, WAREHOUSE_STATIONS)


OUTPUTS = (
    "courtyard.yaml",
    "courtyard.png",
    "courtyard.stations.yaml",
    "courtyard.map",
    "courtyard-true.map",
    "courtyard.world.yaml",
    "warehouse.yaml",
    "warehouse.png",
    "warehouse.stations.yaml",
    "warehouse.world.yaml",
)


def main(out: Path = MAPS_DIR) -> None:
    """Write every map file into ``out``."""
    save_map(courtyard(), out / "courtyard.yaml")
    cairns: list[Cairn] = [station_cairn(s) for s in COURTYARD_STATIONS]
    write_mobilesim_map(out / "courtyard.map", courtyard_map_lines_mm(False), cairns)
    write_mobilesim_map(out / "courtyard-true.map", courtyard_map_lines_mm(True), cairns)
    save_world(
        World(COURTYARD_UNMAPPED, out / "courtyard.yaml", "courtyard"),
        out / "courtyard.world.yaml",
        comment="Courtyard: the three obstacles in the room that courtyard.yaml lacks.",
    )
    save_map(warehouse(), out / "warehouse.yaml")
    save_world(
        World(WAREHOUSE_UNMAPPED, out / "warehouse.yaml", "warehouse"),
        out / "warehouse.world.yaml",
        comment="Warehouse: a stray low pallet and a person walking up the cross aisle.",
    )


if __name__ == "__main__":
    main()
