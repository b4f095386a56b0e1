"""Pure geometry for the scene: the map picture, polylines as segments, sonar cones, picking.

Nothing here touches viser, so all of it is tested with numbers. World frame: x east, y
north, z up, metres; the map lies in the z = 0 plane.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose
from core.maps.grid import FREE, OCCUPIED, OccupancyGrid

RGB = tuple[int, int, int]

FREE_RGB: RGB = (250, 250, 247)
OCCUPIED_RGB: RGB = (30, 30, 34)
UNKNOWN_RGB: RGB = (160, 160, 165)
#: Free cells within the planner's inflation of an obstacle: the robot's centre may not go here.
INFLATED_RGB: RGB = (247, 205, 160)
#: The longest side of the ground picture, in pixels (cells are repeated, never blurred).
MAX_IMAGE_PX = 1600


def map_image(grid: OccupancyGrid, inflate_m: float) -> NDArray[np.uint8]:
    """The map as an RGB picture for the ground plane, the inflated zone tinted.

    Row 0 of the picture is row 0 of the grid (the lowest y): viser draws an image's row 0
    at its local -y edge and column 0 at its -x edge (measured; see docs), so a grid needs
    no flip, unlike a north-up PNG. Each cell becomes a k×k block of pixels so that the
    texture's linear filtering cannot smear cell borders.
    """
    rgb = np.empty((*grid.shape, 3), dtype=np.uint8)
    rgb[:] = UNKNOWN_RGB
    free = grid.cells == FREE
    rgb[free] = FREE_RGB
    if inflate_m > 0:
        zone = grid.inflate(inflate_m).cells == OCCUPIED
        rgb[zone & free] = INFLATED_RGB
    rgb[grid.cells == OCCUPIED] = OCCUPIED_RGB
    k = max(1, MAX_IMAGE_PX // max(grid.shape))
    return np.repeat(np.repeat(rgb, k, axis=0), k, axis=1)


def map_center(grid: OccupancyGrid) -> tuple[float, float]:
    """The world point under the middle of the map (m)."""
    x0, y0 = grid.origin_xy
    return x0 + grid.width_m / 2, y0 + grid.height_m / 2


def cell_points(grid: OccupancyGrid, mask: NDArray[np.bool_], z_m: float) -> NDArray[np.float32]:
    """World centres (N×3) of the cells where ``mask`` (shaped like the grid) is true."""
    iy, ix = np.nonzero(mask)
    x0, y0 = grid.origin_xy
    r = grid.resolution_m
    out = np.empty((len(ix), 3), dtype=np.float32)
    out[:, 0] = x0 + (ix + 0.5) * r
    out[:, 1] = y0 + (iy + 0.5) * r
    out[:, 2] = z_m
    return out


def segments(xy: NDArray[np.float64], z_m: float) -> NDArray[np.float32]:
    """A polyline through the rows of ``xy`` (N×2 or more columns) as (N-1)×2×3 segments."""
    pts = np.empty((len(xy), 3), dtype=np.float32)
    pts[:, :2] = xy[:, :2]
    pts[:, 2] = z_m
    return np.stack([pts[:-1], pts[1:]], axis=1)


def yaw_wxyz(theta_rad: float) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) of a rotation by ``theta_rad`` about +z."""
    return (math.cos(theta_rad / 2), 0.0, 0.0, math.sin(theta_rad / 2))


def sonar_cones(
    pose: Pose,
    sonar_poses: Sequence[tuple[float, float, float]],
    ranges_m: Sequence[float | None],
    cone_rad: float,
    z_m: float,
    arc_steps: int = 4,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Outlines of the sonar beams that saw an echo, and the echo points, in the world.

    Each beam with a finite range is drawn as its two edges and an arc at the range:
    ``(2 + arc_steps)`` segments, so the result is (beams·(2 + arc_steps))×2×3; the hits are
    the points on each beam's axis at its range (N×3). Ranges that are None, NaN or ≤ 0
    (no echo) are left out. ``ranges_m`` pairs with the first ``len(ranges_m)`` poses.
    """
    segs: list[NDArray[np.float64]] = []
    hits: list[tuple[float, float, float]] = []
    half = cone_rad / 2
    offsets = np.linspace(-half, half, arc_steps + 1)
    for (sx, sy, sa), r in zip(sonar_poses, ranges_m, strict=False):
        if r is None or not math.isfinite(r) or r <= 0:
            continue
        ox, oy = pose.transform_point(sx, sy)
        heading = pose.theta + sa
        ang = heading + offsets
        arc = np.column_stack([ox + r * np.cos(ang), oy + r * np.sin(ang)])
        origin = np.array([ox, oy])
        segs.append(np.stack([origin, arc[0]]))
        segs.append(np.stack([origin, arc[-1]]))
        segs.extend(np.stack([arc[:-1], arc[1:]], axis=1))
        hits.append((ox + r * math.cos(heading), oy + r * math.sin(heading), z_m))
    if not segs:
        return np.zeros((0, 2, 3), np.float32), np.zeros((0, 3), np.float32)
    flat = np.asarray(segs, dtype=np.float64)
    out = np.empty((len(flat), 2, 3), dtype=np.float32)
    out[:, :, :2] = flat
    out[:, :, 2] = z_m
    return out, np.asarray(hits, dtype=np.float32)


def ray_to_ground(
    origin: Sequence[float], direction: Sequence[float], z_m: float = 0.0
) -> tuple[float, float] | None:
    """Where a pick ray meets the plane z = ``z_m``, or None if it points away or along it.

    viser reports a click as a ray in world coordinates and no hit point, so the ground
    point is computed here.
    """
    oz, dz = float(origin[2]), float(direction[2])
    if abs(dz) < 1e-9:
        return None
    s = (z_m - oz) / dz
    if s <= 0:
        return None
    return float(origin[0]) + s * float(direction[0]), float(origin[1]) + s * float(direction[1])


def heading_to(x_m: float, y_m: float, toward: tuple[float, float], keep_rad: float) -> float:
    """The heading from (x, y) toward a second point; ``keep_rad`` if the two nearly meet."""
    dx, dy = toward[0] - x_m, toward[1] - y_m
    if math.hypot(dx, dy) < 0.05:
        return keep_rad
    return math.atan2(dy, dx)


def covariance_ellipse(
    x_m: float, y_m: float, covariance_xy: NDArray[np.float64], sigmas: float, z_m: float
) -> NDArray[np.float32]:
    """The ``sigmas``-σ ellipse of a 2 × 2 position covariance around (x, y) as 48 segments.

    The half-axes are ``sigmas`` times the square roots of the covariance's eigenvalues,
    along its eigenvectors (2.45 σ holds 95 % of a 2-D Gaussian).
    """
    values, vectors = np.linalg.eigh(np.asarray(covariance_xy, dtype=np.float64)[:2, :2])
    radii = sigmas * np.sqrt(np.clip(values, 0.0, None))
    angles = np.linspace(0.0, 2.0 * math.pi, 49)
    unit = np.stack([np.cos(angles) * radii[0], np.sin(angles) * radii[1]])
    xy = (vectors @ unit).T + np.array([x_m, y_m])
    return segments(xy, z_m)


def particle_points(particles: NDArray[np.float64], z_m: float) -> NDArray[np.float32]:
    """Particle positions (N × 3 map poses) as points at height ``z_m``."""
    out = np.empty((len(particles), 3), dtype=np.float32)
    out[:, :2] = particles[:, :2]
    out[:, 2] = z_m
    return out
