"""A*: optimal against brute force and Moving AI, no corner cutting, straight ties."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from core.errors import NoPath
from core.maps.grid import OccupancyGrid
from core.maps.movingai import load_movingai_map, load_scenarios, scenario_points
from core.planning import plan
from core.planning.base import path_length_m
from core.planning.collision import GridChecker
from tests.core.planning.grids import grid_from_rows, octile_dijkstra

MOVINGAI = Path(__file__).parents[2] / "data" / "movingai"


@settings(max_examples=60, deadline=None)
@given(
    occ=arrays(np.bool_, st.tuples(st.integers(2, 12), st.integers(2, 12)), elements=st.booleans())
)
def test_astar_is_optimal_against_brute_force_dijkstra(occ: np.ndarray) -> None:
    occ = occ.copy()
    ny, nx = occ.shape
    occ[0, 0] = occ[ny - 1, nx - 1] = False
    grid = OccupancyGrid.from_array(occ, 0.5)
    want = octile_dijkstra(occ, (0, 0), (nx - 1, ny - 1)) * 0.5
    if math.isinf(want):
        with pytest.raises(NoPath):
            plan(grid, (0.25, 0.25), (nx * 0.5 - 0.25, ny * 0.5 - 0.25))
        return
    r = plan(grid, (0.25, 0.25), (nx * 0.5 - 0.25, ny * 0.5 - 0.25))
    assert r.length_m == pytest.approx(want, abs=1e-9)
    assert path_length_m(r.poses) == pytest.approx(r.length_m, abs=1e-9)
    assert GridChecker(grid).polyline_free(r.poses)


@settings(max_examples=40, deadline=None)
@given(occ=arrays(np.bool_, (10, 10), elements=st.sampled_from([False, False, False, True])))
def test_more_directions_are_never_longer(occ: np.ndarray) -> None:
    occ = occ.copy()
    occ[0, 0] = occ[9, 9] = False
    grid = OccupancyGrid.from_array(occ, 1.0)
    try:
        lengths = [plan(grid, (0.5, 0.5), (9.5, 9.5), connect=c).length_m for c in (1, 2, 3)]
    except NoPath:
        return
    assert lengths[1] <= lengths[0] + 1e-9
    assert lengths[2] <= lengths[1] + 1e-9


def test_no_squeezing_between_diagonal_obstacles() -> None:
    grid = grid_from_rows(
        [
            "..#",
            ".#.",
            "#..",
        ]
    )
    # the only way from the lower-left to the upper-right would pass two corners
    for connect in (1, 2, 3):
        with pytest.raises(NoPath):
            plan(grid, (0.5, 1.5), (2.5, 1.5), connect=connect)


def test_no_corner_cutting_around_a_single_block() -> None:
    grid = grid_from_rows(
        [
            "...",
            ".#.",
            "...",
        ]
    )
    r = plan(grid, (0.5, 0.5), (2.5, 2.5))
    # every diagonal here would touch the block's corner, so only the four sides remain
    assert r.length_m == pytest.approx(4.0)


def test_16_directions_use_knight_moves_in_the_open() -> None:
    grid = OccupancyGrid.from_array(np.zeros((5, 5), dtype=bool), 1.0)
    assert plan(grid, (0.5, 0.5), (2.5, 1.5), connect=2).length_m == pytest.approx(math.sqrt(5))
    assert plan(grid, (0.5, 0.5), (2.5, 1.5), connect=1).length_m == pytest.approx(1 + math.sqrt(2))
    assert plan(grid, (0.5, 0.5), (3.5, 2.5), connect=3).length_m == pytest.approx(math.sqrt(13))


def test_ties_give_a_path_with_one_turn() -> None:
    grid = OccupancyGrid.from_array(np.zeros((12, 12), dtype=bool), 1.0)
    r = plan(grid, (0.5, 0.5), (10.5, 4.5))
    assert r.length_m == pytest.approx(6 + 4 * math.sqrt(2))
    turns = int((np.abs(np.diff(r.poses[:-1, 2])) > 1e-9).sum())
    assert turns == 1


def test_path_runs_through_cell_centres_from_start_cell_to_goal_cell() -> None:
    grid = OccupancyGrid.from_array(np.zeros((4, 6), dtype=bool), 0.25, origin_xy=(-1.0, 2.0))
    r = plan(grid, (-0.9, 2.1), (0.4, 2.9))
    assert r.poses[0, :2] == pytest.approx([-0.875, 2.125])
    assert r.poses[-1, :2] == pytest.approx([0.375, 2.875])
    cells = (r.poses[:, :2] - np.array([-1.0, 2.0])) / 0.25 - 0.5
    assert np.allclose(cells, np.round(cells))


@pytest.mark.parametrize("stem", ["maze-32-32-2", "random-32-32-20"])
def test_movingai_scenarios_are_optimal(stem: str) -> None:
    grid = load_movingai_map(MOVINGAI / f"{stem}.map")
    scenarios = load_scenarios(MOVINGAI / f"{stem}-even-10.scen")[::5]
    assert len(scenarios) >= 20
    for s in scenarios:
        a, b = scenario_points(s, grid)
        assert plan(grid, a, b).length_m == pytest.approx(s.optimal_length, abs=1e-4), s.line
