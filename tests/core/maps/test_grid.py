"""OccupancyGrid: cell arithmetic, inflation and cost layer against brute force, disc collision."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from core.maps import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


@given(
    res=st.floats(0.01, 2.0),
    ox=st.floats(-100.0, 100.0),
    oy=st.floats(-100.0, 100.0),
    fx=st.floats(0.0, 1.0, exclude_max=True),
    fy=st.floats(0.0, 1.0, exclude_max=True),
)
def test_world_to_cell_to_world_stays_in_the_cell(
    res: float, ox: float, oy: float, fx: float, fy: float
) -> None:
    grid = OccupancyGrid(np.zeros((40, 30), np.uint8), res, (ox, oy))
    x, y = ox + fx * grid.width_m, oy + fy * grid.height_m
    ix, iy = grid.world_to_cell(x, y)
    cx, cy = grid.cell_to_world(ix, iy)
    tol = 1e-9 * (1 + abs(ox) + abs(oy))
    assert abs(cx - x) <= res / 2 + tol and abs(cy - y) <= res / 2 + tol
    assert grid.world_to_cell(cx, cy) == (ix, iy)


def _brute_distance(blocked: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(blocked)
    gy, gx = np.mgrid[0 : blocked.shape[0], 0 : blocked.shape[1]]
    if len(xs) == 0:
        return np.full(blocked.shape, np.inf)
    d = np.hypot(gx[..., None] - xs, gy[..., None] - ys)
    return d.min(axis=-1)


small_grids = arrays(
    np.uint8,
    st.tuples(st.integers(1, 12), st.integers(1, 12)),
    elements=st.sampled_from([FREE, FREE, FREE, OCCUPIED, UNKNOWN]),
)


# no deadline: the first draw may compile the numba distance transform (seconds, in a fresh
# clone when this file runs alone)
@settings(max_examples=60, deadline=None)
@given(cells=small_grids, radius=st.floats(0.0, 6.0), unknown_blocked=st.booleans())
def test_inflate_matches_brute_force(
    cells: np.ndarray, radius: float, unknown_blocked: bool
) -> None:
    grid = OccupancyGrid(cells, 1.0)
    blocked = (cells != FREE) if unknown_blocked else (cells == OCCUPIED)
    expect_occ = (_brute_distance(blocked) <= radius) & (cells == FREE)
    got = grid.inflate(radius, unknown_is_occupied=unknown_blocked).cells
    np.testing.assert_array_equal(got == OCCUPIED, (cells == OCCUPIED) | expect_occ)
    np.testing.assert_array_equal(got == UNKNOWN, cells == UNKNOWN)
    # the same from the distance field made beforehand (compute_plan inflates by two radii)
    field = grid.distance_to_obstacle_m(unknown_blocked)
    again = grid.inflate(radius, unknown_is_occupied=unknown_blocked, distance_m=field).cells
    np.testing.assert_array_equal(again, got)


def test_inflate_takes_the_distance_field_it_is_given() -> None:
    cells = np.zeros((4, 5), np.uint8)
    cells[0, 0] = OCCUPIED
    grid = OccupancyGrid(cells, 1.0)
    near_everywhere = np.zeros((4, 5))  # as if every cell touched an obstacle
    assert (grid.inflate(1.0, distance_m=near_everywhere).cells == OCCUPIED).all()
    assert (grid.inflate(1.0).cells == OCCUPIED).sum() == 3  # the corner and its two neighbours


def test_inflate_refuses_a_distance_field_of_another_shape() -> None:
    grid = OccupancyGrid(np.zeros((4, 5), np.uint8), 1.0)
    with pytest.raises(ValueError, match=r"shape \(5, 4\) differs from \(4, 5\)"):
        grid.inflate(1.0, distance_m=np.zeros((5, 4)))


@settings(max_examples=60, deadline=None)  # the distance transform, as above
@given(cells=small_grids, inscribed=st.floats(0.0, 3.0), decay=st.floats(0.0, 5.0))
def test_cost_layer_matches_brute_force(cells: np.ndarray, inscribed: float, decay: float) -> None:
    res = 0.1
    grid = OccupancyGrid(cells, res)
    d = _brute_distance(cells != FREE) * res
    with np.errstate(invalid="ignore"):
        expect = np.where(d <= inscribed * res, 1.0, np.exp(-decay * (d - inscribed * res)))
    expect[np.isinf(d)] = 0.0  # a grid without obstacles costs nothing
    got = grid.cost_layer(inscribed * res, decay)
    np.testing.assert_allclose(got, expect, atol=1e-12)
    assert got.min() >= 0.0 and got.max() <= 1.0
    assert np.all(got[cells != FREE] == 1.0)


def test_cost_layer_decays_from_a_wall_and_is_cut_off() -> None:
    occ = np.zeros((1, 21), bool)
    occ[0, 0] = True
    cost = OccupancyGrid.from_array(occ, 0.1).cost_layer(0.2, 3.0, cutoff_m=1.0)
    assert cost[0, 2] == 1.0  # 0.2 m away: inscribed
    assert math.isclose(cost[0, 7], math.exp(-3.0 * 0.5))  # 0.7 m away
    assert cost[0, 11] == 0.0  # 1.1 m: beyond the cut-off


@settings(max_examples=80)
@given(
    seed=st.integers(0, 10_000),
    x=st.floats(0.3, 1.7),
    y=st.floats(0.3, 1.7),
    r=st.floats(0.0, 0.3),
)
def test_collides_circle_agrees_with_dense_sampling_of_the_disc(
    seed: int, x: float, y: float, r: float
) -> None:
    rng = np.random.default_rng(seed)
    res = 0.1
    occ = rng.random((20, 20)) < 0.08
    grid = OccupancyGrid.from_array(occ, res)

    def sampled_hit(radius: float) -> bool:
        rr, aa = np.meshgrid(np.linspace(0, radius, 60), np.linspace(0, 2 * np.pi, 720))
        px, py = x + rr * np.cos(aa), y + rr * np.sin(aa)
        ix, iy = np.floor(px / res).astype(int), np.floor(py / res).astype(int)
        off = (ix < 0) | (iy < 0) | (ix >= occ.shape[1]) | (iy >= occ.shape[0])
        if off.any():
            return True  # off the grid counts as a collision, as in collides_circle
        return bool(occ[iy, ix].any())

    if grid.collides_circle(x, y, r):
        assert sampled_hit(r + 0.01 * res)
    else:
        assert not sampled_hit(max(r - 0.01 * res, 0.0))


def test_collides_circle_exact_cases() -> None:
    occ = np.zeros((10, 10), bool)
    occ[5, 5] = True  # spans [0.5, 0.6] × [0.5, 0.6]
    grid = OccupancyGrid.from_array(occ, 0.1)
    assert not grid.collides_circle(0.3, 0.55, 0.19)  # 0.2 m from the cell's left edge
    assert grid.collides_circle(0.3, 0.55, 0.21)
    assert not grid.collides_circle(0.4, 0.4, 0.14)  # corner at √2·0.1 ≈ 0.1414 m
    assert grid.collides_circle(0.4, 0.4, 0.15)
    assert grid.collides_circle(0.55, 0.55, 0.0)  # centre inside the cell
    assert grid.collides_circle(0.05, 0.5, 0.1)  # pokes off the grid
    with pytest.raises(ValueError):
        grid.collides_circle(0.5, 0.5, -1.0)


def test_unknown_cells_block_unless_told_otherwise() -> None:
    cells = np.zeros((5, 5), np.uint8)
    cells[2, 2] = UNKNOWN
    grid = OccupancyGrid(cells, 1.0)
    assert grid.collides_circle(2.5, 2.5, 0.1)
    assert not grid.collides_circle(2.5, 2.5, 0.1, unknown_is_occupied=False)
    assert grid.raycast(0.5, 2.5, 0.0, 10.0) == pytest.approx(1.5)
    assert grid.raycast(0.5, 2.5, 0.0, 10.0, unknown_is_occupied=False) == 10.0


def test_with_cells_keeps_stations_and_checks_shape() -> None:
    grid = OccupancyGrid.from_array(
        np.zeros((3, 4), bool), 0.5, (1.0, 2.0), {"a": (1.0, 2.0, 0.0)}, "m", {"a": "dock"}
    )
    other = grid.with_cells(np.ones((3, 4), np.uint8))
    assert other.stations == grid.stations and other.station_kinds == {"a": "dock"}
    assert other.origin_xy == (1.0, 2.0) and other.name == "m"
    with pytest.raises(ValueError, match="shape"):
        grid.with_cells(np.ones((4, 3), np.uint8))
