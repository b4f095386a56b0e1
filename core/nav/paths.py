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
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from core.planning.base import poses_from_points


def round_corners(
    poses: NDArray[np.float64],
    max_turn_rad: float = 0.5,
    deviation_m: float = 0.02,
    step_m: float = 0.05,
) -> NDArray[np.float64]:
    """``poses`` (N, 3, forward driving) with each corner turning by less than
    ``max_turn_rad`` replaced by a tangent arc that stays within ``deviation_m`` of it."""
    p = np.asarray(poses, dtype=np.float64)
    keep = np.concatenate(([True], np.hypot(*np.diff(p[:, :2], axis=0).T) > 1e-9))
    pts = p[keep, :2]
    if len(pts) < 3:
        return p.copy()
    out = [pts[0]]
    for k in range(1, len(pts) - 1):
        a, b, c = pts[k - 1], pts[k], pts[k + 1]
        la, lc = float(np.hypot(*(b - a))), float(np.hypot(*(c - b)))
        u1, u2 = (b - a) / la, (c - b) / lc
        turn = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], float(u1 @ u2))
        half = 0.5 * abs(turn)
        if half < 1e-6 or abs(turn) >= max_turn_rad:
            out.append(b)
            continue
        radius = deviation_m / (1.0 / math.cos(half) - 1.0)
        radius = min(radius, 0.5 * min(la, lc) / math.tan(half))  # share each segment
        t = radius * math.tan(half)
        start = b - u1 * t
        side = math.copysign(1.0, turn)
        centre = start + side * radius * np.array([-u1[1], u1[0]])
        a0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
        n = max(2, math.ceil(radius * abs(turn) / step_m) + 1)
        ang = a0 + np.linspace(0.0, turn, n)
        out.extend(
            np.stack([centre[0] + radius * np.cos(ang), centre[1] + radius * np.sin(ang)], 1)
        )
    out.append(pts[-1])
    return poses_from_points(np.array(out), float(p[-1, 2]))
