"""Shortcutting of polyline paths that never leaves the free cells of the (inflated) grid.

Greedy string pulling: from an anchor vertex, keep the farthest following vertex that a free
straight segment reaches; then do the same from the goal backwards, which undoes the greedy
pass's bias toward early corners. Every new segment is checked exactly
(:mod:`core.planning.collision`) against the grid the path was planned on, so the clearance the
inflation bought is kept.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.maps.grid import OccupancyGrid
from core.planning.base import poses_from_points
from core.planning.collision import GridChecker


def _pull(checker: GridChecker, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    keep = [0]
    anchor = 0
    for j in range(2, len(pts)):
        a, b = pts[anchor], pts[j]
        if not checker.segment_free(float(a[0]), float(a[1]), float(b[0]), float(b[1])):
            anchor = j - 1
            keep.append(anchor)
    keep.append(len(pts) - 1)
    return pts[keep]


def shortcut(grid: OccupancyGrid, poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """A shorter (or equal) polyline through a subset of ``poses``' points, free on ``grid``.

    Args:
        grid: the grid the path was planned on (already inflated).
        poses: (N, 2+) path; its segments must be free on ``grid``.

    Returns:
        (M, 3) poses heading along each next segment; the last keeps the input's last heading.
    """
    p = np.asarray(poses, dtype=np.float64)
    if len(p) < 3:
        return p.copy() if p.shape[1] == 3 else poses_from_points(p[:, :2], 0.0)
    checker = GridChecker(grid)
    pts = _pull(checker, p[:, :2])
    pts = _pull(checker, pts[::-1])[::-1]
    final = float(p[-1, 2]) if p.shape[1] >= 3 else 0.0
    return poses_from_points(pts, final)
