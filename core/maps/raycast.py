"""Exact grid traversal (Amanatides & Woo 1987) compiled with numba: ray casting and segments.

All kernels work in *cell units*: a point p in world metres maps to ``(p - origin) / resolution``,
so cell (i_x, i_y) spans ``[i_x, i_x + 1) × [i_y, i_y + 1)`` and a distance in cell units times
the resolution is metres. ``cells`` is the ``OccupancyGrid.cells`` array (row = y).

Source of the method: J. Amanatides and A. Woo, "A Fast Voxel Traversal Algorithm for Ray
Tracing", Eurographics 1987: step from cell to cell along whichever axis boundary comes first.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

_FREE = 0
_OCCUPIED = 1


@njit(cache=True)
def _blocked(c: int, unknown_blocked: bool) -> bool:
    return c == _OCCUPIED or (c != _FREE and unknown_blocked)


@njit(cache=True)
def _walk(
    cells: NDArray[np.uint8],
    unknown_blocked: bool,
    px: float,
    py: float,
    dx: float,
    dy: float,
    t_max: float,
    outside_blocked: bool,
    mark: bool,
) -> float:
    """Walk from p along the unit direction d for at most t_max (cell units).

    With ``mark`` every visited cell is set OCCUPIED and t_max is returned. Otherwise the
    distance at which the ray enters the first blocked cell is returned (0 if it starts in
    one), the grid edge counting as blocked when ``outside_blocked``; t_max if nothing is hit.
    """
    ny, nx = cells.shape
    inside = 0.0 <= px < nx and 0.0 <= py < ny
    if not inside and outside_blocked and not mark:
        return 0.0
    # Clip the ray to the grid box so that a ray starting outside enters it (slab method).
    t0 = 0.0
    t1 = t_max
    if dx == 0.0:
        if px < 0.0 or px >= nx:
            return t_max
    else:
        ta = (0.0 - px) / dx
        tb = (nx - px) / dx
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    if dy == 0.0:
        if py < 0.0 or py >= ny:
            return t_max
    else:
        ta = (0.0 - py) / dy
        tb = (ny - py) / dy
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    if t0 > t1:
        return t_max
    qx = px + t0 * dx
    qy = py + t0 * dy
    ix = min(max(int(math.floor(qx)), 0), nx - 1)
    iy = min(max(int(math.floor(qy)), 0), ny - 1)
    step_x = 1 if dx > 0.0 else -1
    step_y = 1 if dy > 0.0 else -1
    inf = math.inf
    if dx > 0.0:
        t_next_x = t0 + (ix + 1 - qx) / dx
    elif dx < 0.0:
        t_next_x = t0 + (ix - qx) / dx
    else:
        t_next_x = inf
    if dy > 0.0:
        t_next_y = t0 + (iy + 1 - qy) / dy
    elif dy < 0.0:
        t_next_y = t0 + (iy - qy) / dy
    else:
        t_next_y = inf
    dt_x = abs(1.0 / dx) if dx != 0.0 else inf
    dt_y = abs(1.0 / dy) if dy != 0.0 else inf
    t = t0
    while True:
        if mark:
            cells[iy, ix] = _OCCUPIED
        elif _blocked(cells[iy, ix], unknown_blocked):
            return t
        if t_next_x < t_next_y:
            t = t_next_x
            t_next_x += dt_x
            ix += step_x
        else:
            t = t_next_y
            t_next_y += dt_y
            iy += step_y
        if t > t_max:
            return t_max
        if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
            if outside_blocked and not mark:
                return t
            return t_max


@njit(cache=True)
def _cast_many(
    cells: NDArray[np.uint8],
    unknown_blocked: bool,
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    angles: NDArray[np.float64],
    t_max: float,
    outside_blocked: bool,
) -> NDArray[np.float64]:
    out = np.empty(px.shape[0])
    for k in range(px.shape[0]):
        a = angles[k]
        out[k] = _walk(
            cells,
            unknown_blocked,
            px[k],
            py[k],
            math.cos(a),
            math.sin(a),
            t_max,
            outside_blocked,
            False,
        )
    return out


@njit(cache=True)
def _cast_fans(
    cells: NDArray[np.uint8],
    unknown_blocked: bool,
    x_m: NDArray[np.float64],
    y_m: NDArray[np.float64],
    angles: NDArray[np.float64],
    frame: NDArray[np.float64],
    outside_blocked: bool,
    out: NDArray[np.float64],
) -> None:
    """Hit distances in metres (at most the range) of the rays ``angles[i, :]`` from each
    world point (x_m[i], y_m[i]); ``frame``: grid origin x, y, resolution, max range (m).
    The same arithmetic as ``OccupancyGrid.raycast_many`` over :func:`cast_rays`."""
    x0, y0, res, max_range = frame[0], frame[1], frame[2], frame[3]
    for i in range(angles.shape[0]):
        px, py = (x_m[i] - x0) / res, (y_m[i] - y0) / res
        for j in range(angles.shape[1]):
            a = angles[i, j]
            t = _walk(cells, unknown_blocked, px, py, math.cos(a), math.sin(a), max_range / res,
                      outside_blocked, False)  # fmt: skip
            out[i, j] = min(t * res, max_range)


@njit(cache=True)
def _mark_segments(cells: NDArray[np.uint8], segs: NDArray[np.float64]) -> None:
    for k in range(segs.shape[0]):
        x0 = segs[k, 0]
        y0 = segs[k, 1]
        ddx = segs[k, 2] - x0
        ddy = segs[k, 3] - y0
        length = math.hypot(ddx, ddy)
        if length == 0.0:
            ddx, ddy = 1.0, 0.0
        else:
            ddx /= length
            ddy /= length
        _walk(cells, True, x0, y0, ddx, ddy, length, False, True)


def cast_rays(
    cells: NDArray[np.uint8],
    unknown_blocked: bool,
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    angles_rad: NDArray[np.float64],
    max_range: float,
    outside_blocked: bool,
) -> NDArray[np.float64]:
    """Hit distances (cell units) of rays from (px, py) (cell units) at ``angles_rad``.

    Args:
        cells: the grid's cells (row = y).
        unknown_blocked: whether UNKNOWN cells stop a ray.
        px, py, angles_rad: equal-length 1-D float64 arrays.
        max_range: longest distance returned, in cell units.
        outside_blocked: whether leaving the grid counts as a hit.
    """
    return np.asarray(
        _cast_many(
            np.ascontiguousarray(cells, dtype=np.uint8),
            unknown_blocked,
            np.ascontiguousarray(px, dtype=np.float64),
            np.ascontiguousarray(py, dtype=np.float64),
            np.ascontiguousarray(angles_rad, dtype=np.float64),
            float(max_range),
            outside_blocked,
        )
    )


def cast_fans(
    cells: NDArray[np.uint8],
    unknown_blocked: bool,
    x_m: NDArray[np.float64],
    y_m: NDArray[np.float64],
    angles_rad: NDArray[np.float64],
    frame: tuple[float, float, float, float],
    outside_blocked: bool,
) -> NDArray[np.float64]:
    """(N, K) hit distances in metres of K rays from each of N world points (a sonar's cone).

    Args:
        cells: the grid's cells (row = y).
        unknown_blocked: whether UNKNOWN cells stop a ray.
        x_m, y_m: (N,) ray origins in metres.
        angles_rad: (N, K) ray directions.
        frame: the grid's origin x, y (m), resolution (m) and the longest range returned (m).
        outside_blocked: whether leaving the grid counts as a hit.
    """
    angles = np.ascontiguousarray(angles_rad, dtype=np.float64)
    out = np.empty(angles.shape)
    _cast_fans(
        np.ascontiguousarray(cells, dtype=np.uint8), unknown_blocked,
        np.ascontiguousarray(x_m, dtype=np.float64), np.ascontiguousarray(y_m, dtype=np.float64),
        angles, np.array(frame, dtype=np.float64), outside_blocked, out,
    )  # fmt: skip
    return out


def mark_segments(cells: NDArray[np.uint8], segments: NDArray[np.float64]) -> None:
    """Set OCCUPIED, in place, every cell that the segments (K×4, cell units) pass through.

    This is a supercover: the marked cells are 4-connected along each segment, so no
    8-connected move can slip through a diagonal wall.
    """
    if not cells.flags.c_contiguous or cells.dtype != np.uint8:
        raise ValueError("cells must be a C-contiguous uint8 array to be marked in place")
    segs = np.ascontiguousarray(np.asarray(segments, dtype=np.float64).reshape(-1, 4))
    if len(segs):
        _mark_segments(cells, segs)
