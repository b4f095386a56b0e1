"""The P3-DX sonar ring: cone beams ray-cast against the true world, with a sonar's flaws.

Each transducer's beam is a cone, cast as a fan of rays; it reports the nearest surface that
returns an echo. A surface seen at grazing incidence reflects the pulse away (specular
reflection) and gives no echo on that ray; readings carry range noise and occasional
dropouts. Objects lower than the transducers (25 cm, the thesis' figure) are invisible: the
caller passes a grid of what the sonars can see (see ``core.maps.world``).

Sources: ranges up to 5 m (ARIA ``ArSonarDevice`` max range for current readings); a 30° cone
(Stage's ``p3dxsonar`` definition, ``view [0.1 5.0 30]``). The grazing limit, noise and dropout
rate are assumptions, configurable in :class:`SonarOptions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import ndimage

from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.maps.raycast import _walk
from core.robot import P3DX

#: Height of the P3-DX's sonar rings above the floor: lower objects are not seen (thesis §2).
SONAR_MIN_VISIBLE_HEIGHT_M = 0.25


@dataclass(frozen=True)
class SonarOptions:
    """How the simulated sonar ring measures.

    Args:
        poses: (x_m, y_m, heading_rad) of each transducer in the robot frame.
        max_range_m: longest range reported; no echo reads ``inf``.
        cone_rad: full opening angle of each beam.
        rays_per_cone: rays cast across each cone (odd, so one lies on the axis).
        grazing_limit_rad: incidence (from the surface normal) beyond which a ray gets no echo.
        noise_std_m: range noise, fixed part.
        noise_frac: range noise, proportional part.
        dropout_prob: chance that a transducer misses a whole reading.
    """

    poses: tuple[tuple[float, float, float], ...] = P3DX.front_sonar_poses
    max_range_m: float = 5.0
    cone_rad: float = math.radians(30.0)
    rays_per_cone: int = 7
    grazing_limit_rad: float = math.radians(70.0)
    noise_std_m: float = 0.005
    noise_frac: float = 0.01
    dropout_prob: float = 0.01

    def __post_init__(self) -> None:
        if self.rays_per_cone < 1 or self.rays_per_cone % 2 == 0:
            raise ValueError(f"rays_per_cone must be odd and ≥ 1; got {self.rays_per_cone}")
        if not 0.0 <= self.dropout_prob < 1.0:
            raise ValueError(f"dropout_prob must be in [0, 1); got {self.dropout_prob}")


class SonarRing:
    """A ring of sonars on a robot; :meth:`measure` gives one reading per transducer.

    Args:
        options: geometry and flaws of the ring.
        seed: seed of the noise and dropouts.
    """

    def __init__(self, options: SonarOptions | None = None, seed: int = 0) -> None:
        self.options = options or SonarOptions()
        o = self.options
        half = 0.5 * o.cone_rad
        self._offsets = (
            np.linspace(-half, half, o.rays_per_cone) if o.rays_per_cone > 1 else np.zeros(1)
        )
        self._poses = np.array(o.poses, dtype=np.float64).reshape(-1, 3)
        self._rng = np.random.default_rng(seed)
        self._normal_cache: (
            tuple[NDArray[np.uint8], NDArray[np.float64], NDArray[np.float64]] | None
        ) = None
        self._last_cells: NDArray[np.uint8] | None = None

    @property
    def count(self) -> int:
        """Number of transducers."""
        return len(self._poses)

    def sensor_origins(self, pose: Pose) -> NDArray[np.float64]:
        """(N, 3) world x, y and beam heading of each transducer with the robot at ``pose``."""
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        p = self._poses
        out = np.empty_like(p)
        out[:, 0] = pose.x + c * p[:, 0] - s * p[:, 1]
        out[:, 1] = pose.y + s * p[:, 0] + c * p[:, 1]
        out[:, 2] = pose.theta + p[:, 2]
        return out

    def exact_ranges(self, visible: OccupancyGrid, pose: Pose) -> NDArray[np.float64]:
        """Noise-free cone ranges (m; ``inf`` for no echo), grazing rays discarded."""
        o = self.options
        origins = self.sensor_origins(pose)
        angles = origins[:, 2:3] + self._offsets[None, :]
        field = self._static_normals(visible) if o.grazing_limit_rad < math.pi / 2 else None
        if field is not None:  # the common case, one compiled pass
            g = visible
            frame = np.array([*g.origin_xy, g.resolution_m, o.max_range_m,
                              math.cos(o.grazing_limit_rad)])  # fmt: skip
            out = np.empty(len(origins))
            _cone_ranges(g.cells, origins, angles, frame, field[0], field[1], out)
            return out
        hits = visible.raycast_many(origins[:, 0:1], origins[:, 1:2], angles, o.max_range_m)
        echo = hits < o.max_range_m
        if o.grazing_limit_rad < math.pi / 2:
            echo &= ~self._grazing(visible, origins, angles, hits)
        ranges = np.where(echo, hits, np.inf).min(axis=1)
        return np.asarray(ranges, dtype=np.float64)

    def _normals(self, visible: OccupancyGrid) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per cell, the unit surface normal (pointing out of obstacles), cached per grid."""
        cells = visible.cells
        if self._normal_cache is None or self._normal_cache[0] is not cells:
            blocked = ndimage.gaussian_filter(visible.occupied().astype(np.float64), 1.0)
            gy = -ndimage.sobel(blocked, axis=0)
            gx = -ndimage.sobel(blocked, axis=1)
            norm = np.maximum(np.hypot(gx, gy), 1e-12)
            self._normal_cache = (cells, gx / norm, gy / norm)  # holds the array: no id reuse
        return self._normal_cache[1], self._normal_cache[2]

    def _normals_at(
        self, visible: OccupancyGrid, iy: NDArray[np.intp], ix: NDArray[np.intp]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The same normals as :meth:`_normals`, computed only at the given cells.

        A world with moving obstacles is a new grid every cycle; filtering all of it to read
        a few dozen cells would dominate the simulation, so the smoothed gradient (Gaussian,
        σ = 1 cell, then Sobel: an 11 × 11 kernel) is applied to patches around those cells.
        """
        kx, ky = _gradient_kernels()
        r = kx.shape[0] // 2
        occ = np.pad(visible.occupied().astype(np.float64), r, mode="symmetric")
        offs = np.arange(-r, r + 1)
        patches = occ[(iy + r)[..., None, None] + offs[:, None], (ix + r)[..., None, None] + offs]
        gx = -(patches * kx).sum(axis=(-2, -1))
        gy = -(patches * ky).sum(axis=(-2, -1))
        norm = np.maximum(np.hypot(gx, gy), 1e-12)
        return gx / norm, gy / norm

    def _static_normals(
        self, visible: OccupancyGrid
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The normal field when ``visible`` is a grid seen before (a static world: filter it
        once); ``None`` for a new grid (see :meth:`_grazing`), which it remembers."""
        cells = visible.cells
        cached = self._normal_cache is not None and self._normal_cache[0] is cells
        if cached or self._last_cells is cells:
            return self._normals(visible)
        return None

    def _grazing(
        self,
        visible: OccupancyGrid,
        origins: NDArray[np.float64],
        angles: NDArray[np.float64],
        hits: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        """Rays that meet their surface farther than the grazing limit from its normal."""
        cos_a, sin_a = np.cos(angles), np.sin(angles)
        # the normal is read in the free cell just before the hit: inside a thin wall the
        # smoothed occupancy is symmetric and its gradient vanishes
        depth = -0.5 * visible.resolution_m
        px = origins[:, 0:1] + (hits + depth) * cos_a - visible.origin_xy[0]
        py = origins[:, 1:2] + (hits + depth) * sin_a - visible.origin_xy[1]
        ny, nx = visible.shape
        ix = np.clip((px / visible.resolution_m).astype(int), 0, nx - 1)
        iy = np.clip((py / visible.resolution_m).astype(int), 0, ny - 1)
        field = self._static_normals(visible)
        if field is not None:  # a grid seen again: a static world, filter once
            nxv, nyv = field[0][iy, ix], field[1][iy, ix]
        else:  # a new grid (moving obstacles redrawn): only the cells needed
            self._last_cells = visible.cells
            nxv, nyv = self._normals_at(visible, iy, ix)
        facing = -(nxv * cos_a + nyv * sin_a)  # cos of incidence
        return np.asarray(facing < math.cos(self.options.grazing_limit_rad))

    def measure(self, visible: OccupancyGrid, pose: Pose) -> tuple[float, ...]:
        """One reading per transducer (m; ``inf`` for no echo), with noise and dropouts."""
        o = self.options
        ranges = self.exact_ranges(visible, pose)
        finite = np.isfinite(ranges)
        sigma = o.noise_std_m + o.noise_frac * np.where(finite, ranges, 0.0)
        noise = self._rng.normal(0.0, 1.0, ranges.shape) * sigma
        # np.clip's dispatch costs more than these two ufuncs on 16 values (same numbers)
        clipped = np.minimum(np.maximum(ranges + noise, 0.0), o.max_range_m)
        noisy = np.where(finite, clipped, np.inf)
        if o.dropout_prob:
            noisy = np.where(self._rng.random(ranges.shape) < o.dropout_prob, np.inf, noisy)
        return tuple(noisy.tolist())


@lru_cache(maxsize=1)
def _gradient_kernels() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The x and y kernels of ``sobel(gaussian_filter(·, 1.0))``, as correlation weights."""
    size = 11
    delta = np.zeros((size, size))
    delta[size // 2, size // 2] = 1.0
    smooth = ndimage.gaussian_filter(delta, 1.0, mode="constant")
    # response at the centre to a unit cell at offset (dy, dx) is the filter flipped
    kx = ndimage.sobel(smooth, axis=1, mode="constant")[::-1, ::-1]
    ky = ndimage.sobel(smooth, axis=0, mode="constant")[::-1, ::-1]
    return np.ascontiguousarray(kx), np.ascontiguousarray(ky)


@njit(cache=True)
def _cone_ranges(
    cells: NDArray[np.uint8],
    origins: NDArray[np.float64],
    angles: NDArray[np.float64],
    frame: NDArray[np.float64],
    normal_x: NDArray[np.float64],
    normal_y: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """:meth:`SonarRing.exact_ranges` with a known normal field, all rays in one pass: per
    transducer (``origins`` rows, ``angles`` (n, rays)) the nearest echo not at grazing
    incidence, ``inf`` if none. ``frame``: grid origin x, y, resolution, max range, cosine of
    the grazing limit. The arithmetic is that of ``raycast_many`` and ``_grazing``, step by
    step, so both ways give the same ranges."""
    x0, y0, res, max_range, cos_limit = frame[0], frame[1], frame[2], frame[3], frame[4]
    ny, nx = cells.shape
    depth = -0.5 * res
    for k in range(angles.shape[0]):
        ox, oy = origins[k, 0], origins[k, 1]
        best = math.inf
        for j in range(angles.shape[1]):
            c, s = math.cos(angles[k, j]), math.sin(angles[k, j])
            t = _walk(cells, True, (ox - x0) / res, (oy - y0) / res, c, s, max_range / res,
                      False, False)  # fmt: skip
            hit = min(t * res, max_range)
            if not hit < max_range:
                continue
            # the normal is read in the free cell just before the hit (see _grazing)
            ix = min(max(int((ox + (hit + depth) * c - x0) / res), 0), nx - 1)
            iy = min(max(int((oy + (hit + depth) * s - y0) / res), 0), ny - 1)
            if -(normal_x[iy, ix] * c + normal_y[iy, ix] * s) < cos_limit:
                continue  # grazing: the pulse glances off
            best = min(best, hit)
        out[k] = best
