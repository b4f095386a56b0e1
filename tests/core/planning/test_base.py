"""plan(): validation, typed errors with what to fix, options, the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import GoalOccupied, InvalidOption, NoPath, OutOfMap, StartOccupied
from core.geometry import Pose
from core.maps.grid import FREE, OCCUPIED, OccupancyGrid
from core.planning import PLANNERS, plan
from core.planning.base import check_pose_on_map, path_length_m
from tests.core.planning.grids import grid_from_rows

ROOM = grid_from_rows(
    [
        "..........",
        "..........",
        "....##....",
        "....##....",
        "..........",
    ],
    resolution_m=0.5,
)


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_start_in_obstacle_names_the_nearest_free_cell(name: str) -> None:
    with pytest.raises(StartOccupied, match=r"start \(2\.25, 1\.25\) m lies in an occupied cell"):
        plan(ROOM, (2.25, 1.25), (4.75, 0.25), planner=name)


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_goal_in_obstacle(name: str) -> None:
    with pytest.raises(GoalOccupied):
        plan(ROOM, (0.25, 0.25), (2.6, 1.4), planner=name)


def test_start_inside_the_inflation_says_how_far_to_move_and_what_inflate_m_would_do() -> None:
    with pytest.raises(StartOccupied) as err:
        plan(ROOM, (1.75, 1.25), (4.75, 0.25), inflate_m=0.6)
    msg = str(err.value)
    assert "0.50 m from an obstacle, inside inflate_m=0.6 m" in msg
    assert "lower inflate_m below 0.50" in msg
    assert "move it at least" in msg


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_outside_the_map_gives_the_map_extent(name: str) -> None:
    with pytest.raises(OutOfMap, match=r"x 0\.00\.\.5\.00 m and y 0\.00\.\.2\.50 m"):
        plan(ROOM, (0.25, 0.25), (5.2, 1.0), planner=name)


@pytest.mark.parametrize("bad", [(math.nan, 1.0), (1.0, math.inf), (1.0, 1.0, math.nan)])
def test_non_finite_input_is_rejected(bad: tuple[float, ...]) -> None:
    with pytest.raises(OutOfMap, match="non-finite"):
        plan(ROOM, bad, (4.75, 0.25))


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_walled_off_goal_is_no_path(name: str) -> None:
    grid = grid_from_rows(["..#..", "..#..", "..#.."])
    with pytest.raises(NoPath, match="walled off"):
        plan(grid, (0.5, 0.5), (4.5, 2.5), planner=name)


def test_options_a_planner_does_not_read_are_refused() -> None:
    with pytest.raises(InvalidOption, match="takes no option 'connect'"):
        plan(ROOM, (0.25, 0.25), (4.75, 0.25), planner="rrt", connect=2)
    with pytest.raises(InvalidOption, match="inflate_m must be"):
        plan(ROOM, (0.25, 0.25), (4.75, 0.25), inflate_m=math.nan)
    with pytest.raises(InvalidOption, match="unknown planner"):
        plan(ROOM, (0.25, 0.25), (4.75, 0.25), planner="dstar")
    with pytest.raises(InvalidOption, match="drivable"):
        plan(ROOM, (0.25, 0.25), (4.75, 0.25), planner="hybrid_astar", smooth=True)


def test_no_options_plans_on_the_grid_as_given() -> None:
    # a one-cell gap: passable as given, closed by any inflation
    grid = grid_from_rows(["#.#", "#.#", "#.#"], resolution_m=0.1)
    r = plan(grid, (0.15, 0.05), (0.15, 0.25))
    assert r.length_m == pytest.approx(0.2)
    with pytest.raises(StartOccupied):
        plan(grid, (0.15, 0.05), (0.15, 0.25), inflate_m=0.1)


def test_result_fields_and_length_of_returned_path() -> None:
    r = plan(ROOM, (0.25, 0.25), (4.75, 2.25), smooth=True)
    assert r.planner == "astar"
    assert r.poses.shape[1] == 3
    assert r.length_m == pytest.approx(path_length_m(r.poses))
    assert r.time_s > 0
    assert r.stats["points_before_smoothing"] >= len(r.poses)


def test_start_equal_to_goal_is_a_single_pose() -> None:
    grid = OccupancyGrid.from_array(np.zeros((3, 3), dtype=bool), 1.0)
    r = plan(grid, (1.5, 1.5), (1.6, 1.4))
    assert r.length_m == 0.0
    assert len(r.poses) == 1


def test_a_pose_must_lie_on_a_free_cell_of_the_map() -> None:
    cells = np.full((20, 40), FREE, dtype=np.uint8)
    cells[:, 20:] = OCCUPIED  # x from 1.0 m on is a wall
    grid = OccupancyGrid(cells, 0.1, (-1.0, -0.5))
    check_pose_on_map(grid, Pose(0.95, 1.45, 0.0), "goal")  # the last free cell
    with pytest.raises(OutOfMap, match=r"x -1.00..3.00 m and y -0.50..1.50 m"):
        check_pose_on_map(grid, Pose(3.05, 0.0, 0.0), "goal")
    with pytest.raises(GoalOccupied, match=r"nearest free cell centre is \(0.95, 0.05\)"):
        check_pose_on_map(grid, Pose(1.23, 0.0, 0.0), "goal")
    # the localizer's pose is where the next plan starts: refused as a start
    with pytest.raises(StartOccupied, match=r"pose \(1.23, 0.00\) m lies in an occupied cell"):
        check_pose_on_map(grid, Pose(1.23, 0.0, 0.0), "pose")
    with pytest.raises(OutOfMap, match="non-finite"):
        check_pose_on_map(grid, Pose(0.0, math.nan, 0.0), "start")
