"""The plant's odometry drifts as the UMBmark model says, and the ideal plant did not change."""

import math
import statistics
from dataclasses import replace

import pytest

from core.errors import InvalidParameter
from core.geometry import Pose
from core.messages import DriveCommand, Observation, WheelCommand
from core.robot import P3DX
from core.sim.plant import (
    PLANT_PROFILES,
    DiffDrivePlant,
    PlantOptions,
    plant_profile,
    profile_name,
    with_profile,
)

TRACK_M = P3DX.track_m


def drive(plant: DiffDrivePlant, cmd: DriveCommand, seconds: float) -> list[Observation]:
    return [plant.step(cmd) for _ in range(round(seconds / plant.options.cycle_s))]


def straight_4m(plant: DiffDrivePlant) -> list[Observation]:
    """Drive straight until the odometry says 4 m, then stop and settle."""
    obs = []
    while plant.odom_pose.x < 4.0:
        obs.append(plant.step(DriveCommand(0.3, 0.0)))
    return obs + drive(plant, DriveCommand(), 3.0)


@pytest.mark.parametrize("e_d", [1.003, 1.01, 0.995])
def test_unequal_wheels_curve_a_straight_that_the_odometry_calls_straight(e_d: float) -> None:
    plant = DiffDrivePlant(options=PlantOptions(wheel_diameter_ratio=e_d))
    straight_4m(plant)
    odom, true = plant.odom_pose, plant.true_pose
    assert odom.theta == 0.0 and odom.y == 0.0
    # mean diameter nominal: the true path is an arc as long as the odometric line, with
    # curvature (D_R − D_L)/(mean D)/b = 2(E_d − 1)/(E_d + 1)/b
    d = odom.x
    heading = d * 2.0 * (e_d - 1.0) / (e_d + 1.0) / TRACK_M
    assert true.theta == pytest.approx(heading, rel=1e-9)
    radius = d / heading
    assert true.x == pytest.approx(radius * math.sin(heading), rel=1e-9)
    assert true.y == pytest.approx(radius * (1.0 - math.cos(heading)), rel=1e-9)


def test_the_uncalibrated_wheels_turn_a_straight_by_0_48_degrees_per_metre() -> None:
    noiseless = replace(plant_profile("uncalibrated"), odom_noise_frac=0.0, slip_noise_frac=0.0)
    plant = DiffDrivePlant(options=noiseless)
    straight_4m(plant)
    # 2 × 0.003 / 2.003 / (1.015 × 0.357 m) = 0.00827 rad/m = 0.474 °/m
    per_m = math.degrees(plant.true_pose.theta) / plant.odom_pose.x
    assert per_m == pytest.approx(0.474, abs=0.001)
    assert 4.0 < plant.odom_pose.x < 4.4  # the stop from 0.3 m/s adds 0.15-0.3 m


@pytest.mark.parametrize("e_b, e_d", [(1.02, 1.0), (0.985, 1.0), (1.015, 1.003)])
def test_a_wider_true_track_shortens_every_turn_by_1_over_e_b(e_b: float, e_d: float) -> None:
    options = PlantOptions(track_scale=e_b, wheel_diameter_ratio=e_d)
    plant = DiffDrivePlant(options=options)
    drive(plant, DriveCommand(0.0, math.radians(30)), 3.0)
    drive(plant, DriveCommand(), 2.0)
    odom_turn = plant.odom_pose.theta
    assert math.degrees(odom_turn) == pytest.approx(90.0, abs=1.0)  # 3 s at 30 °/s
    # in-place: wheels ±u; true ω = (u·D_R + u·D_L)/(mean D)/(E_b·b) = 2u/(E_b·b)
    assert plant.true_pose.theta == pytest.approx(odom_turn / e_b, rel=1e-9)
    if e_d == 1.0:
        assert plant.true_pose.x == 0.0 and plant.true_pose.y == 0.0


def heading_spread(options: PlantOptions, seeds: range) -> tuple[list[float], list[float], float]:
    """(true headings, odometric headings, Σ d_k²) after a 10 s straight, one run per seed.

    d_k is each wheel's travel in cycle k, from a noise-free run (noise leaves the wheels'
    speeds alone: slip acts on the ground, encoder noise on the count).
    """
    true_th, odom_th = [], []
    for seed in seeds:
        plant = DiffDrivePlant(options=replace(options, seed=seed))
        drive(plant, DriveCommand(0.3, 0.0), 10.0)
        true_th.append(plant.true_pose.theta)
        odom_th.append(plant.odom_pose.theta)
    clean = drive(DiffDrivePlant(), DriveCommand(0.3, 0.0), 10.0)
    return true_th, odom_th, sum((o.left_mps * options.cycle_s) ** 2 for o in clean)


def test_independent_slip_noise_turns_the_robot_as_the_noise_predicts() -> None:
    sigma = 0.02
    true_th, odom_th, sum_d2 = heading_spread(PlantOptions(slip_noise_frac=sigma), range(200))
    assert all(th == 0.0 for th in odom_th)  # slip is invisible to the encoders
    # per cycle the heading changes by d_k (s_L − s_R)/b with s_L, s_R ~ N(0, σ²) apart
    predicted = math.sqrt(2.0 * sum_d2) * sigma / TRACK_M
    # about 97 cycles of 0.03 m: √(2·97·0.03²)·0.02/0.357 m = 0.023 rad
    assert predicted == pytest.approx(0.023, abs=0.001)
    # 200 runs estimate a standard deviation within about 5 % (1σ); allow 3σ
    assert statistics.pstdev(true_th) == pytest.approx(predicted, rel=0.15)
    assert abs(statistics.fmean(true_th)) < 3 * predicted / math.sqrt(200)


def test_independent_encoder_noise_turns_the_odometry_not_the_robot() -> None:
    sigma = 0.02
    true_th, odom_th, sum_d2 = heading_spread(PlantOptions(odom_noise_frac=sigma), range(200))
    assert all(th == 0.0 for th in true_th)
    predicted = math.sqrt(2.0 * sum_d2) * sigma / TRACK_M
    assert statistics.pstdev(odom_th) == pytest.approx(predicted, rel=0.15)


def golden_run(options: PlantOptions) -> DiffDrivePlant:
    plant = DiffDrivePlant(options=options)
    for k in range(300):
        t = k * 0.1
        plant.step(DriveCommand(0.4 * math.sin(0.3 * t) + 0.2, 0.8 * math.cos(0.5 * t)))
    for _ in range(50):
        plant.step(WheelCommand(0.3, -0.1))
    return plant


def test_default_options_are_the_ideal_plant_unchanged() -> None:
    assert PlantOptions() == PLANT_PROFILES["ideal"] == plant_profile("ideal")
    assert PlantOptions().wheel_scales == (1.0, 1.0)
    # pinned from the plant before the UMBmark errors existed (commit 5eb0c02)
    plant = golden_run(PlantOptions())
    assert plant.true_pose == Pose(3.7544806093863556, 0.18931836307674085, 2.099081876522618)
    assert plant.odom_pose == Pose(3.7562971477903817, 0.18887014809670444, 2.099081876522618)
    vel2 = golden_run(PlantOptions(command_mode="vel2", payload_kg=10.0))
    assert vel2.true_pose == Pose(3.7534419950380813, -0.11941289221082377, 2.0507243163181954)
    # odometry is the truth up to integrating one arc per cycle instead of five
    assert plant.odom_pose.distance_to(plant.true_pose) < 0.002


def test_the_uncalibrated_profile_holds_the_documented_values() -> None:
    u = plant_profile("uncalibrated")
    assert (u.wheel_diameter_ratio, u.track_scale) == (1.003, 1.015)
    assert (u.odom_noise_frac, u.slip_noise_frac, u.slip_frac) == (0.01, 0.01, 0.0)
    assert u.wheel_scales == pytest.approx((2 / 2.003, 2 * 1.003 / 2.003))
    # everything but the odometry errors is the ideal plant's
    errors = ("wheel_diameter_ratio", "track_scale", "odom_noise_frac", "slip_noise_frac")
    assert replace(u, **{k: getattr(PlantOptions(), k) for k in errors}) == PlantOptions()


def test_a_profile_applied_keeps_payload_seed_and_command_mode() -> None:
    mine = PlantOptions(payload_kg=12.0, seed=7, command_mode="vel2", accel_mps2=1.0)
    applied = with_profile(mine, "uncalibrated")
    assert (applied.payload_kg, applied.seed, applied.command_mode) == (12.0, 7, "vel2")
    assert applied.track_scale == 1.015 and applied.accel_mps2 == PlantOptions().accel_mps2
    assert profile_name(applied) == "uncalibrated"
    assert profile_name(with_profile(applied, "ideal")) == "ideal"
    assert profile_name(mine) == "custom"


def test_unknown_profiles_and_implausible_errors_are_refused_with_the_fix() -> None:
    with pytest.raises(InvalidParameter, match="known: ideal, uncalibrated"):
        plant_profile("dusty")
    with pytest.raises(InvalidParameter, match="wheel_diameter_ratio .*1.003 = 0.3 % larger"):
        PlantOptions(wheel_diameter_ratio=1.5)
    with pytest.raises(InvalidParameter, match="track_scale"):
        PlantOptions(track_scale=float("nan"))
    with pytest.raises(InvalidParameter, match="slip_frac"):
        PlantOptions(slip_frac=1.0)
    with pytest.raises(ValueError, match="slip_noise_frac"):
        PlantOptions(slip_noise_frac=-0.01)
