"""Hybrid A*: drivable (curvature within 1/r), exact goal pose, reverse, free cells."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import NoPath, PlanningTimeout
from core.planning import plan
from tests.core.planning.grids import poses_in_free_cells, rectangles_grid

FLOOR = rectangles_grid([(3.0, 0.0, 0.6, 6.0), (6.5, 4.0, 0.6, 6.0)], 10.0, 0.1)


def _max_curvature(poses: np.ndarray) -> float:
    ds = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    dth = np.abs(np.angle(np.exp(1j * np.diff(poses[:, 2]))))
    moving = ds > 1e-9
    # radius of the arc through a chord: ds / (2 sin(Δθ / 2))
    return float(np.max(2 * np.sin(dth[moving] / 2) / ds[moving]))


def test_path_is_drivable_and_ends_at_the_goal_pose() -> None:
    r = plan(FLOOR, (1.0, 1.0, 0.0), (9.0, 9.0, math.pi), planner="hybrid_astar", inflate_m=0.25)
    assert _max_curvature(r.poses) <= 1 / 0.5 + 1e-6
    assert r.poses[0].tolist() == [1.0, 1.0, 0.0]
    assert r.poses[-1, :2] == pytest.approx([9.0, 9.0], abs=1e-9)
    assert abs(math.remainder(r.poses[-1, 2] - math.pi, 2 * math.pi)) < 1e-9
    assert poses_in_free_cells(FLOOR.inflate(0.25), r.poses)
    assert r.stats["reverse_m"] == 0.0


def test_larger_radius_gives_gentler_paths() -> None:
    a, b = (1.0, 1.0, 0.0), (9.0, 9.0, 0.0)
    tight = plan(FLOOR, a, b, planner="hybrid_astar", turning_radius_m=0.5)
    gentle = plan(FLOOR, a, b, planner="hybrid_astar", turning_radius_m=1.0)
    # each within its own bound, and the 0.5 m path uses turns the 1 m one may not
    assert _max_curvature(gentle.poses) <= 1.0 + 1e-6 < _max_curvature(tight.poses)
    assert _max_curvature(tight.poses) <= 2.0 + 1e-6


def test_reverse_gets_out_of_a_dead_end() -> None:
    # a 1.2 m wide corridor closed at the right; the robot faces the closed end
    occ = np.zeros((40, 80), dtype=bool)
    occ[:14, 20:] = True
    occ[26:, 20:] = True
    occ[:, 76:] = True
    from core.maps.grid import OccupancyGrid

    grid = OccupancyGrid.from_array(occ, 0.1)
    start, goal = (6.0, 2.0, 0.0), (1.0, 3.5, math.pi)
    with pytest.raises((NoPath, PlanningTimeout)):
        plan(grid, start, goal, planner="hybrid_astar", turning_radius_m=1.0, iterations=20000)
    r = plan(grid, start, goal, planner="hybrid_astar", turning_radius_m=1.0, reverse=True)
    assert r.stats["reverse_m"] > 1.0
    assert _max_curvature(r.poses) <= 1.0 + 1e-6
    assert poses_in_free_cells(grid, r.poses)


def test_free_goal_heading_still_reaches_the_goal_position() -> None:
    r = plan(FLOOR, (1.0, 1.0), (9.0, 9.0), planner="hybrid_astar", inflate_m=0.25)
    assert r.poses[-1, :2] == pytest.approx([9.0, 9.0], abs=1e-9)
    assert _max_curvature(r.poses) <= 2.0 + 1e-6
