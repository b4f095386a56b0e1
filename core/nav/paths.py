"""Polyline paths made drivable without stops at their gentle corners.

A shortcut A* or RRT path is a polyline. :func:`core.trajectory.path.time_parameterize` turns
the robot on the spot at sharp corners, but a gentle corner (under ``corner_angle_rad``) is
driven through with the heading interpolated between the bisectors of the neighbouring
segments, so along a long segment the reference heading differs from the direction of travel
by up to half the turn at its ends; a tracking law that weighs heading and lateral error (as
Kanayama's does) then settles a few centimetres off the path, toward what the corner bends
around. Rounding each gentle corner with a circular arc tangent to both segments gives a path
whose heading is its tangent everywhere. The arc cuts the corner by at most
``deviation_m`` (toward the inside of the bend, where the inflation margin absorbs it).

A sharp corner is turned on the spot: the robot brakes to rest, turns and speeds up again,
seconds per corner on a route through rooms. Given a test of where the robot's disc keeps its
clearance (``keeps_clear``), such a corner up to :data:`SHARP_TURN_MAX_RAD` is rounded with the
widest arc of :data:`SHARP_RADII_M` whose every point passes it, so the robot drives through;
where none passes (an arc cuts toward the obstacle the corner bends around) it stays a vertex.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from core.geometry import apart_from_previous
from core.planning.base import poses_from_points

#: Sharp corners turning by more than this stay vertices (turned on the spot): an arc small
#: enough for such a turn is slower than the turn (its speed is capped by the curvature step).
SHARP_TURN_MAX_RAD = math.radians(135.0)
#: Radii tried for a sharp corner, widest first; under 0.25 m an arc's entry speed (the
#: heading-lag cap, ≈ 0.6 r m/s) saves little over braking and turning on the spot.
SHARP_RADII_M = (0.6, 0.45, 0.35, 0.25)

#: Points of a rounded path nearer than this are one (two arcs that meet on a shared leg).
_SAME_POINT_M = 1e-6
#: A radius may exceed a corner's share of its legs by this (rounding of the legs' lengths).
_FIT_TOL_M = 1e-9

#: Whether a robot centred at (x_m, y_m) keeps its clearance.
ClearTest = Callable[[float, float], bool]


def round_corners(
    poses: NDArray[np.float64],
    max_turn_rad: float = 0.5,
    deviation_m: float = 0.02,
    step_m: float = 0.05,
    keeps_clear: ClearTest | None = None,
) -> NDArray[np.float64]:
    """``poses`` (N, 3, forward driving) with each corner turning by less than
    ``max_turn_rad`` replaced by a tangent arc that stays within ``deviation_m`` of it, and,
    given ``keeps_clear``, each sharper corner up to :data:`SHARP_TURN_MAX_RAD` by the widest
    arc of :data:`SHARP_RADII_M` that fits its segments and keeps clear everywhere."""
    p = np.asarray(poses, dtype=np.float64)
    pts = p[apart_from_previous(p), :2]
    if len(pts) < 3:
        return p.copy()
    out = [pts[0]]
    for k in range(1, len(pts) - 1):
        a, b, c = pts[k - 1], pts[k], pts[k + 1]
        la, lc = float(np.hypot(*(b - a))), float(np.hypot(*(c - b)))
        u1, u2 = (b - a) / la, (c - b) / lc
        turn = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], float(u1 @ u2))
        half = 0.5 * abs(turn)
        # share each segment with the neighbouring corners
        fit_m = 0.5 * min(la, lc) / math.tan(half) if half >= 1e-6 else 0.0
        if half < 1e-6:
            out.append(b)
        elif abs(turn) < max_turn_rad:
            radius = min(deviation_m / (1.0 / math.cos(half) - 1.0), fit_m)
            out.extend(_arc(b, u1, turn, radius, step_m))
        else:
            out.extend(_sharp(b, u1, turn, fit_m, step_m, keeps_clear))
    out.append(pts[-1])
    path = np.array(out)
    # two arcs that each take half of the segment between them meet in one point, given twice:
    # a zero-length step has no heading (a false reverse and two turns on the spot follow)
    return poses_from_points(path[apart_from_previous(path, _SAME_POINT_M)], float(p[-1, 2]))


def _arc(
    vertex: NDArray[np.float64], u1: NDArray[np.float64], turn: float, radius: float, step_m: float
) -> NDArray[np.float64]:
    """Points of the arc of ``radius`` tangent to both segments of a corner at ``vertex``
    entered along unit ``u1`` and turning by ``turn`` (rad, left positive)."""
    start = vertex - u1 * radius * math.tan(0.5 * abs(turn))
    side = math.copysign(1.0, turn)
    centre = start + side * radius * np.array([-u1[1], u1[0]])
    a0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
    n = max(2, math.ceil(radius * abs(turn) / step_m) + 1)
    ang = a0 + np.linspace(0.0, turn, n)
    return np.stack([centre[0] + radius * np.cos(ang), centre[1] + radius * np.sin(ang)], 1)


def _sharp(
    vertex: NDArray[np.float64],
    u1: NDArray[np.float64],
    turn: float,
    fit_m: float,
    step_m: float,
    keeps_clear: ClearTest | None,
) -> NDArray[np.float64]:
    """A sharp corner: the widest arc that fits and keeps clear, or the vertex itself."""
    if keeps_clear is not None and abs(turn) <= SHARP_TURN_MAX_RAD:
        for radius in SHARP_RADII_M:
            if radius > fit_m + _FIT_TOL_M:  # a rotated leg of exactly 2 r rounds to 2 r − ε
                continue
            arc = _arc(vertex, u1, turn, radius, step_m)
            if all(keeps_clear(float(x), float(y)) for x, y in arc):
                return arc
    return vertex[None, :]
