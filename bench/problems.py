"""The benchmark problems, built deterministically (no files needed)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from core.maps.grid import OccupancyGrid

#: (x0, y0, width, height) in metres: four staggered walls and six boxes on a 20 × 20 m floor
RECTANGLES_M: tuple[tuple[float, float, float, float], ...] = (
    (3.5, 0.0, 0.6, 12.0),
    (7.5, 8.0, 0.6, 12.0),
    (11.5, 0.0, 0.6, 12.0),
    (15.5, 8.0, 0.6, 12.0),
    (1.0, 14.0, 1.5, 1.5),
    (5.0, 3.0, 1.2, 2.0),
    (9.0, 15.0, 1.5, 1.0),
    (13.0, 4.0, 1.0, 1.0),
    (17.0, 2.0, 1.5, 2.5),
    (18.0, 13.0, 1.0, 1.5),
)
RECTANGLES_START = (1.0, 1.0, 0.0)
RECTANGLES_GOAL = (19.0, 19.0, 0.0)
#: issue 14's Hybrid A* problem on the same map: start, goal and the robot circle (m)
HYBRID_START = (2.0, 2.0, 0.0)
HYBRID_GOAL = (18.0, 18.0, math.pi / 2)
HYBRID_ROBOT_M = 0.30


def rectangles_map(resolution_m: float = 0.1) -> OccupancyGrid:
    """20 × 20 m with :data:`RECTANGLES_M` (start lower left, goal upper right)."""
    n = round(20.0 / resolution_m)
    occ = np.zeros((n, n), dtype=bool)
    for x0, y0, w, h in RECTANGLES_M:
        i0, j0 = round(x0 / resolution_m), round(y0 / resolution_m)
        occ[j0 : j0 + round(h / resolution_m), i0 : i0 + round(w / resolution_m)] = True
    return OccupancyGrid.from_array(occ, resolution_m, name="rectangles-20m")


def random_obstacles(n: int, density: float, seed: int) -> NDArray[np.bool_]:
    """n × n cells, each blocked with probability ``density``; both corners kept free."""
    occ = np.random.default_rng(seed).random((n, n)) < density
    occ[0, 0] = occ[-1, -1] = False
    return occ


def rooms(n: int, room: int, door: int, seed: int) -> NDArray[np.bool_]:
    """n × n cells of square rooms ``room`` cells wide, one-cell walls, a ``door``-cell gap at a
    random place in every wall segment between two rooms."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((n, n), dtype=bool)
    for k in range(room, n, room + 1):
        occ[k, :] = True
        occ[:, k] = True
    starts = list(range(0, n, room + 1))
    for k in range(room, n, room + 1):
        for s in starts:
            e = min(s + room, n)
            if e - s <= door:  # a sliver of a room at the edge: open its whole wall piece
                occ[k, s:e] = False
                occ[s:e, k] = False
                continue
            d = int(rng.integers(s, e - door))
            occ[k, d : d + door] = False  # door in the horizontal wall
            d = int(rng.integers(s, e - door))
            occ[d : d + door, k] = False  # door in the vertical wall
    occ[0, 0] = occ[-1, -1] = False
    return occ
