"""Small grids and brute-force references shared by the planning tests."""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

from core.maps.grid import OccupancyGrid


def grid_from_rows(rows: list[str], resolution_m: float = 1.0) -> OccupancyGrid:
    """'#' = occupied, '.' = free; the first string is the TOP row (as drawn)."""
    occ = np.array([[c == "#" for c in r] for r in rows], dtype=bool)[::-1]
    return OccupancyGrid.from_array(occ, resolution_m)


def rectangles_grid(
    rects: list[tuple[float, float, float, float]], size_m: float, resolution_m: float
) -> OccupancyGrid:
    """A square floor with axis-aligned (x0, y0, w, h) boxes, in metres."""
    n = round(size_m / resolution_m)
    occ = np.zeros((n, n), dtype=bool)
    for x0, y0, w, h in rects:
        i0, j0 = math.floor(x0 / resolution_m), math.floor(y0 / resolution_m)
        i1, j1 = math.ceil((x0 + w) / resolution_m), math.ceil((y0 + h) / resolution_m)
        occ[max(j0, 0) : j1, max(i0, 0) : i1] = True
    return OccupancyGrid.from_array(occ, resolution_m)


def octile_dijkstra(occ: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int]) -> float:
    """Moving AI's rule written out independently: 8 moves, diagonal √2, and a diagonal needs
    both side cells free. Cells are (i_x, i_y); inf when unreachable."""
    ny, nx = occ.shape
    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if (x, y) == goal:
            return d
        if d > dist[(x, y)]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx == dy == 0:
                    continue
                u, v = x + dx, y + dy
                if not (0 <= u < nx and 0 <= v < ny) or occ[v, u]:
                    continue
                if dx and dy and (occ[y, u] or occ[v, x]):
                    continue
                nd = d + (math.sqrt(2.0) if dx and dy else 1.0)
                if nd < dist.get((u, v), math.inf):
                    dist[(u, v)] = nd
                    heapq.heappush(heap, (nd, (u, v)))
    return math.inf


def poses_in_free_cells(grid: OccupancyGrid, poses: NDArray[np.float64]) -> bool:
    """Whether every pose lies in a free cell."""
    return all(grid.is_free(float(x), float(y)) for x, y, _ in poses)
