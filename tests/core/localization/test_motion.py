"""The odometry motion model: exact with zero noise, the book's mean and spread otherwise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.errors import InvalidParameter
from core.geometry import Pose, angle_diff
from core.localization.motion import MotionNoise, OdometryStep, sample_odometry_motion

coord = st.floats(-20.0, 20.0)
angle = st.floats(-math.pi, math.pi)
pose = st.builds(Pose, coord, coord, angle)


@settings(max_examples=60, deadline=None)
@given(odom_from=pose, odom_to=pose, particle=pose)
def test_zero_noise_moves_each_particle_exactly_as_the_odometry(
    odom_from: Pose, odom_to: Pose, particle: Pose
) -> None:
    moved = sample_odometry_motion(
        particle.as_array()[None, :],
        odom_from,
        odom_to,
        MotionNoise(0, 0, 0, 0),
        np.random.default_rng(0),
    )[0]
    expected = particle.compose(odom_to.relative_to(odom_from))
    if odom_from.distance_to(odom_to) >= 0.01:  # below 1 cm the step is taken as a pure turn
        assert moved[0] == pytest.approx(expected.x, abs=1e-9)
        assert moved[1] == pytest.approx(expected.y, abs=1e-9)
    assert angle_diff(moved[2], expected.theta) == pytest.approx(0.0, abs=1e-9)


def test_straight_metre_spreads_along_track_by_sqrt_alpha3() -> None:
    noise = MotionNoise(
        rot_from_rot=0.0, rot_from_trans=0.0, trans_from_trans=0.01, trans_from_rot=0.0
    )
    n = 20000
    moved = sample_odometry_motion(
        np.zeros((n, 3)), Pose(), Pose(1.0, 0.0, 0.0), noise, np.random.default_rng(3)
    )
    # σ_trans = √(α3)·1 m = 0.1 m; the mean's standard error is 0.1/√n ≈ 0.0007 m
    assert moved[:, 0].mean() == pytest.approx(1.0, abs=0.003)
    assert moved[:, 0].std() == pytest.approx(0.1, rel=0.03)
    assert np.abs(moved[:, 1]).max() == pytest.approx(0.0, abs=1e-12)  # no heading noise


def test_turn_on_the_spot_spreads_heading_by_sqrt_alpha1() -> None:
    noise = MotionNoise(
        rot_from_rot=0.04, rot_from_trans=0.0, trans_from_trans=0.0, trans_from_rot=0.0
    )
    n = 20000
    turn = math.radians(90.0)
    moved = sample_odometry_motion(
        np.zeros((n, 3)), Pose(), Pose(0.0, 0.0, turn), noise, np.random.default_rng(4)
    )
    # a pure turn is rot2 only: σ = √(α1)·|Δθ| = 0.2·π/2 ≈ 0.314 rad
    assert moved[:, 2].mean() == pytest.approx(turn, abs=0.01)
    assert moved[:, 2].std() == pytest.approx(0.2 * turn, rel=0.03)
    assert np.abs(moved[:, :2]).max() == pytest.approx(0.0, abs=1e-12)


def test_driving_backwards_gets_forward_rotation_noise() -> None:
    noise = MotionNoise()
    back = OdometryStep.between(Pose(), Pose(-1.0, 0.0, 0.0))
    ahead = OdometryStep.between(Pose(), Pose(1.0, 0.0, 0.0))
    assert abs(back.rot1_rad) == pytest.approx(math.pi)
    assert back.noise_std(noise) == pytest.approx(ahead.noise_std(noise))


def test_same_seed_same_samples() -> None:
    a = sample_odometry_motion(
        np.zeros((50, 3)), Pose(), Pose(0.5, 0.1, 0.2), MotionNoise(), np.random.default_rng(9)
    )
    b = sample_odometry_motion(
        np.zeros((50, 3)), Pose(), Pose(0.5, 0.1, 0.2), MotionNoise(), np.random.default_rng(9)
    )
    assert np.array_equal(a, b)


def test_negative_variance_is_refused_with_the_parameter_named() -> None:
    with pytest.raises(InvalidParameter, match="trans_from_rot"):
        MotionNoise(trans_from_rot=-0.1)
