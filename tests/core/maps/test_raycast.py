"""Ray casting (Amanatides–Woo) against a brute-force fine-step march; segment rasterising."""

import math

import numpy as np
import pytest

from core.maps import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from core.maps.raster import mark_lines

STEP = 1e-3  # brute-force march step, in cells


def _march(occ: np.ndarray, px: float, py: float, a: float, t_max: float, outside: bool) -> float:
    """First sample (cell units) along the ray that lies in a blocked cell (or off the grid)."""
    t = np.arange(0.0, t_max + STEP, STEP)
    ix = np.floor(px + t * math.cos(a)).astype(int)
    iy = np.floor(py + t * math.sin(a)).astype(int)
    ny, nx = occ.shape
    off = (ix < 0) | (ix >= nx) | (iy < 0) | (iy >= ny)
    hit = np.zeros(t.shape, bool)
    on = ~off
    hit[on] = occ[iy[on], ix[on]]
    if outside:
        hit |= off
    k = np.flatnonzero(hit)
    return float(t[k[0]]) if len(k) else t_max


@pytest.mark.parametrize("outside_blocked", [False, True])
def test_raycast_matches_a_fine_march(outside_blocked: bool) -> None:
    rng = np.random.default_rng(7)
    res = 0.05
    checked = 0
    for _ in range(12):
        occ = rng.random((24, 30)) < 0.06
        grid = OccupancyGrid.from_array(occ, res, (-0.4, 0.3))
        for _ in range(25):
            px, py = rng.uniform(0, 30), rng.uniform(0, 24)
            a = rng.uniform(-math.pi, math.pi)
            t_max = rng.uniform(0.5, 40.0)
            want = _march(occ, px, py, a, t_max, outside_blocked)
            got = grid.raycast(
                -0.4 + px * res, 0.3 + py * res, a, t_max * res, outside_blocked=outside_blocked
            )
            # The exact entry lies at or before the first sample inside, by at most one step.
            assert want * res - STEP * res - 1e-12 <= got <= want * res + 1e-12
            checked += 1
    assert checked == 300


def test_raycast_known_distances() -> None:
    occ = np.zeros((10, 10), bool)
    occ[:, 8] = True  # a wall at x ∈ [0.8, 0.9]
    grid = OccupancyGrid.from_array(occ, 0.1)
    assert grid.raycast(0.15, 0.5, 0.0, 5.0) == pytest.approx(0.65)
    assert grid.raycast(0.15, 0.5, math.pi / 6, 5.0) == pytest.approx(0.65 / math.cos(math.pi / 6))
    assert grid.raycast(0.15, 0.5, math.pi / 3, 5.0) == 5.0  # leaves through the top first
    assert grid.raycast(0.15, 0.5, math.pi, 5.0) == 5.0  # leaves the grid: no echo
    assert grid.raycast(0.15, 0.5, math.pi, 5.0, outside_blocked=True) == pytest.approx(0.15)
    assert grid.raycast(0.15, 0.5, 0.0, 0.3) == 0.3  # range ends first
    assert grid.raycast(0.85, 0.5, 1.0, 5.0) == 0.0  # starts inside the wall


def test_ray_from_outside_the_grid_enters_it() -> None:
    occ = np.zeros((10, 10), bool)
    occ[5, 5] = True
    grid = OccupancyGrid.from_array(occ, 0.1)
    assert grid.raycast(-1.0, 0.55, 0.0, 5.0) == pytest.approx(1.5)
    assert grid.raycast(-1.0, 0.55, 0.0, 5.0, outside_blocked=True) == 0.0


def test_raycast_many_broadcasts_and_equals_single_rays() -> None:
    rng = np.random.default_rng(3)
    grid = OccupancyGrid.from_array(rng.random((40, 40)) < 0.1, 0.05)
    angles = np.linspace(-math.pi, math.pi, 16, endpoint=False)
    many = grid.raycast_many(1.0, 1.0, angles, 3.0)
    assert many.shape == (16,)
    single = [grid.raycast(1.0, 1.0, a, 3.0) for a in angles]
    np.testing.assert_array_equal(many, single)
    poses = grid.raycast_many(np.array([[0.5], [1.5]]), np.array([[0.5], [1.5]]), angles, 3.0)
    assert poses.shape == (2, 16)
    np.testing.assert_array_equal(poses[1], grid.raycast_many(1.5, 1.5, angles, 3.0))


@pytest.mark.parametrize("outside_blocked", [False, True])
def test_fans_of_rays_from_several_points_equal_the_rays_cast_one_by_one(
    outside_blocked: bool,
) -> None:
    rng = np.random.default_rng(5)
    cells = np.where(rng.random((40, 50)) < 0.02, OCCUPIED, FREE).astype(np.uint8)
    cells[rng.random((40, 50)) < 0.02] = UNKNOWN
    grid = OccupancyGrid(cells, 0.05, (-0.3, 0.2))
    xs = rng.uniform(-0.5, 2.8, (6, 1))  # some origins off the grid
    ys = rng.uniform(0.0, 2.4, (6, 1))
    angles = rng.uniform(-math.pi, math.pi, (6, 7))
    for unknown in (False, True):
        fans = grid.raycast_many(xs, ys, angles, 1.0, unknown, outside_blocked)
        single = [
            [grid.raycast(xs[i, 0], ys[i, 0], a, 1.0, unknown, outside_blocked) for a in row]
            for i, row in enumerate(angles)
        ]
        assert fans.shape == (6, 7)
        np.testing.assert_array_equal(fans, single)
        assert 0 < np.count_nonzero(fans < 1.0) < fans.size  # hits and misses both tried


def test_segments_mark_a_4_connected_supercover() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        cells = np.zeros((30, 30), np.uint8)
        x0, y0, x1, y1 = rng.uniform(0.0, 1.5, 4)
        mark_lines(cells, (0.0, 0.0), 0.05, [[x0, y0, x1, y1]])
        # Every point of the segment lies in a marked cell ...
        t = np.linspace(0, 1, 4000)
        ix = np.floor((x0 + t * (x1 - x0)) / 0.05).astype(int)
        iy = np.floor((y0 + t * (y1 - y0)) / 0.05).astype(int)
        assert np.all(cells[iy, ix] == OCCUPIED)
        # ... and no cell is marked that the segment does not come near (≤ 1e-9 cells).
        for jy, jx in zip(*np.nonzero(cells), strict=True):
            assert ((ix == jx) & (iy == jy)).any() or _touches(x0, y0, x1, y1, jx, jy)


def _touches(x0: float, y0: float, x1: float, y1: float, jx: int, jy: int) -> bool:
    t = np.linspace(0, 1, 200_000)
    px, py = (x0 + t * (x1 - x0)) / 0.05, (y0 + t * (y1 - y0)) / 0.05
    dx = np.maximum(np.maximum(jx - px, px - jx - 1), 0)
    dy = np.maximum(np.maximum(jy - py, py - jy - 1), 0)
    return bool((np.hypot(dx, dy) < 1e-4).any())
