"""The swept-cells rule: exact segment and arc checks against cells; samples of an arc whose
chords are as free as the arc."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.planning.collision import GridChecker, move_offsets, swept_cells
from core.planning.curves import sample_segments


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
@example(x0=2.0, y0=2.0, th=3.1415926535897927, kappa=0.0, length=2.0, cell=(0, 0))  # near edge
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
    # a sample on the grid's edge (x = 0 or x = 10) touches the closed square of the cell off
    # the grid beside it, which counts as blocked
    off_grid = bool(((xs <= 0) | (xs >= 10) | (ys <= 0) | (ys >= 10)).any())
    free = checker.piece_free(x0, y0, th, kappa, length)
    if gap == 0.0 or off_grid:
        assert not free
    elif not free:
        step = length / 4000
        assert gap <= step or off_grid  # blocked only by a touch between samples


def test_chords_that_graze_a_corner_their_arc_passes_are_halved_until_free() -> None:
    # an arc of radius 10 passes 0.01 cells outside the far corner (20, 20) of blocked cell
    # (19, 19), which lies on its inner side; one chord over 0.2 rad cuts in by its sagitta
    # 10 (1 - cos 0.1) = 0.05 cells and so enters the cell the arc never touches
    checker = _single_blocked(30, 30, (19, 19))
    radius, sweep_rad, gap = 10.0, 0.2, 0.01
    centre = np.array([20.0, 20.0]) - (radius - gap) / math.sqrt(2.0) * np.ones(2)
    a0 = math.pi / 4 - sweep_rad / 2
    x0, y0 = centre + radius * np.array([math.cos(a0), math.sin(a0)])
    start = Pose(float(x0), float(y0), a0 + math.pi / 2)
    arc = [(1.0 / radius, radius * sweep_rad)]
    assert checker.piece_free(start.x, start.y, start.theta, *arc[0])
    plain = sample_segments(start, arc, radius * sweep_rad)
    assert len(plain) == 2 and not checker.polyline_free(plain)
    refined = sample_segments(start, arc, radius * sweep_rad, checker.chords_free)
    assert checker.polyline_free(refined)
    # still samples of the same arc, in order, ending where it ends
    assert np.hypot(*(refined[:, :2] - centre).T) == pytest.approx(radius, abs=1e-9)
    assert np.all(np.diff(np.arctan2(*(refined[:, 1::-1] - centre[::-1]).T)) > 0)
    assert refined[-1] == pytest.approx(plain[-1], abs=1e-12)
    # a chord of length l cuts in by l^2 / 8r: halving stops once that is under the 0.01 gap
    assert 3 <= len(refined) <= 9


def test_reversing_chords_are_halved_along_the_drive() -> None:
    checker = _single_blocked(30, 30, (19, 19))
    radius, sweep_rad, gap = 10.0, 0.2, 0.01
    centre = np.array([20.0, 20.0]) - (radius - gap) / math.sqrt(2.0) * np.ones(2)
    a1 = math.pi / 4 + sweep_rad / 2  # the same arc driven backwards from its far end
    x1, y1 = centre + radius * np.array([math.cos(a1), math.sin(a1)])
    start = Pose(float(x1), float(y1), a1 + math.pi / 2)
    refined = sample_segments(
        start, [(1.0 / radius, -radius * sweep_rad)], 2.0, checker.chords_free
    )
    assert checker.polyline_free(refined) and len(refined) >= 3
    assert np.all(np.diff(np.arctan2(*(refined[:, 1::-1] - centre[::-1]).T)) < 0)
