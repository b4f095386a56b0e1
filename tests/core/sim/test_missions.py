import numpy as np
import pytest

from core.maps.grid import OccupancyGrid
from core.planning import plan
from core.scenarios.missions import (
    KINDS,
    SOLVABLE_INFLATE_M,
    WALKER_CLEAR_M,
    WALKER_RADIUS_M,
    random_mission,
)


def test_the_same_seed_gives_the_same_mission() -> None:
    a, b = random_mission(7), random_mission(7)
    assert a.kind == b.kind and a.start == b.start and a.goal == b.goal
    assert np.array_equal(a.grid.cells, b.grid.cells) and a.world == b.world


@pytest.mark.parametrize("kind", KINDS)
def test_a_mission_blocks_the_planned_route_but_leaves_a_way_round(kind: str) -> None:
    m = random_mission(3, kind)  # type: ignore[arg-type]
    assert m.kind == kind
    on_map = plan(m.grid, m.start, m.goal, "astar", inflate_m=SOLVABLE_INFLATE_M, smooth=True)
    truth = m.world.rasterise(m.grid)
    blocked = truth.inflate(SOLVABLE_INFLATE_M)
    p = on_map.poses[:, :2]
    dense = np.concatenate([np.linspace(a, b, 40) for a, b in zip(p[:-1], p[1:], strict=True)])
    assert any(not blocked.is_free(x, y) for x, y in dense)  # the route is blocked
    detour = plan(truth, m.start, m.goal, "astar", inflate_m=SOLVABLE_INFLATE_M)
    assert detour.length_m >= on_map.length_m
    assert all(o.height_m >= 0.3 for o in m.world.obstacles)  # the sonars can see them all


def _distance_to_cells_m(grid: OccupancyGrid, x_m: float, y_m: float) -> float:
    """The exact distance from a point to the nearest occupied cell's square."""
    iy, ix = np.nonzero(grid.occupied())
    res = grid.resolution_m
    dx = np.maximum(np.abs(x_m - (ix + 0.5) * res) - res / 2, 0.0)
    dy = np.maximum(np.abs(y_m - (iy + 0.5) * res) - res / 2, 0.0)
    return float(np.hypot(dx, dy).min())


def test_no_walker_of_seeds_1_to_200_walks_through_an_obstacle() -> None:
    # until session 18 the walkers of 6 and 25 walked through a box; 36's lane was clear and
    # stays; the mapped surfaces are measured to the cells' edges, not their centres
    walkers = 0
    for seed in range(1, 201):
        m = random_mission(seed)
        lane = [o for o in m.world.obstacles if o.name == "walker"]
        if seed == 36:
            assert lane[0].x == pytest.approx(8.181497210709633, abs=1e-12)
        if not lane:
            continue
        walkers += 1
        (walker,) = lane
        others = [o for o in m.world.obstacles if o.name != "walker"]
        need_m = WALKER_RADIUS_M + WALKER_CLEAR_M
        for y in np.arange(walker.y, m.grid.shape[0] * m.grid.resolution_m - 0.5, 0.05):
            assert all(o.distance_to(walker.x, y) >= need_m for o in others)
            assert _distance_to_cells_m(m.grid, walker.x, y) >= need_m
    assert walkers >= 10  # measured: 13


def test_a_walker_with_no_clear_lane_within_half_a_metre_is_left_out() -> None:
    # mission 906: the route's blocker stands in the middle of the cross aisle
    assert [o for o in random_mission(906).world.obstacles if o.name == "walker"] == []
