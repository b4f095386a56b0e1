"""Where the robot is along its path, and whether live echoes block the path ahead.

The navigator follows a dense polyline (the knots of its time-parameterized reference, at most
5 cm apart). The tracker keeps the robot's progress along it - the nearest point, searched only
a little ahead of the last one, so a path that doubles back is not short-cut - and measures how
far along the path the first point lies whose footprint would touch a marked cell.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from core.maps.grid import FREE, OccupancyGrid

#: How far ahead of its last progress (m of path) the robot's projection is searched for.
SEARCH_AHEAD_M = 1.5


class PathTracker:
    """Progress along one path and its blocked stretch.

    Args:
        points: (N, 2+) dense path points (x_m, y_m, ...), in driving order.
    """

    def __init__(self, points: NDArray[np.float64]) -> None:
        pts = np.asarray(points, dtype=np.float64)[:, :2]
        self.points = pts
        steps = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
        self.s = np.concatenate([[0.0], np.cumsum(steps)])  # arc length at each point
        self.index = 0

    @property
    def length_m(self) -> float:
        """Total path length."""
        return float(self.s[-1])

    @property
    def progress_m(self) -> float:
        """Arc length of the robot's projection."""
        return float(self.s[self.index])

    def update(self, x_m: float, y_m: float) -> int:
        """Move the projection to the nearest point at most ``SEARCH_AHEAD_M`` ahead."""
        i0 = self.index
        i1 = int(np.searchsorted(self.s, self.s[i0] + SEARCH_AHEAD_M, side="right"))
        window = self.points[i0 : max(i1, i0 + 1)]
        d = np.hypot(window[:, 0] - x_m, window[:, 1] - y_m)
        self.index = i0 + int(np.argmin(d))
        return self.index

    def index_at(self, s_m: float) -> int:
        """Index of the last point at or before arc length ``s_m``."""
        i = int(np.searchsorted(self.s, s_m, side="right")) - 1
        return min(max(i, 0), len(self.s) - 1)

    def blocked_at(
        self, marked: NDArray[np.bool_], grid: OccupancyGrid, clearance_m: float, horizon_m: float
    ) -> float:
        """Distance (m along the path from the robot's projection) to the first point within
        ``clearance_m`` of a marked cell, looking ``horizon_m`` ahead; ``inf`` if none."""
        if not marked.any():
            return math.inf
        i0 = self.index
        i1 = int(np.searchsorted(self.s, self.s[i0] + horizon_m, side="right"))
        ahead = self.points[i0:i1]
        if len(ahead) == 0:
            return math.inf
        res = grid.resolution_m
        # only the marked cells in the box around the stretch ahead
        lo = ahead.min(axis=0) - clearance_m
        hi = ahead.max(axis=0) + clearance_m
        ox, oy = grid.origin_xy
        ny, nx = marked.shape
        x0, x1 = max(0, int((lo[0] - ox) / res)), min(nx, int((hi[0] - ox) / res) + 1)
        y0, y1 = max(0, int((lo[1] - oy) / res)), min(ny, int((hi[1] - oy) / res) + 1)
        if x0 >= x1 or y0 >= y1:
            return math.inf
        iy, ix = np.nonzero(marked[y0:y1, x0:x1])
        if iy.size == 0:
            return math.inf
        cx = ox + (ix + x0 + 0.5) * res
        cy = oy + (iy + y0 + 0.5) * res
        gap = np.hypot(ahead[:, 0:1] - cx[None, :], ahead[:, 1:2] - cy[None, :]).min(axis=1)
        hit = np.flatnonzero(gap < clearance_m)
        return float(self.s[i0 + hit[0]] - self.s[i0]) if hit.size else math.inf


def first_blocked_index(
    inflated: OccupancyGrid, poses: NDArray[np.float64], start_index: int = 0
) -> int | None:
    """Index of the first pose from ``start_index`` in an occupied cell of ``inflated``.

    ``inflated`` is the obstacle grid inflated by the robot's radius (its configuration
    space), so a pose in a free cell is a footprint clear of obstacles. Off-map is blocked.
    """
    if start_index >= len(poses):
        return None
    g = inflated
    ix = np.floor((poses[start_index:, 0] - g.origin_xy[0]) / g.resolution_m).astype(np.intp)
    iy = np.floor((poses[start_index:, 1] - g.origin_xy[1]) / g.resolution_m).astype(np.intp)
    ny, nx = g.shape
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    blocked = ~inside
    blocked[inside] = g.cells[iy[inside], ix[inside]] != FREE
    hits = np.flatnonzero(blocked)
    return int(start_index + hits[0]) if hits.size else None
