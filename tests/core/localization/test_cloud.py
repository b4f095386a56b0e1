"""Resampling and the cloud's statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.localization.cloud import (
    NEAR_SNAP_M,
    FreeCellSampler,
    effective_sample_size,
    low_variance_indices,
    main_mode,
    weighted_covariance,
    weighted_mean,
)
from core.maps.grid import OccupancyGrid


def test_equal_weights_keep_every_particle_once() -> None:
    n = 100
    idx = low_variance_indices(np.full(n, 1.0 / n), np.random.default_rng(0))
    assert np.array_equal(np.sort(idx), np.arange(n))


def test_resampling_copies_in_proportion_to_weight() -> None:
    w = np.array([0.5, 0.25, 0.25, 0.0])
    idx = low_variance_indices(w, np.random.default_rng(1))
    # systematic: exactly N·w copies when N·w is whole
    assert np.bincount(idx, minlength=4).tolist() == [2, 1, 1, 0]


def test_effective_sample_size_bounds() -> None:
    assert effective_sample_size(np.full(10, 0.1)) == pytest.approx(10.0)
    assert effective_sample_size(np.array([1.0, 0.0, 0.0])) == pytest.approx(1.0)


def test_heading_mean_is_circular_across_pi() -> None:
    cloud = np.array([[0.0, 0.0, math.pi - 0.1], [0.0, 0.0, -math.pi + 0.1]])
    w = np.array([0.5, 0.5])
    mean = weighted_mean(cloud, w)
    assert abs(abs(mean.theta) - math.pi) == pytest.approx(0.0, abs=1e-9)
    cov = weighted_covariance(cloud, w, mean)
    assert cov[2][2] == pytest.approx(0.01, rel=1e-6)  # ±0.1 rad about π, not ±3.04


def test_free_cell_sampler_keeps_clear_of_walls() -> None:
    occ = np.zeros((40, 60), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    grid = OccupancyGrid.from_array(occ, 0.05)
    poses = FreeCellSampler(grid, clearance_m=0.25).sample(500, np.random.default_rng(2))
    dist = grid.distance_to_obstacle_m()
    cells = [grid.world_to_cell(x, y) for x, y, _ in poses]
    assert min(dist[iy, ix] for ix, iy in cells) >= 0.25
    assert np.abs(poses[:, 2]).max() <= math.pi


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(0.0, 30.0),
    y=st.floats(0.0, 20.0),
    sigma_m=st.floats(0.01, 0.1),
    outliers=st.integers(1, 25),
    seed=st.integers(0, 2**16),
)
def test_main_mode_is_the_cluster_whatever_far_outliers_hold(
    x: float, y: float, sigma_m: float, outliers: int, seed: int
) -> None:
    """Up to 5 % of the weight 10–20 m away (injected particles) neither joins the mode nor
    cuts it: the cluster's mean stays where the cluster is."""
    rng = np.random.default_rng(seed)
    n = 500
    cloud = np.column_stack(
        [rng.normal(x, sigma_m, n), rng.normal(y, sigma_m, n), rng.normal(0.0, 0.02, n)]
    )
    far = rng.uniform(10.0, 20.0, outliers)
    angle = rng.uniform(-math.pi, math.pi, outliers)
    cloud[:outliers, 0] = x + far * np.cos(angle)
    cloud[:outliers, 1] = y + far * np.sin(angle)
    weights = np.full(n, 1.0 / n)
    mode = main_mode(cloud, weights, radius_m=0.5)
    assert not mode[:outliers].any()
    assert mode[outliers:].all()
    centre = weighted_mean(cloud[mode], weights[mode] / weights[mode].sum())
    # the cluster's own mean, not the one it was drawn around: a sample of 500 strays past
    # 4 σ/√n from that once in a few thousand draws (x = y = 0, σ 0.0625, seed 98)
    cx, cy = cloud[outliers:, 0].mean(), cloud[outliers:, 1].mean()
    assert math.hypot(centre.x - cx, centre.y - cy) <= 1e-9


def test_main_mode_takes_the_heavier_of_two_clusters() -> None:
    rng = np.random.default_rng(4)
    cloud = np.zeros((400, 3))
    cloud[:, :2] = rng.normal(0.0, 0.05, (400, 2))
    cloud[300:, 0] += (
        6.0  # a look-alike 6 m away: fewer particles, each heavier, less weight in all
    )
    weights = np.where(np.arange(400) < 300, 0.6 / 300, 0.4 / 100)
    mode = main_mode(cloud, weights, radius_m=0.5)
    assert mode[:300].all() and not mode[300:].any()
    with pytest.raises(ValueError, match="radius"):
        main_mode(cloud, weights, radius_m=0.0)


def test_free_cell_sampler_near_keeps_within_the_disc_around_the_snapped_centre() -> None:
    occ = np.zeros((200, 200), dtype=bool)  # 10 m x 10 m at 0.05 m
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    sampler = FreeCellSampler(OccupancyGrid.from_array(occ, 0.05))
    rng = np.random.default_rng(3)
    for centre in ((5.1, 4.9), (2.3, 7.7)):
        poses = sampler.sample_near(centre, 2.0, 400, rng)
        snapped = [NEAR_SNAP_M * round(c / NEAR_SNAP_M) for c in centre]
        dist = np.hypot(poses[:, 0] - snapped[0], poses[:, 1] - snapped[1])
        assert dist.max() <= 2.0 + 0.05 * math.sqrt(2)  # a cell's diagonal past the rim
        assert dist.max() >= 1.8  # the whole disc, not its middle
