import numpy as np
import pytest

from core.planning import plan
from core.scenarios.missions import KINDS, SOLVABLE_INFLATE_M, random_mission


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
