"""Operations on a weighted particle cloud of map poses (N × 3: x m, y m, θ rad).

Low-variance (systematic) resampling, the effective sample size, the weighted mean with a
circular mean of the heading, the weighted covariance, and the two ways of making particles
from nothing: a Gaussian around a pose and a uniform draw over the map's free cells.
Source of the resampler: Thrun, Burgard and Fox, *Probabilistic Robotics* (2005), Table 4.4.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose, wrap_angles
from core.localization.base import Covariance
from core.maps.grid import FREE, OccupancyGrid


def normalized(log_weights: NDArray[np.float64]) -> NDArray[np.float64]:
    """Weights that sum to 1 from log weights (shifted by their maximum so nothing underflows)."""
    w = np.exp(log_weights - np.max(log_weights))
    return np.asarray(w / w.sum(), dtype=np.float64)


def log_sum_exp(log_values: NDArray[np.float64]) -> float:
    """log Σ exp(v), computed without overflow (``-inf`` when every value is): the log of a
    cloud's predictive likelihood from log(prior weight) + log p."""
    top = float(np.max(log_values))
    if not math.isfinite(top):
        return top
    return top + math.log(float(np.sum(np.exp(log_values - top))))


def effective_sample_size(weights: NDArray[np.float64]) -> float:
    """1 / Σ wᵢ² of normalized weights: N when all are equal, 1 when one holds all."""
    return float(1.0 / np.sum(weights * weights))


def low_variance_indices(
    weights: NDArray[np.float64], rng: np.random.Generator
) -> NDArray[np.intp]:
    """Indices of the particles kept by one systematic pass over the cumulative weights.

    One draw r in [0, 1/N) and the N pointers r + m/N: O(N), less variance than N independent
    draws, and with equal weights every particle is kept once.
    """
    n = weights.shape[0]
    pointers = (rng.random() + np.arange(n)) / n
    cumulative = np.cumsum(weights)
    cumulative[-1] = 1.0  # rounding must not leave the last pointer past the end
    return np.asarray(np.searchsorted(cumulative, pointers, side="right"), dtype=np.intp)


def weighted_mean(particles: NDArray[np.float64], weights: NDArray[np.float64]) -> Pose:
    """The weighted mean pose; the heading is the circular mean (atan2 of the mean sine, cosine)."""
    x = float(np.dot(weights, particles[:, 0]))
    y = float(np.dot(weights, particles[:, 1]))
    s = float(np.dot(weights, np.sin(particles[:, 2])))
    c = float(np.dot(weights, np.cos(particles[:, 2])))
    return Pose(x, y, math.atan2(s, c))


def weighted_covariance(
    particles: NDArray[np.float64], weights: NDArray[np.float64], mean: Pose
) -> Covariance:
    """The weighted covariance of (x, y, θ) about ``mean``, headings differenced on the circle."""
    d = np.empty_like(particles)
    d[:, 0] = particles[:, 0] - mean.x
    d[:, 1] = particles[:, 1] - mean.y
    d[:, 2] = wrap_angles(particles[:, 2] - mean.theta)
    c = (d * weights[:, None]).T @ d
    rows = [tuple(float(v) for v in row) for row in c]
    return (
        (rows[0][0], rows[0][1], rows[0][2]),
        (rows[1][0], rows[1][1], rows[1][2]),
        (rows[2][0], rows[2][1], rows[2][2]),
    )


def gaussian_cloud(
    pose: Pose, std_xy_m: float, std_theta_rad: float, count: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    """``count`` poses drawn around ``pose`` (independent x, y, θ)."""
    draws = rng.standard_normal((count, 3))
    out = np.empty((count, 3), dtype=np.float64)
    out[:, 0] = pose.x + std_xy_m * draws[:, 0]
    out[:, 1] = pose.y + std_xy_m * draws[:, 1]
    out[:, 2] = wrap_angles(pose.theta + std_theta_rad * draws[:, 2])
    return out


#: :meth:`FreeCellSampler.sample_near` snaps its disc's centre to this grid (m).
NEAR_SNAP_M = 0.5


class FreeCellSampler:
    """Uniform random poses over a map's free cells (for recovery from a kidnapping).

    Args:
        grid: the map.
        clearance_m: keep only cells at least this far from any blocked cell (a robot's centre
            cannot be closer to a wall than its radius).
    """

    def __init__(self, grid: OccupancyGrid, clearance_m: float = 0.0) -> None:
        free = grid.cells == FREE
        if clearance_m > 0:
            free &= grid.distance_to_obstacle_m() >= clearance_m
        iy, ix = np.nonzero(free)
        if ix.size == 0:
            raise ValueError(
                f"map {grid.name!r} has no free cell {clearance_m:.2f} m from obstacles: "
                "a robot cannot be localized on it (check the map's thresholds)"
            )
        self._ix = ix.astype(np.float64)
        self._iy = iy.astype(np.float64)
        self._res = grid.resolution_m
        self._origin = grid.origin_xy
        self._near_key: tuple[int, int, float] | None = None
        self._near = np.zeros(0, dtype=np.intp)

    def sample(self, count: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """``count`` poses, each uniform within a uniformly chosen free cell, any heading."""
        return self._poses(rng.integers(0, self._ix.size, count), rng)

    def sample_near(
        self,
        centre_xy: tuple[float, float],
        radius_m: float,
        count: int,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """``count`` poses as :meth:`sample`, from the free cells within ``radius_m`` of
        ``centre_xy`` (the whole map's when none is that near).

        The disc's centre is snapped to :data:`NEAR_SNAP_M` so that the cells found are
        kept while the centre stays in one snap cell (finding them reads every free cell:
        about 1 ms on the warehouse map, every update otherwise).
        """
        key = (
            round(centre_xy[0] / NEAR_SNAP_M),
            round(centre_xy[1] / NEAR_SNAP_M),
            radius_m,
        )
        if self._near_key != key:
            cx = (key[0] * NEAR_SNAP_M - self._origin[0]) / self._res
            cy = (key[1] * NEAR_SNAP_M - self._origin[1]) / self._res
            r = radius_m / self._res
            self._near = np.flatnonzero((self._ix - cx) ** 2 + (self._iy - cy) ** 2 <= r * r)
            self._near_key = key
        if self._near.size == 0:
            return self.sample(count, rng)
        return self._poses(self._near[rng.integers(0, self._near.size, count)], rng)

    def _poses(self, cells: NDArray[np.intp], rng: np.random.Generator) -> NDArray[np.float64]:
        """One pose uniform within each of the free cells ``cells`` (indices), any heading."""
        jitter = rng.random((cells.size, 3))
        out = np.empty((cells.size, 3), dtype=np.float64)
        out[:, 0] = self._origin[0] + (self._ix[cells] + jitter[:, 0]) * self._res
        out[:, 1] = self._origin[1] + (self._iy[cells] + jitter[:, 1]) * self._res
        out[:, 2] = (jitter[:, 2] * 2.0 - 1.0) * math.pi
        return out


def main_mode(
    particles: NDArray[np.float64],
    weights: NDArray[np.float64],
    radius_m: float,
    shifts: int = 3,
) -> NDArray[np.bool_]:
    """Which particles form the cloud's heaviest cluster (a mask over the cloud).

    The heaviest square of side ``radius_m`` seeds the centre; a few mean-shift steps (the
    weighted mean of the particles within ``radius_m``) settle it on the cluster. The weighted
    mean of the whole cloud would not do: a few injected particles 20 m away that hold 2 % of
    the weight pull it 0.4 m off the cluster that holds the rest.

    Args:
        particles: (N, 3) map poses.
        weights: their normalized weights.
        radius_m: the cluster's radius (m).
        shifts: mean-shift steps after the seed.
    """
    if not radius_m > 0:
        raise ValueError(f"the mode radius must be > 0 m; got {radius_m}")
    xy = particles[:, :2]
    cells = np.floor(xy / radius_m).astype(np.int64)
    cells -= cells.min(axis=0)
    cell_of = cells[:, 0] * (int(cells[:, 1].max()) + 1) + cells[:, 1]
    near = cell_of == int(np.argmax(np.bincount(cell_of, weights=weights)))
    for _ in range(shifts + 1):
        w = weights[near]
        centre = (w @ xy[near]) / w.sum() if w.sum() > 0 else xy[near].mean(axis=0)
        moved = np.hypot(xy[:, 0] - centre[0], xy[:, 1] - centre[1]) <= radius_m
        if not moved.any():  # a ring around an empty centre: keep the last members
            break
        near = moved
    return np.asarray(near, dtype=np.bool_)
