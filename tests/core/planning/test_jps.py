"""Jump Point Search and its radix heap: optimal against brute force from any cell to any cell,
paths made of legal moves, a queue that grows, a search that resumes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.planning._radix import LAST, USED, grow_radix, new_radix, radix_pop, radix_push
from core.planning.jps import EXHAUSTED, FOUND, RUNNING, jps_search
from tests.core.planning.grids import octile_dijkstra


def _random_problem(
    seed: int, nx: int, ny: int, density: float
) -> tuple[np.ndarray, tuple[int, int], tuple[int, int]]:
    rng = np.random.default_rng(seed)
    occ = rng.random((ny, nx)) < density
    free = np.argwhere(~occ)
    if len(free) < 2:
        occ[0, 0] = occ[ny - 1, nx - 1] = False
        free = np.argwhere(~occ)
    a, b = rng.choice(len(free), 2, replace=len(free) < 2)
    (sy, sx), (gy, gx) = free[a], free[b]
    return occ, (int(sx), int(sy)), (int(gx), int(gy))


def _path_cost(occ: np.ndarray, cells: np.ndarray) -> float:
    """Length of the cell path, asserting each step is one legal move (no corner cutting)."""
    nx = occ.shape[1]
    xs, ys = cells % nx, cells // nx
    assert not occ[ys, xs].any()
    cost = 0.0
    for x0, y0, x1, y1 in zip(xs[:-1], ys[:-1], xs[1:], ys[1:], strict=True):
        dx, dy = int(x1 - x0), int(y1 - y0)
        assert max(abs(dx), abs(dy)) == 1
        if dx and dy:
            assert not occ[y0, x1] and not occ[y1, x0]
        cost += math.sqrt(2.0) if dx and dy else 1.0
    return cost


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    nx=st.integers(1, 40),
    ny=st.integers(1, 40),
    density=st.sampled_from([0.0, 0.1, 0.2, 0.3, 0.45]),
)
def test_jps_is_optimal_between_any_two_cells(seed: int, nx: int, ny: int, density: float) -> None:
    occ, (sx, sy), (gx, gy) = _random_problem(seed, nx, ny, density)
    want = octile_dijkstra(occ, (sx, sy), (gx, gy))
    status, cells, cost, _ = jps_search(occ, sy * nx + sx, gy * nx + gx, math.inf, 1 << 30)
    if math.isinf(want):
        assert status == EXHAUSTED
        return
    assert status == FOUND
    assert cost == pytest.approx(want, abs=1e-9)
    assert cells[0] == sy * nx + sx and cells[-1] == gy * nx + gx
    assert _path_cost(occ, cells) == pytest.approx(cost, abs=1e-9)


@pytest.mark.parametrize("nx", range(1, 12))
def test_east_and_west_scans_on_rows_narrower_than_their_eight_cell_reads(nx: int) -> None:
    """The east and west scans read eight cells at a time: on rows narrower than that each
    read spans the row's border (and, at the grid's ends, the slack around it), and the scan
    must stop at the nearest flagged cell of the eight (west: the highest byte)."""
    for ny in (1, 2, 3):
        occ = np.zeros((ny, nx), dtype=bool)
        for a, b in ((0, ny * nx - 1), (ny * nx - 1, 0), (nx - 1, (ny - 1) * nx)):
            status, cells, cost, _ = jps_search(occ, a, b, math.inf, 1 << 30)
            assert status == FOUND
            assert cost == pytest.approx(octile_dijkstra(occ, (a % nx, a // nx), (b % nx, b // nx)))
            assert cells[0] == a and cells[-1] == b


def test_start_equal_to_goal_is_a_one_cell_path() -> None:
    occ = np.zeros((3, 4), dtype=bool)
    status, cells, cost, expansions = jps_search(occ, 5, 5, math.inf, 100)
    assert (status, list(cells), cost, expansions) == (FOUND, [5], 0.0, 1)


def test_a_tiny_queue_grows_and_a_resumed_search_finds_the_same_path() -> None:
    occ, (sx, sy), (gx, gy) = _random_problem(7, 120, 90, 0.25)
    s, g = sy * 120 + sx, gy * 120 + gx
    status, cells, cost, expansions = jps_search(occ, s, g, math.inf, 1 << 30)
    assert status == FOUND and expansions > 100
    assert cost == pytest.approx(octile_dijkstra(occ, (sx, sy), (gx, gy)), abs=1e-9)
    grown = jps_search(occ, s, g, math.inf, 1 << 30, queue_capacity=1)
    resumed = jps_search(occ, s, g, math.inf, 1)  # back to Python after every expansion
    for other in (grown, resumed):
        assert other[0] == FOUND and other[2] == cost and other[3] == expansions
        assert np.array_equal(other[1], cells)


def test_a_passed_deadline_stops_after_one_chunk() -> None:
    occ = np.zeros((200, 200), dtype=bool)
    occ[1:, 100] = True  # a wall with one gap at the bottom: many expansions
    status, cells, cost, expansions = jps_search(occ, 199 * 200, 199 * 200 + 199, -1.0, 3)
    assert (status, len(cells), cost, expansions) == (RUNNING, 0, math.inf, 3)


@settings(max_examples=60, deadline=None)
@given(ops=st.lists(st.tuples(st.booleans(), st.integers(0, 1 << 40)), min_size=1, max_size=300))
def test_radix_heap_pops_in_key_order(ops: list[tuple[bool, int]]) -> None:
    """Pushes of keys at least the last popped one, interleaved with pops: every pop returns a
    smallest key queued, and values ride along with their payloads."""
    q = new_radix(4)
    queued: dict[int, int] = {}  # payload -> key
    payload = 0

    def pop() -> None:
        p, v = radix_pop(q)
        assert queued.pop(p) <= min(queued.values(), default=1 << 62)
        assert v == p / 2

    for is_push, delta in ops:
        if is_push or not queued:
            if q[4][USED] == q[0].shape[0]:  # full: grow, as the kernel's caller does
                q = grow_radix(q)
            radix_push(q, int(q[4][LAST]) + delta, payload, payload / 2)
            queued[payload] = int(q[4][LAST]) + delta
            payload += 1
        else:
            pop()
    while queued:
        pop()
    assert radix_pop(q) == (-1, 0.0)


def test_radix_heap_order_of_equal_keys() -> None:
    """Equal keys queued while they equal the last key popped come out last-in first-out;
    equal keys moved down together from a higher bucket come out in the order they were queued
    (the order JPS's ties follow; the same before and after each bucket kept its least key)."""
    q = new_radix(8)
    for payload, key in enumerate([5, 5, 9, 9, 9, 7]):
        radix_push(q, key, payload, 0.0)  # the last key is 0: each goes to a higher bucket
    assert [radix_pop(q)[0] for _ in range(6)] == [0, 1, 5, 2, 3, 4]
    radix_push(q, 9, 6, 0.0)  # equal to the last popped: bucket 0
    radix_push(q, 9, 7, 0.0)
    assert [radix_pop(q)[0] for _ in range(2)] == [7, 6]
