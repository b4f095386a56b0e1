import numpy as np
import pytest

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


@pytest.mark.parametrize("seed", [6, 25, 36, 804, 906])
def test_a_walker_never_walks_through_an_obstacle(seed: int) -> None:
    # until session 18 the walkers of 6, 25, 804 and 906 walked through a box or pillar (906's
    # stepped out of the route's blocker onto the robot); 36's lane was clear and stays
    m = random_mission(seed)
    walkers = [o for o in m.world.obstacles if o.name == "walker"]
    others = [o for o in m.world.obstacles if o.name != "walker"]
    if seed == 906:  # no lane within 0.5 m clears the blocker in the middle of its aisle
        assert walkers == []
        return
    (walker,) = walkers
    if seed == 36:
        assert walker.x == pytest.approx(8.181497210709633, abs=1e-12)
    clear = m.grid.distance_to_obstacle_m()
    need_m = WALKER_RADIUS_M + WALKER_CLEAR_M
    for y in np.arange(walker.y, m.grid.shape[0] * m.grid.resolution_m - 0.5, 0.05):
        assert all(o.distance_to(walker.x, y) >= need_m for o in others)
        row, col = int(y / m.grid.resolution_m), int(walker.x / m.grid.resolution_m)
        assert clear[row, col] >= need_m
