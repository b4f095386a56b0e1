"""The scene's pure geometry: map picture orientation and tint, picking, sonar cones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.geometry import Pose
from core.maps.grid import UNKNOWN, OccupancyGrid
from web.draw import (
    FREE_RGB,
    INFLATED_RGB,
    OCCUPIED_RGB,
    UNKNOWN_RGB,
    cell_points,
    heading_to,
    map_image,
    ray_to_ground,
    segments,
    sonar_cones,
    yaw_wxyz,
)


def small_grid() -> OccupancyGrid:
    occupied = np.zeros((10, 20), dtype=bool)
    occupied[0, 0] = True  # the cell at the lowest x and the lowest y
    return OccupancyGrid.from_array(occupied, 0.1, origin_xy=(1.0, 2.0))


def test_map_image_keeps_row_zero_at_the_lowest_y() -> None:
    grid = small_grid()
    img = map_image(grid, inflate_m=0.0)
    k = img.shape[0] // grid.shape[0]
    assert img.shape == (grid.shape[0] * k, grid.shape[1] * k, 3) and k > 1
    # viser draws image row 0 at -y: the occupied cell (row 0) must stay in row 0, not flip
    assert tuple(img[0, 0]) == OCCUPIED_RGB and tuple(img[k - 1, k - 1]) == OCCUPIED_RGB
    assert tuple(img[-1, 0]) == FREE_RGB and tuple(img[k, 0]) == FREE_RGB


def test_map_image_tints_the_inflated_zone_only_in_free_cells() -> None:
    grid = small_grid()
    cells = grid.cells.copy()
    cells[9, 19] = UNKNOWN
    grid = grid.with_cells(cells)
    img = map_image(grid, inflate_m=0.25)
    k = img.shape[0] // grid.shape[0]

    def at(row: int, col: int) -> tuple[int, ...]:
        return tuple(int(v) for v in img[row * k, col * k])

    assert at(0, 0) == OCCUPIED_RGB
    assert at(0, 2) == INFLATED_RGB  # 0.2 m from the obstacle's centre
    assert at(0, 4) == FREE_RGB  # 0.4 m: outside the 0.25 m zone
    assert at(9, 19) == UNKNOWN_RGB
    assert at(9, 18) == INFLATED_RGB  # unknown counts as blocked for the planner


def test_cell_points_are_cell_centres() -> None:
    grid = small_grid()
    mask = np.zeros(grid.shape, dtype=bool)
    mask[3, 7] = True
    pts = cell_points(grid, mask, 0.05)
    assert np.allclose(pts, [[1.0 + 0.75, 2.0 + 0.35, 0.05]])


def test_segments_join_consecutive_points() -> None:
    xy = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 2.0, 1.0]])
    segs = segments(xy, 0.5)
    assert segs.shape == (2, 2, 3)
    assert np.allclose(segs[1], [[1, 0, 0.5], [1, 2, 0.5]])


@given(st.floats(-math.pi, math.pi))
def test_yaw_quaternion_turns_x_to_the_heading(theta: float) -> None:
    w, x, y, z = yaw_wxyz(theta)
    assert x == 0 and y == 0 and math.isclose(w * w + z * z, 1.0)
    # rotation of (1, 0, 0) by a z-axis quaternion: (1 - 2z², 2wz)
    assert math.isclose(1 - 2 * z * z, math.cos(theta), abs_tol=1e-9)
    assert math.isclose(2 * w * z, math.sin(theta), abs_tol=1e-9)


def test_ray_meets_the_ground() -> None:
    assert ray_to_ground((1.0, 2.0, 10.0), (0.1, -0.2, -1.0)) == pytest.approx((2.0, 0.0))
    assert ray_to_ground((1.0, 2.0, 10.0), (0.0, 0.0, 1.0)) is None  # looking up
    assert ray_to_ground((1.0, 2.0, 10.0), (1.0, 0.0, 0.0)) is None  # parallel
    assert ray_to_ground((0.0, 0.0, -1.0), (0.0, 0.0, -1.0)) is None  # below, looking down


def test_heading_to_a_second_point() -> None:
    assert math.isclose(heading_to(1.0, 1.0, (1.0, 3.0), 0.0), math.pi / 2)
    assert heading_to(1.0, 1.0, (1.01, 1.0), 0.7) == 0.7  # too close: keep the heading


def test_sonar_cones_sit_on_the_robot_and_reach_the_echo() -> None:
    robot = Pose(1.0, 1.0, math.pi / 2)
    sonars = ((0.1, 0.0, 0.0), (0.0, 0.1, math.pi / 2), (-0.1, 0.0, math.pi))
    cones, hits = sonar_cones(robot, sonars, [2.0, None, float("nan")], math.radians(30), 0.2)
    assert cones.shape == (6, 2, 3)  # one beam with an echo: 2 edges + 4 arc pieces
    assert np.allclose(hits, [[1.0, 3.1, 0.2]], atol=1e-6)  # 0.1 m ahead + 2 m, facing +y
    assert np.allclose(cones[0, 0], [1.0, 1.1, 0.2], atol=1e-6)  # the edge starts at the sonar
    edge = cones[0, 1, :2] - cones[0, 0, :2]
    assert math.isclose(np.hypot(*edge), 2.0, rel_tol=1e-5)
    assert math.isclose(
        abs(math.atan2(edge[1], edge[0]) - math.pi / 2), math.radians(15), rel_tol=1e-4
    )
    none, no_hits = sonar_cones(robot, sonars, [], math.radians(30), 0.2)
    assert none.shape == (0, 2, 3) and no_hits.shape == (0, 3)


def test_covariance_ellipse_half_axes_follow_the_eigenvectors() -> None:
    from web.draw import covariance_ellipse

    # σ = 0.2 m along a line at 30°, 0.05 m across it
    a = math.radians(30.0)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    cov = rot @ np.diag([0.2**2, 0.05**2]) @ rot.T
    segs = covariance_ellipse(1.0, 2.0, cov, 2.0, 0.04)
    pts = segs[:, 0, :2].astype(np.float64) - np.array([1.0, 2.0])
    radii = np.hypot(pts[:, 0], pts[:, 1])
    assert segs.shape == (48, 2, 3)
    assert radii.max() == pytest.approx(0.4, rel=1e-3)  # 2 σ along the long axis
    assert radii.min() == pytest.approx(0.1, rel=5e-3)
    far = pts[int(np.argmax(radii))]
    assert abs(math.sin(math.atan2(far[1], far[0]) - a)) < 1e-3  # the long axis lies at 30°
    assert np.allclose(segs[:, :, 2], 0.04)
