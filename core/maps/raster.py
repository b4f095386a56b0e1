"""Draw world-metre shapes into a cells array (in place): points, segments, polygons, discs.

Each function takes the array you own, the grid's ``origin_xy`` and ``resolution_m`` (the same
convention as ``OccupancyGrid``: row = y, row 0 lowest) and sets the covered cells OCCUPIED.
Parts off the array are clipped.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.geometry import Pose, transform_points
from core.maps.grid import OCCUPIED
from core.maps.raycast import mark_segments


def _to_cells(
    xy: NDArray[np.float64], origin_xy: tuple[float, float], resolution_m: float
) -> NDArray[np.float64]:
    return (xy - np.asarray(origin_xy, dtype=np.float64)) / resolution_m


def mark_points(
    cells: NDArray[np.uint8],
    origin_xy: tuple[float, float],
    resolution_m: float,
    points_xy: ArrayLike,
) -> None:
    """Occupy the cell that contains each point (N×2 metres)."""
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    ij = np.floor(_to_cells(pts, origin_xy, resolution_m)).astype(np.int64)
    ny, nx = cells.shape
    ok = (ij[:, 0] >= 0) & (ij[:, 0] < nx) & (ij[:, 1] >= 0) & (ij[:, 1] < ny)
    cells[ij[ok, 1], ij[ok, 0]] = OCCUPIED


def mark_lines(
    cells: NDArray[np.uint8],
    origin_xy: tuple[float, float],
    resolution_m: float,
    segments_m: ArrayLike,
) -> None:
    """Occupy every cell each segment (K×4 metres: x0, y0, x1, y1) passes through."""
    segs = np.asarray(segments_m, dtype=np.float64).reshape(-1, 4)
    scaled = np.hstack(
        [
            _to_cells(segs[:, 0:2], origin_xy, resolution_m),
            _to_cells(segs[:, 2:4], origin_xy, resolution_m),
        ]
    )
    mark_segments(cells, scaled)


def mark_polygon(
    cells: NDArray[np.uint8],
    origin_xy: tuple[float, float],
    resolution_m: float,
    vertices_xy: ArrayLike,
) -> None:
    """Occupy the cells whose centre lies inside the polygon (even-odd rule).

    A polygon too thin to contain any cell centre is drawn as its outline instead, so that it
    never vanishes. Edges on cell boundaries therefore give exactly the cells inside.
    """
    v = np.asarray(vertices_xy, dtype=np.float64).reshape(-1, 2)
    if len(v) < 3:
        raise ValueError(f"a polygon needs at least 3 vertices; got {len(v)}")
    vc = _to_cells(v, origin_xy, resolution_m)
    ny, nx = cells.shape
    x0 = max(int(np.floor(vc[:, 0].min())), 0)
    x1 = min(int(np.floor(vc[:, 0].max())), nx - 1)
    y0 = max(int(np.floor(vc[:, 1].min())), 0)
    y1 = min(int(np.floor(vc[:, 1].max())), ny - 1)
    filled = False
    if x0 <= x1 and y0 <= y1:
        cx = np.arange(x0, x1 + 1) + 0.5
        cy = np.arange(y0, y1 + 1) + 0.5
        px, py = np.meshgrid(cx, cy)
        inside = np.zeros(px.shape, dtype=bool)
        for a, b in zip(vc, np.roll(vc, -1, axis=0), strict=True):
            # Even-odd crossing test of a horizontal ray towards +x, per edge.
            crosses = (a[1] > py) != (b[1] > py)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_at = a[0] + (py - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            inside ^= crosses & (px < x_at)
        cells[y0 : y1 + 1, x0 : x1 + 1][inside] = OCCUPIED
        filled = bool(inside.any())
    if not filled:
        outline = np.hstack([v, np.roll(v, -1, axis=0)])
        mark_lines(cells, origin_xy, resolution_m, outline)


def mark_disc(
    cells: NDArray[np.uint8],
    origin_xy: tuple[float, float],
    resolution_m: float,
    center_xy: tuple[float, float],
    radius_m: float,
) -> None:
    """Occupy the cells whose centre lies within ``radius_m`` of the centre, and its own cell."""
    c = _to_cells(np.asarray(center_xy, dtype=np.float64), origin_xy, resolution_m)
    rc = radius_m / resolution_m
    ny, nx = cells.shape
    x0, x1 = max(int(np.floor(c[0] - rc)), 0), min(int(np.floor(c[0] + rc)), nx - 1)
    y0, y1 = max(int(np.floor(c[1] - rc)), 0), min(int(np.floor(c[1] + rc)), ny - 1)
    if x0 <= x1 and y0 <= y1:
        cx = np.arange(x0, x1 + 1) + 0.5
        cy = np.arange(y0, y1 + 1) + 0.5
        d2 = (cx[None, :] - c[0]) ** 2 + (cy[:, None] - c[1]) ** 2
        cells[y0 : y1 + 1, x0 : x1 + 1][d2 <= rc * rc] = OCCUPIED
    mark_points(cells, origin_xy, resolution_m, np.asarray(center_xy, dtype=np.float64))


def box_vertices(
    x_m: float, y_m: float, size_x_m: float, size_y_m: float, yaw_rad: float = 0.0
) -> NDArray[np.float64]:
    """The 4 corners (4×2, counter-clockwise) of a box centred at (x, y) rotated by yaw."""
    hx, hy = size_x_m / 2.0, size_y_m / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return transform_points(Pose(x_m, y_m, yaw_rad), local)
