"""The committed maps in maps/: reproducible, and meeting the constraints of issue 3."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from core.maps import Obstacle, OccupancyGrid, load_map, load_world
from core.robot import P3DX

ROOT = Path(__file__).resolve().parents[3]
MAPS = ROOT / "maps"
START, GOAL = (0.35, 3.05), (7.87, 2.98)
ROBOT_R = P3DX.radius_m


def test_the_generator_reproduces_the_committed_files(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("make_maps", ROOT / "scripts" / "make_maps.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(tmp_path)
    for name in mod.OUTPUTS:
        assert (tmp_path / name).read_bytes() == (MAPS / name).read_bytes(), name


def _reachable(grid: OccupancyGrid, radius_m: float, points: list[tuple[float, float]]) -> bool:
    """Flood fill on the grid inflated by the robot radius (4-connected): one region for all."""
    labels, _ = ndimage.label(~grid.inflate(radius_m).occupied())
    ids = {int(labels[grid.world_to_cell(x, y)[::-1]]) for x, y in points}
    return len(ids) == 1 and 0 not in ids


def _straight_line_collides(grid: OccupancyGrid, radius_m: float) -> bool:
    t = np.linspace(0.0, 1.0, 400)
    xs = START[0] + t * (GOAL[0] - START[0])
    ys = START[1] + t * (GOAL[1] - START[1])
    return any(grid.collides_circle(x, y, radius_m) for x, y in zip(xs, ys, strict=True))


@pytest.mark.parametrize("name", ["courtyard.yaml", "courtyard.map"])
def test_courtyard_start_and_goal_are_clear_and_the_map_lets_a_robot_drive_straight(
    name: str,
) -> None:
    grid = load_map(MAPS / name)
    assert ROBOT_R == 0.25
    assert 8.0 <= grid.width_m <= 9.5 and 5.5 <= grid.height_m <= 6.5  # "about 8 × 6 m"
    assert grid.stations["home"] == pytest.approx((*START, 0.0))
    assert grid.stations["goal"] == pytest.approx((*GOAL, 0.0))
    assert grid.station_kinds == {"home": "home", "goal": "goal"}
    for x, y in (START, GOAL):
        assert not grid.collides_circle(x, y, 0.5)  # ≥ 0.5 m from every wall and obstacle
    assert not _straight_line_collides(grid, ROBOT_R + 0.1)


def test_courtyard_has_two_obstacles_on_the_map_and_three_more_in_the_world() -> None:
    grid = load_map(MAPS / "courtyard.yaml")
    labels, n = ndimage.label(grid.occupied())
    assert n == 3  # the walls and two obstacles
    world = load_world(MAPS / "courtyard.world.yaml")
    assert world.map_path == MAPS / "courtyard.yaml" and len(world.obstacles) == 3
    true = world.true_grid()
    seen = world.true_grid(min_height_m=0.25)  # the sonars see all three
    np.testing.assert_array_equal(seen.cells, true.cells)
    # Each unmapped obstacle is on or within a robot radius of the straight line ...
    for ob in world.obstacles:
        d = _distance_to_segment(ob.x, ob.y)
        assert d - _extent(ob) < ROBOT_R
        assert all(ob.distance_to(x, y) >= 1.0 for x, y in (START, GOAL))
    assert _straight_line_collides(true, ROBOT_R)
    # ... but a way round is left, with a margin of 5 cm.
    assert _reachable(true, ROBOT_R + 0.05, [START, GOAL])


def test_courtyard_true_map_for_mobilesim_holds_all_five_obstacles() -> None:
    grid = load_map(MAPS / "courtyard-true.map")
    assert ndimage.label(grid.occupied())[1] == 6
    assert _straight_line_collides(grid, ROBOT_R)
    assert _reachable(grid, ROBOT_R + 0.05, [START, GOAL])


def _distance_to_segment(x: float, y: float) -> float:
    p, a, b = np.array([x, y]), np.array(START), np.array(GOAL)
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def _extent(ob: Obstacle) -> float:
    return ob.radius_m if ob.shape == "circle" else math.hypot(*ob.size_m) / 2


def test_warehouse_stations_are_clear_and_mutually_reachable() -> None:
    grid = load_map(MAPS / "warehouse.yaml")
    assert grid.resolution_m == 0.05 and grid.width_m >= 30.0 and grid.height_m >= 20.0
    kinds = grid.station_kinds
    assert list(kinds.values()).count("dock") == 1
    assert sum(k == "pickup" for k in kinds.values()) >= 3
    assert sum(k == "dropoff" for k in kinds.values()) >= 3
    for name, kind in kinds.items():
        assert name.startswith(kind), name  # dock, pickup_*, dropoff_*
    points = [(x, y) for x, y, _ in grid.stations.values()]
    for (x, y), name in zip(points, grid.stations, strict=True):
        assert not grid.collides_circle(x, y, 0.5), name
    assert _reachable(grid, ROBOT_R, points)


def test_warehouse_aisles_are_at_least_1_6_m_wide() -> None:
    grid = load_map(MAPS / "warehouse.yaml")
    # Free runs along vertical lines through the rack rows (x = 5 m and 15 m).
    for x in (5.0, 15.0):
        free = ~grid.occupied()[:, grid.world_to_cell(x, 0.0)[0]]
        labels, n = ndimage.label(free)
        runs = np.bincount(labels)[1:] * grid.resolution_m  # lengths of the free stretches
        assert n >= 5 and runs.min() >= 1.6


def test_warehouse_world_has_a_low_obstacle_and_a_moving_one() -> None:
    world = load_world(MAPS / "warehouse.world.yaml")
    assert any(o.height_m < 0.25 for o in world.obstacles)
    assert any(o.moving for o in world.obstacles)
    grid = world.load_map()
    points = [(x, y) for x, y, _ in grid.stations.values()]
    assert _reachable(world.true_grid(), ROBOT_R, points)
