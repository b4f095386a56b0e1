"""Exact collision checks of segments and circular arcs against a grid (the C-space).

The rule, shared by every planner: a curve is free when **no blocked cell's closed square meets
the closed curve**. A curve that only touches the corner or edge of a blocked cell collides, so
a move can neither pass through a blocked cell nor squeeze between two that share a corner.
Cells off the grid count as blocked.

Why this is exact without sampling: every cell the curve meets contains an end of the curve or
a point where the curve crosses a grid line (a sub-curve inside a cell starts and ends on its
boundary), so checking the cells around those finitely many points checks the whole curve.

A *piece* is ``(x0_m, y0_m, theta0_rad, curvature_1pm, length_m)``: the curve that leaves
``(x0, y0)`` along heading ``theta0`` with constant signed curvature for ``length`` ≥ 0 metres.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.maps.grid import OccupancyGrid

#: Below this turning angle (rad) an arc is checked as its chord: the circle formulas lose
#: precision and the chord lies within 1e-7 cells of the arc.
_STRAIGHT_TURN_RAD = 1e-7
_EPS = 1e-9


@njit(cache=True)
def _point_free(blocked: NDArray[np.uint8], u: float, v: float) -> bool:
    """Whether every cell whose closed square contains the point (u, v) (cell units) is free."""
    ny, nx = blocked.shape
    fu = math.floor(u + _EPS)
    fv = math.floor(v + _EPS)
    on_u = abs(u - round(u)) <= _EPS
    on_v = abs(v - round(v)) <= _EPS
    for iu in range(fu - 1 if on_u else fu, fu + 1):
        for iv in range(fv - 1 if on_v else fv, fv + 1):
            if iu < 0 or iv < 0 or iu >= nx or iv >= ny or blocked[iv, iu] != 0:
                return False
    return True


@njit(cache=True)
def _segment_free(blocked: NDArray[np.uint8], u0: float, v0: float, u1: float, v1: float) -> bool:
    """Closed segment (cell units) against the grid, via its grid-line crossings."""
    if not (_point_free(blocked, u0, v0) and _point_free(blocked, u1, v1)):
        return False
    du, dv = u1 - u0, v1 - v0
    if abs(du) > _EPS:
        for k in range(math.ceil(min(u0, u1)), math.floor(max(u0, u1)) + 1):
            t = (k - u0) / du
            if 0.0 <= t <= 1.0 and not _point_free(blocked, float(k), v0 + t * dv):
                return False
    if abs(dv) > _EPS:
        for k in range(math.ceil(min(v0, v1)), math.floor(max(v0, v1)) + 1):
            t = (k - v0) / dv
            if 0.0 <= t <= 1.0 and not _point_free(blocked, u0 + t * du, float(k)):
                return False
    return True


@njit(cache=True)
def _on_arc(ang: float, a0: float, sweep: float) -> bool:
    """Whether the polar angle ``ang`` lies on the arc from ``a0`` sweeping ``sweep`` rad."""
    d = (ang - a0) if sweep >= 0 else (a0 - ang)
    d = d % (2.0 * math.pi)
    return d <= abs(sweep) + 1e-12 or abs(sweep) >= 2.0 * math.pi


@njit(cache=True)
def _piece_free(
    blocked: NDArray[np.uint8],
    ox: float,
    oy: float,
    res: float,
    x0: float,
    y0: float,
    th0: float,
    kappa: float,
    length: float,
) -> bool:
    u0, v0 = (x0 - ox) / res, (y0 - oy) / res
    turn = kappa * length
    if abs(turn) < _STRAIGHT_TURN_RAD:
        lc = length / res
        return _segment_free(blocked, u0, v0, u0 + lc * math.cos(th0), v0 + lc * math.sin(th0))
    rad = 1.0 / (abs(kappa) * res)  # radius in cells
    side = 1.0 if kappa > 0 else -1.0
    cu = u0 - side * rad * math.sin(th0)
    cv = v0 + side * rad * math.cos(th0)
    a0 = math.atan2(v0 - cv, u0 - cu)
    a1 = a0 + turn
    u1, v1 = cu + rad * math.cos(a1), cv + rad * math.sin(a1)
    if not (_point_free(blocked, u0, v0) and _point_free(blocked, u1, v1)):
        return False
    # bounding box of the arc: its ends and the axis extremes it passes
    umin, umax = min(u0, u1), max(u0, u1)
    vmin, vmax = min(v0, v1), max(v0, v1)
    if _on_arc(0.0, a0, turn):
        umax = cu + rad
    if _on_arc(math.pi, a0, turn):
        umin = cu - rad
    if _on_arc(0.5 * math.pi, a0, turn):
        vmax = cv + rad
    if _on_arc(-0.5 * math.pi, a0, turn):
        vmin = cv - rad
    for k in range(math.ceil(umin - _EPS), math.floor(umax + _EPS) + 1):
        h2 = rad * rad - (k - cu) ** 2
        if h2 < 0.0:
            continue
        h = math.sqrt(h2)
        for sgn in (-1.0, 1.0):
            v = cv + sgn * h
            if _on_arc(math.atan2(v - cv, k - cu), a0, turn) and not _point_free(
                blocked, float(k), v
            ):
                return False
    for k in range(math.ceil(vmin - _EPS), math.floor(vmax + _EPS) + 1):
        h2 = rad * rad - (k - cv) ** 2
        if h2 < 0.0:
            continue
        h = math.sqrt(h2)
        for sgn in (-1.0, 1.0):
            u = cu + sgn * h
            if _on_arc(math.atan2(k - cv, u - cu), a0, turn) and not _point_free(
                blocked, u, float(k)
            ):
                return False
    return True


@njit(cache=True)
def _pieces_free(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float, pieces: NDArray[np.float64]
) -> NDArray[np.bool_]:
    out = np.empty(pieces.shape[0], dtype=np.bool_)
    for i in range(pieces.shape[0]):
        p = pieces[i]
        out[i] = _piece_free(blocked, ox, oy, res, p[0], p[1], p[2], p[3], p[4])
    return out


@njit(cache=True)
def _chords_free(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float, pts: NDArray[np.float64]
) -> NDArray[np.bool_]:
    out = np.empty(max(pts.shape[0] - 1, 0), dtype=np.bool_)
    for i in range(out.shape[0]):
        out[i] = _segment_free(
            blocked,
            (pts[i, 0] - ox) / res,
            (pts[i, 1] - oy) / res,
            (pts[i + 1, 0] - ox) / res,
            (pts[i + 1, 1] - oy) / res,
        )
    return out


class GridChecker:
    """Collision checks against one grid; ``blocked`` is taken once (unknown counts as blocked).

    Args:
        grid: the configuration-space grid (already inflated by the robot radius).
    """

    def __init__(self, grid: OccupancyGrid) -> None:
        self.grid = grid
        self.blocked: NDArray[np.uint8] = np.ascontiguousarray(grid.occupied(), dtype=np.uint8)
        self._ox, self._oy = float(grid.origin_xy[0]), float(grid.origin_xy[1])
        self._res = float(grid.resolution_m)

    def point_free(self, x_m: float, y_m: float) -> bool:
        """Whether the point touches no blocked cell."""
        return bool(
            _point_free(self.blocked, (x_m - self._ox) / self._res, (y_m - self._oy) / self._res)
        )

    def segment_free(self, x0_m: float, y0_m: float, x1_m: float, y1_m: float) -> bool:
        """Whether the closed segment touches no blocked cell."""
        r = self._res
        return bool(
            _segment_free(
                self.blocked,
                (x0_m - self._ox) / r,
                (y0_m - self._oy) / r,
                (x1_m - self._ox) / r,
                (y1_m - self._oy) / r,
            )
        )

    def piece_free(
        self, x0_m: float, y0_m: float, theta0_rad: float, curvature_1pm: float, length_m: float
    ) -> bool:
        """Whether the segment or arc piece touches no blocked cell."""
        return bool(
            _piece_free(
                self.blocked,
                self._ox,
                self._oy,
                self._res,
                x0_m,
                y0_m,
                theta0_rad,
                curvature_1pm,
                length_m,
            )
        )

    def pieces_free(self, pieces: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Per row ``[x0, y0, theta0, curvature, length]``, whether that piece is free."""
        p = np.ascontiguousarray(pieces, dtype=np.float64).reshape(-1, 5)
        return np.asarray(_pieces_free(self.blocked, self._ox, self._oy, self._res, p))

    def chords_free(self, points_m: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Per segment of the (N, 2+) polyline (N - 1 of them), whether it is free."""
        pts = np.ascontiguousarray(np.asarray(points_m, dtype=np.float64)[:, :2])
        return np.asarray(_chords_free(self.blocked, self._ox, self._oy, self._res, pts))

    def polyline_free(self, points_m: NDArray[np.float64]) -> bool:
        """Whether every segment of the (N, 2+) polyline is free."""
        pts = np.asarray(points_m, dtype=np.float64)
        if len(pts) == 1:
            return self.point_free(float(pts[0, 0]), float(pts[0, 1]))
        return bool(self.chords_free(pts).all())


def swept_cells(dx: int, dy: int) -> list[tuple[int, int]]:
    """Cells (relative to the source) whose closed squares meet the move between cell centres.

    Exact rational arithmetic; used to build A*'s move table. The source cell is included.
    """
    cells: set[tuple[int, int]] = set()

    def touch(u: Fraction, v: Fraction) -> None:
        us = [u.numerator // u.denominator]
        vs = [v.numerator // v.denominator]
        if u.denominator == 1:
            us.append(us[0] - 1)
        if v.denominator == 1:
            vs.append(vs[0] - 1)
        cells.update((a, b) for a in us for b in vs)

    half = Fraction(1, 2)
    u0, v0 = half, half
    touch(u0, v0)
    touch(u0 + dx, v0 + dy)
    for k in range(min(0, dx) + 1, max(0, dx) + 1):
        t = (k - u0) / dx
        touch(Fraction(k), v0 + t * dy)
    for k in range(min(0, dy) + 1, max(0, dy) + 1):
        t = (k - v0) / dy
        touch(u0 + t * dx, Fraction(k))
    return sorted(cells)


def move_offsets(connect: int) -> list[tuple[int, int]]:
    """The thesis' connection distance n → the 8, 16 or 32 primitive moves (dx, dy).

    All (dx, dy) with max(|dx|, |dy|) ≤ n whose components share no factor (so no move is a
    repeat of a shorter one).
    """
    if connect not in (1, 2, 3):
        raise ValueError(f"connect must be 1, 2 or 3 (8, 16 or 32 directions); got {connect!r}")
    return [
        (dx, dy)
        for dx in range(-connect, connect + 1)
        for dy in range(-connect, connect + 1)
        if (dx, dy) != (0, 0) and math.gcd(dx, dy) == 1
    ]
