"""The compiled Hybrid A*: free paths on the goal heading, as short as the Python planner it
replaced (within 0.5 %), an admissible 2-D heuristic (corners hugged too), and the cached 2-D
heuristic rebuilt for a new map or goal."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.geometry import Pose
from core.maps import load_map
from core.planning import _hybrid_kernel as kernel
from core.planning import dubins, plan
from core.planning.collision import GridChecker
from core.planning.corner_lattice import END_SLACK_CELLS, LATTICE_RATIO, lower_bound_cells
from core.planning.hybrid_astar import holonomic_heuristic_m
from tests.core.planning.grids import rectangles_grid

FLOOR = rectangles_grid([(3.0, 0.0, 0.6, 6.0), (6.5, 4.0, 0.6, 6.0)], 10.0, 0.1)
MAPS = Path(__file__).resolve().parents[3] / "maps"

#: (start, goal, path length of the Python planner at commit 6abf410 with inflate_m=0.25)
OLD_LENGTHS_M = [
    ((1.0, 1.0, 0.0), (9.0, 9.0, math.pi), 17.9371),
    ((1.0, 1.0, 0.0), (9.0, 9.0, 0.0), 17.7230),
    ((1.0, 9.0, -math.pi / 2), (9.0, 1.0, math.pi / 2), 12.5373),
]


def _max_curvature(poses: np.ndarray) -> float:
    ds = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    dth = np.abs(np.angle(np.exp(1j * np.diff(poses[:, 2]))))
    moving = ds > 1e-9
    return float(np.max(2 * np.sin(dth[moving] / 2) / ds[moving]))


@pytest.mark.parametrize(("start", "goal", "old_m"), OLD_LENGTHS_M)
def test_path_is_free_on_the_goal_heading_and_as_short_as_the_python_planner(
    start: tuple[float, float, float], goal: tuple[float, float, float], old_m: float
) -> None:
    r = plan(FLOOR, start, goal, planner="hybrid_astar", inflate_m=0.25)
    assert GridChecker(FLOOR.inflate(0.25)).polyline_free(r.poses)
    assert abs(math.remainder(r.poses[-1, 2] - goal[2], 2 * math.pi)) < 1e-9
    assert r.poses[-1, :2] == pytest.approx(goal[:2], abs=1e-9)
    assert _max_curvature(r.poses) <= 1 / 0.5 + 1e-6
    # 0.5 %: the admissible 2-D bound gives way by up to 0.4 m near its ends, which moves where
    # the curve part of the weighted heuristic takes over (the first problem: 17.970 m)
    assert r.length_m <= old_m * (1 + 5e-3)


def test_curve_part_of_the_heuristic_is_the_dubins_length() -> None:
    signs, params, lengths = kernel.scratch()
    for start, goal, _ in OLD_LENGTHS_M:
        h = kernel.curve_length(*start, *goal, 0.5, False, signs, params, lengths)
        # Dubins 1957: no forward path of curvature <= 2 is shorter
        ref = dubins.shortest_path(Pose(*start), Pose(*goal), 0.5).length_m
        assert h == pytest.approx(ref, rel=1e-12)


def test_2d_heuristic_never_exceeds_the_shortest_way_around_a_wall() -> None:
    # one wall x in [2, 2.5], y in [0, 3] on a 5 x 5 m floor: from the left to the right of it
    # every free curve passes above the wall's top corners, so |p - c1| + 0.5 + |c2 - q| with
    # c1 = (2, 3), c2 = (2.5, 3) is the shortest free length for points below 3 m (a curve
    # hugging the corners, which a path through cell centres cannot follow)
    grid = rectangles_grid([(2.0, 0.0, 0.5, 3.0)], 5.0, 0.1)
    blocked = GridChecker(grid).blocked
    gx, gy = 4.03, 0.57
    goal_cell = int(gy / 0.1) * 50 + int(gx / 0.1)
    h, _ = holonomic_heuristic_m(blocked, 0.1, goal_cell)
    # and no lower than its proof allows: a lattice path is no shorter than the way between its
    # end corners, each within a cell diagonal of p and q, less the ends' slack
    loss_m = 0.1 * (2 * math.sqrt(2.0) + END_SLACK_CELLS)
    rng = np.random.default_rng(3)
    for x, y in rng.uniform((0.05, 0.05), (1.95, 2.95), size=(300, 2)):
        true_m = math.hypot(2.0 - x, 3.0 - y) + 0.5 + math.hypot(gx - 2.5, gy - 3.0)
        got = h[int(y / 0.1), int(x / 0.1)]
        assert (true_m - loss_m) / LATTICE_RATIO - 1e-9 <= got <= true_m


def test_2d_heuristic_is_a_lower_bound_in_random_clutter() -> None:
    # the exact shortest length from a cell's corners to the goal's corners, against obstacles
    # of unit squares, is the visibility-graph distance; the bound must stay below it for every
    # corner of every free cell (and so for every point between them, by the lemma's ends)
    rng = np.random.default_rng(7)
    occ = rng.random((14, 14)) < 0.25
    occ[0, 0] = occ[-1, -1] = False
    blocked = occ.astype(np.uint8)
    h = lower_bound_cells(blocked, 14 * 14 - 1)
    geo = _corner_geodesics(occ, (13, 13))
    for y, x in zip(*np.nonzero(~occ), strict=True):
        corners = [geo[y + j, x + i] for j in (0, 1) for i in (0, 1)]
        assert h[y, x] <= min(corners) + 1e-9


def test_cached_2d_heuristic_is_rebuilt_for_a_new_map_or_goal() -> None:
    blocked = GridChecker(FLOOR).blocked.copy()
    first, cached = holonomic_heuristic_m(blocked, 0.1, 505)
    assert not cached
    again, cached = holonomic_heuristic_m(blocked, 0.1, 505)
    assert cached and again is first
    _, cached = holonomic_heuristic_m(blocked, 0.1, 506)
    assert not cached
    blocked[50, 10:20] = 1  # a new wall across the floor
    changed, cached = holonomic_heuristic_m(blocked, 0.1, 505)
    assert not cached
    assert not np.array_equal(changed, first)


def test_forward_heading_pairs_between_the_courtyard_stations_give_free_drivable_paths() -> None:
    grid = load_map(MAPS / "courtyard.yaml")
    checker = GridChecker(grid.inflate(0.30))
    (ax, ay, _), (bx, by, _) = grid.stations["home"], grid.stations["goal"]
    # home faces the map's left edge at pi and the goal is met from the wall behind it at pi:
    # forward-only arcs of radius 0.5 m cannot do those (NoPath / budget)
    headings = [0.0, math.pi / 2, -math.pi / 2]
    for ta in headings:
        for tb in headings:
            r = plan(grid, (ax, ay, ta), (bx, by, tb), planner="hybrid_astar", inflate_m=0.30)
            assert checker.polyline_free(r.poses), (ta, tb)
            assert _max_curvature(r.poses) <= 1 / 0.5 + 1e-6, (ta, tb)
            assert abs(math.remainder(r.poses[-1, 2] - tb, 2 * math.pi)) < 1e-9


def _segment_in_free_space(occ: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether the segment between lattice points a and b lies in the union of the free closed
    cells: cut it where it crosses grid lines; each piece lies in one open cell or along one
    edge, so its midpoint decides it (an edge is free when a cell beside it is)."""
    ny, nx = occ.shape
    (ax, ay), (bx, by) = a, b
    ts = {0.0, 1.0}
    for k in range(min(ax, bx), max(ax, bx) + 1):
        if bx != ax:
            ts.add((k - ax) / (bx - ax))
    for k in range(min(ay, by), max(ay, by) + 1):
        if by != ay:
            ts.add((k - ay) / (by - ay))
    cuts = sorted(ts)
    for t0, t1 in zip(cuts[:-1], cuts[1:], strict=True):
        x, y = ax + 0.5 * (t0 + t1) * (bx - ax), ay + 0.5 * (t0 + t1) * (by - ay)
        xs = [round(x) - 1, round(x)] if abs(x - round(x)) < 1e-9 else [math.floor(x)]
        ys = [round(y) - 1, round(y)] if abs(y - round(y)) < 1e-9 else [math.floor(y)]
        if not any(0 <= i < nx and 0 <= j < ny and not occ[j, i] for i in xs for j in ys):
            return False
    return True


def _corner_geodesics(occ: np.ndarray, goal_cell_xy: tuple[int, int]) -> np.ndarray:
    """Shortest free length (cells) from every lattice point to the nearest corner of the goal
    cell: Dijkstra on the visibility graph of the lattice points (scipy, independent code)."""
    from scipy.sparse import lil_matrix
    from scipy.sparse.csgraph import dijkstra

    ny, nx = occ.shape
    pts = [(i, j) for j in range(ny + 1) for i in range(nx + 1)]
    graph = lil_matrix((len(pts), len(pts)))
    for m, p in enumerate(pts):
        for k in range(m + 1, len(pts)):
            if _segment_in_free_space(occ, p, pts[k]):
                graph[m, k] = graph[k, m] = math.dist(p, pts[k])
    gx, gy = goal_cell_xy
    goals = [(gy + j) * (nx + 1) + gx + i for j in (0, 1) for i in (0, 1)]
    dist = dijkstra(graph.tocsr(), directed=False, indices=goals, min_only=True)
    return np.asarray(dist).reshape(ny + 1, nx + 1)
