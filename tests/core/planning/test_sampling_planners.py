"""RRT and RRT*: exact-free edges, exact ends, RRT* no longer than RRT, Dubins curvature."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import PlanningTimeout
from core.planning import plan
from core.planning.collision import GridChecker
from tests.core.planning.grids import poses_in_free_cells, rectangles_grid

BOXES = [(3.0, 0.0, 0.6, 6.0), (6.5, 4.0, 0.6, 6.0), (1.0, 7.0, 1.5, 1.0)]
FLOOR = rectangles_grid(BOXES, 10.0, 0.1)
START, GOAL = (1.0, 1.0), (9.0, 9.0)


@pytest.mark.parametrize("name", ["rrt", "rrtstar"])
def test_straight_edges_are_free_and_the_path_ends_exactly(name: str) -> None:
    r = plan(FLOOR, START, GOAL, planner=name, inflate_m=0.25, seed=3)
    inflated = FLOOR.inflate(0.25)
    assert GridChecker(inflated).polyline_free(r.poses)
    assert r.poses[0, :2].tolist() == [1.0, 1.0]
    assert r.poses[-1, :2].tolist() == [9.0, 9.0]
    steps = np.hypot(*np.diff(r.poses[:, :2], axis=0).T)
    assert steps.max() <= r.stats["max_connection_m"] + 1e-9


def test_rrtstar_is_not_longer_than_rrt_on_average() -> None:
    seeds = range(6)
    rrt = [plan(FLOOR, START, GOAL, planner="rrt", seed=s, inflate_m=0.25).length_m for s in seeds]
    star = [
        plan(
            FLOOR, START, GOAL, planner="rrtstar", seed=s, inflate_m=0.25, iterations=1500
        ).length_m
        for s in seeds
    ]
    assert np.mean(star) <= np.mean(rrt)
    # and it is reasonably close to the shortest way around the walls (A* is an upper bound)
    astar = plan(FLOOR, START, GOAL, inflate_m=0.25, connect=3).length_m
    assert np.mean(star) < 1.15 * astar


def test_same_seed_same_path() -> None:
    a = plan(FLOOR, START, GOAL, planner="rrtstar", seed=11, iterations=300)
    b = plan(FLOOR, START, GOAL, planner="rrtstar", seed=11, iterations=300)
    assert np.array_equal(a.poses, b.poses)


@pytest.mark.parametrize("name", ["rrt", "rrtstar"])
def test_dubins_steering_respects_the_turning_radius(name: str) -> None:
    r = plan(
        FLOOR,
        (1.0, 1.0, 0.0),
        (9.0, 9.0, math.pi / 2),
        planner=name,
        steering="dubins",
        turning_radius_m=0.5,
        inflate_m=0.2,
        seed=2,
        iterations=2000,
    )
    p = r.poses
    ds = np.hypot(*np.diff(p[:, :2], axis=0).T)
    dth = np.abs(np.angle(np.exp(1j * np.diff(p[:, 2]))))
    moving = ds > 1e-9
    # a chord of an arc of radius ρ ≥ r turning by Δθ has length 2ρ sin(Δθ/2) ≥ 2r sin(Δθ/2)
    assert np.all(2 * 0.5 * np.sin(dth[moving] / 2) <= ds[moving] + 1e-9)
    assert p[-1].tolist() == pytest.approx([9.0, 9.0, math.pi / 2], abs=1e-9)
    assert poses_in_free_cells(FLOOR.inflate(0.2), p)
    # and as a polyline: no chord between two samples cuts an inflated corner
    assert GridChecker(FLOOR.inflate(0.2)).polyline_free(p)


def test_budget_exhausted_is_a_timeout_with_advice() -> None:
    with pytest.raises(PlanningTimeout, match="raise iterations or time_limit_s"):
        plan(FLOOR, START, GOAL, planner="rrt", seed=0, iterations=5)


def test_bucket_nearest_neighbour_matches_brute_force() -> None:
    from core.planning.rrt_kernel import _add, _nearest

    rng = np.random.default_rng(5)
    n, cell, nbx, nby, ox, oy = 400, 0.9, 13, 9, -2.0, 3.0
    xs, ys, cost = np.empty(n), np.empty(n), np.empty(n)
    parent, child, sibling, nxt = (np.empty(n, dtype=np.int64) for _ in range(4))
    head = np.full(nbx * nby, -1, dtype=np.int64)
    pts = rng.uniform((ox, oy), (ox + 11.0, oy + 7.5), size=(n, 2))
    for i, (x, y) in enumerate(pts):
        _add(i, x, y, -1, 0.0, xs, ys, cost, parent, child, sibling, head, nxt, cell, nbx, nby,
             ox, oy)  # fmt: skip
    for q in rng.uniform((ox, oy), (ox + 11.0, oy + 7.5), size=(200, 2)):
        got = _nearest(xs, ys, head, nxt, cell, nbx, nby, ox, oy, q[0], q[1])
        d = np.hypot(*(pts - q).T)
        assert d[got] == pytest.approx(d.min(), abs=1e-12)


def test_dubins_kernel_edges_match_the_python_dubins_curves() -> None:
    """The compiled steering (shortest word, truncation, end pose, exact collision check) gives
    what :mod:`core.planning.dubins` and :class:`GridChecker` give, on random pose pairs."""
    from core.geometry import Pose
    from core.planning import dubins
    from core.planning.curves import collision_pieces
    from core.planning.rrt_dubins_kernel import _end, _free, _truncate, shortest_word

    inflated = FLOOR.inflate(0.25)
    checker = GridChecker(inflated)
    blocked = np.ascontiguousarray(inflated.occupied(), dtype=np.uint8)
    ox, oy = inflated.origin_xy
    rng = np.random.default_rng(7)
    free_seen = blocked_seen = 0
    for _ in range(3000):
        a = Pose(*rng.uniform((0.0, 0.0, -math.pi), (10.0, 10.0, math.pi)))
        b = Pose(a.x + rng.uniform(-2, 2), a.y + rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi))
        ref = dubins.shortest_path(a, b, 0.5).truncated(0.9)
        w, t, p, q = shortest_word(a.x, a.y, a.theta, b.x, b.y, b.theta, 0.5)
        t, p, q = _truncate(t, p, q, 0.9 / 0.5)
        assert dubins.WORDS[w] == ref.word
        assert (t, p, q) == pytest.approx(ref.params, abs=1e-12)
        x, y, th = _end(a.x, a.y, a.theta, w, t, p, q, 0.5)
        end = ref.end
        assert (x, y) == pytest.approx((end.x, end.y), abs=1e-9)
        assert math.remainder(th - end.theta, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        want = bool(checker.pieces_free(collision_pieces(ref.start, ref.segments)).all())
        got = _free(
            blocked, ox, oy, inflated.resolution_m, a.x, a.y, a.theta, w, t, p, q, 0.5,
            np.empty((1, 3), dtype=np.int64), np.empty((1, 3)),
        )  # fmt: skip
        assert got == want
        free_seen += want
        blocked_seen += not want
    assert free_seen > 300 and blocked_seen > 300  # both verdicts were exercised


def test_dubins_rrt_to_a_goal_with_a_free_heading_ends_on_it() -> None:
    r = plan(
        FLOOR, (1.0, 1.0, 0.0), GOAL, planner="rrt", steering="dubins", turning_radius_m=0.5,
        inflate_m=0.2, seed=1, iterations=20000,
    )  # fmt: skip
    assert r.poses[-1, :2].tolist() == pytest.approx([9.0, 9.0], abs=1e-9)
    assert GridChecker(FLOOR.inflate(0.2)).polyline_free(r.poses)


@pytest.mark.parametrize("steering", ["straight", "dubins"])
def test_rrtstar_samples_its_iterations_or_until_its_first_path_whichever_is_later(
    steering: str,
) -> None:
    for seed in range(3):
        r = plan(
            FLOOR, (1.0, 1.0, 0.0), (9.0, 9.0, math.pi / 2), planner="rrtstar",
            steering=steering, turning_radius_m=0.5, inflate_m=0.2, seed=seed, iterations=300,
        )  # fmt: skip
        first = r.stats["first_solution_iteration"]
        assert r.stats["iterations"] == max(300, first)


@pytest.mark.parametrize("steering", ["straight", "dubins"])
def test_a_start_on_the_goal_is_a_path_of_one_pose_and_a_turn_around_a_dubins_loop(
    steering: str,
) -> None:
    here = plan(FLOOR, (1.0, 1.0, 0.0), (1.0, 1.0, 0.0), planner="rrtstar", steering=steering)
    assert here.length_m == 0.0
    assert here.poses.tolist() == [[1.0, 1.0, 0.0]]
    if steering == "dubins":  # the same point facing the other way: a loop of radius ≥ r
        back = plan(
            FLOOR, (1.5, 1.5, 0.0), (1.5, 1.5, math.pi), planner="rrt", steering="dubins",
            turning_radius_m=0.5, seed=0, iterations=20000,
        )  # fmt: skip
        assert back.length_m >= math.pi * 0.5  # at least a half turn on the radius


def test_the_default_edge_is_never_shorter_than_a_cell() -> None:
    from core.maps.grid import OccupancyGrid

    coarse = OccupancyGrid.from_array(np.zeros((20, 20), dtype=bool), 1.0)
    r = plan(coarse, (0.5, 0.5), (18.5, 17.5), planner="rrt", seed=0, inflate_m=0.0)
    assert r.stats["max_connection_m"] == 1.0
    assert r.poses[-1, :2].tolist() == [18.5, 17.5]
