"""The swept-cells rule: exact segment and arc checks against cells."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from core.maps.grid import OccupancyGrid
from core.planning.collision import GridChecker, move_offsets, swept_cells


def _single_blocked(nx: int, ny: int, cell: tuple[int, int]) -> GridChecker:
    occ = np.zeros((ny, nx), dtype=bool)
    occ[cell[1], cell[0]] = True
    return GridChecker(OccupancyGrid.from_array(occ, 1.0))


def test_move_counts_are_8_16_32() -> None:
    assert [len(move_offsets(n)) for n in (1, 2, 3)] == [8, 16, 32]


def test_diagonal_sweeps_both_side_cells_and_knight_move_its_squeeze_pair() -> None:
    assert swept_cells(1, 1) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    # (2, 1) passes exactly through the edge shared by (1, 0) and (1, 1): both are swept
    assert swept_cells(2, 1) == [(0, 0), (1, 0), (1, 1), (2, 1)]
    assert swept_cells(1, 0) == [(0, 0), (1, 0)]


def test_swept_cells_agree_with_the_segment_check() -> None:
    """Blocking one cell blocks a move exactly when the table says the move sweeps it."""
    for dx, dy in move_offsets(3):
        sweep = set(swept_cells(dx, dy))
        for cx in range(-1, 5):
            for cy in range(-1, 5):
                checker = _single_blocked(12, 12, (cx + 4, cy + 4))
                free = checker.segment_free(4.5, 4.5, 4.5 + dx, 4.5 + dy)
                assert free == ((cx, cy) not in sweep), (dx, dy, cx, cy)


def test_a_segment_through_a_corner_collides_with_the_diagonal_neighbour() -> None:
    checker = _single_blocked(4, 4, (1, 0))
    assert not checker.segment_free(0.5, 0.5, 1.5, 1.5)
    assert checker.segment_free(0.5, 0.5, 0.5, 3.5)


def test_cells_off_the_grid_are_blocked() -> None:
    checker = GridChecker(OccupancyGrid.from_array(np.zeros((3, 3), dtype=bool), 1.0))
    assert checker.segment_free(0.5, 0.5, 2.5, 2.5)
    assert not checker.segment_free(0.5, 0.5, 3.5, 0.5)
    assert not checker.piece_free(1.5, 0.5, 0.0, -1.0, 1.5)  # a right turn dips below y = 0
    assert checker.piece_free(1.0, 0.5, 0.0, 1.0, math.pi)  # a left half circle stays on


@settings(max_examples=150, deadline=None)
@given(
    x0=st.floats(1.2, 8.8),
    y0=st.floats(1.2, 8.8),
    th=st.floats(-math.pi, math.pi),
    kappa=st.sampled_from([-2.0, -0.7, -0.3, 0.0, 0.4, 1.0, 2.5]),
    length=st.floats(0.05, 6.0),
    cell=st.tuples(st.integers(0, 9), st.integers(0, 9)),
)
@example(x0=4.8, y0=2.0, th=0.0, kappa=0.0, length=5.2, cell=(0, 0))  # ends on the far edge
def test_arc_check_matches_dense_sampling(
    x0: float, y0: float, th: float, kappa: float, length: float, cell: tuple[int, int]
) -> None:
    """Against a 10 × 10 grid with one blocked cell: a curve whose dense samples enter the cell
    is reported blocked, and a curve reported blocked comes within a hair of the cell."""
    occ = np.zeros((10, 10), dtype=bool)
    occ[cell[1], cell[0]] = True
    checker = GridChecker(OccupancyGrid.from_array(occ, 1.0))
    s = np.linspace(0.0, length, 4001)
    if abs(kappa) < 1e-12:
        xs, ys = x0 + s * math.cos(th), y0 + s * math.sin(th)
    else:
        xs = x0 + (np.sin(th + kappa * s) - math.sin(th)) / kappa
        ys = y0 - (np.cos(th + kappa * s) - math.cos(th)) / kappa
    # distance from each sample to the blocked square (0 inside)
    dx = np.maximum.reduce([cell[0] - xs, xs - (cell[0] + 1), np.zeros_like(xs)])
    dy = np.maximum.reduce([cell[1] - ys, ys - (cell[1] + 1), np.zeros_like(ys)])
    gap = float(np.min(np.hypot(dx, dy)))
    # cells are half-open, [i, i + 1): a sample on the far edge (x = 10) lies in no cell
    off_grid = bool(((xs < 0) | (xs >= 10) | (ys < 0) | (ys >= 10)).any())
    free = checker.piece_free(x0, y0, th, kappa, length)
    if gap == 0.0 or off_grid:
        assert not free
    elif not free:
        step = length / 4000
        assert gap <= step or off_grid  # blocked only by a touch between samples
