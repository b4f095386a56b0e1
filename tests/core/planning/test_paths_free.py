"""Property: no planner's path enters an occupied cell of the inflated grid; smoothing neither."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from core.errors import NoPath, PlanningTimeout
from core.planning import plan
from core.planning.base import path_length_m
from core.planning.collision import GridChecker
from core.planning.smoothing import shortcut
from tests.core.planning.grids import poses_in_free_cells, rectangles_grid

box = st.tuples(st.floats(0.0, 7.0), st.floats(0.0, 7.0), st.floats(0.2, 2.5), st.floats(0.2, 2.5))
OPTIONS = {
    "astar": {"connect": 2},
    "rrt": {"seed": 1},
    "rrtstar": {"seed": 1, "iterations": 400},
    "hybrid_astar": {"iterations": 4000},
}


@pytest.mark.parametrize("name", sorted(OPTIONS))
@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(boxes=st.lists(box, min_size=1, max_size=5), inflate=st.sampled_from([0.0, 0.15, 0.3]))
def test_path_stays_in_free_inflated_cells(
    name: str, boxes: list[tuple[float, float, float, float]], inflate: float
) -> None:
    grid = rectangles_grid(boxes, 8.0, 0.1)
    inflated = grid.inflate(inflate) if inflate else grid
    start, goal = (0.55, 0.55, 0.0), (7.45, 7.45, 0.0)
    assume(inflated.is_free(*start[:2]) and inflated.is_free(*goal[:2]))
    try:
        r = plan(grid, start, goal, planner=name, inflate_m=inflate, **OPTIONS[name])
    except (NoPath, PlanningTimeout):
        return
    assert poses_in_free_cells(inflated, r.poses)
    if name != "hybrid_astar":  # polylines: every segment, exactly
        assert GridChecker(inflated).polyline_free(r.poses)
        smooth = shortcut(inflated, r.poses)
        assert GridChecker(inflated).polyline_free(smooth)
        assert path_length_m(smooth) <= r.length_m + 1e-9
        assert smooth[0, :2].tolist() == r.poses[0, :2].tolist()
        assert smooth[-1, :2].tolist() == r.poses[-1, :2].tolist()


def test_smoothing_an_astar_staircase_gives_the_straight_line() -> None:
    grid = rectangles_grid([], 5.0, 0.1)
    r = plan(grid, (0.05, 0.05), (4.95, 2.05), smooth=True)
    assert len(r.poses) == 2
    assert r.length_m == pytest.approx(math.hypot(4.9, 2.0))
