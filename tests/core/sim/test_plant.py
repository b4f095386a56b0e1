import math

import pytest

from core.geometry import Pose
from core.messages import DriveCommand, WheelCommand
from core.sim import DiffDrivePlant, PlantOptions, quantize_vel2, quantize_vel_rvel


def drive(plant: DiffDrivePlant, cmd: DriveCommand | WheelCommand, seconds: float) -> list:
    return [plant.step(cmd) for _ in range(round(seconds / plant.options.cycle_s))]


def test_command_takes_effect_one_cycle_late() -> None:
    plant = DiffDrivePlant()
    first = plant.step(DriveCommand(0.3, 0.0))
    assert first.v_mps == 0.0 and plant.true_pose == Pose()
    second = plant.step(DriveCommand(0.3, 0.0))
    assert second.v_mps > 0.0


def test_speed_ramps_at_the_acceleration_limit_and_lags() -> None:
    plant = DiffDrivePlant()
    obs = drive(plant, DriveCommand(0.3, 0.0), 4.0)
    # 0.3 m/s at 0.3 m/s² takes 1 s of ramp, plus a cycle of latency and the 0.25 s lag
    t_90 = next(o.t_s for o in obs if o.v_mps >= 0.27)
    assert 1.1 <= t_90 <= 1.9
    assert math.isclose(obs[-1].v_mps, 0.3, abs_tol=1e-3)


def test_vel_rvel_quantizes_to_millimetres_and_degrees() -> None:
    v, w = quantize_vel_rvel(DriveCommand(0.12345, math.radians(10.4)))
    assert v == pytest.approx(0.123) and w == pytest.approx(math.radians(10))


def test_vel2_quantizes_each_wheel_to_20_mm_s_and_clips_a_byte() -> None:
    assert quantize_vel2(0.011, -0.029) == pytest.approx((0.02, -0.02))
    assert quantize_vel2(5.0, -5.0) == pytest.approx((127 * 0.02, -127 * 0.02))
    slow = DiffDrivePlant(options=PlantOptions(command_mode="vel2"))
    drive(slow, WheelCommand(0.009, 0.009), 5.0)
    assert slow.true_pose.x == 0.0  # 9 mm/s rounds to nothing in VEL2 units


def test_full_circle_in_place_returns_heading() -> None:
    plant = DiffDrivePlant()
    drive(plant, DriveCommand(0.0, math.radians(30)), 12.0)  # 360° at 30°/s
    drive(plant, DriveCommand(0.0, 0.0), 2.0)
    assert math.hypot(plant.true_pose.x, plant.true_pose.y) < 1e-9
    assert math.degrees(math.remainder(plant.true_pose.theta, 2 * math.pi)) == pytest.approx(
        0.0, abs=1.0
    )


def test_odometry_departs_from_truth_with_slip_and_noise() -> None:
    opts = PlantOptions(slip_frac=0.05, odom_noise_frac=0.02)
    plant = DiffDrivePlant(options=opts)
    drive(plant, DriveCommand(0.3, 0.0), 10.0)
    assert plant.odom_pose.x > plant.true_pose.x * 1.03  # the encoders count the slip


def test_same_seed_same_run_other_seed_other_run() -> None:
    def run(seed: int) -> Pose:
        plant = DiffDrivePlant(
            options=PlantOptions(odom_noise_frac=0.05, slip_noise_frac=0.02, seed=seed)
        )
        drive(plant, DriveCommand(0.3, 0.2), 5.0)
        return plant.odom_pose

    assert run(1) == run(1)
    assert run(1) != run(2)


def test_payload_lowers_the_achievable_acceleration() -> None:
    fast = PlantOptions(accel_mps2=1.0, decel_mps2=1.0)
    heavy = PlantOptions(accel_mps2=1.0, decel_mps2=1.0, payload_kg=17.0)

    def time_to(opts: PlantOptions) -> float:
        obs = drive(DiffDrivePlant(options=opts), DriveCommand(0.8, 0.0), 5.0)
        return next(o.t_s for o in obs if o.v_mps >= 0.7)

    assert time_to(heavy) > time_to(fast) + 0.3
    with pytest.raises(ValueError, match="rated"):
        DiffDrivePlant(options=PlantOptions(payload_kg=20.0))


def test_stop_dead_drops_wheels_and_set_points() -> None:
    plant = DiffDrivePlant()
    drive(plant, DriveCommand(0.3, 0.0), 2.0)
    plant.stop_dead()
    obs = plant.step(DriveCommand(0.3, 0.0))
    assert obs.v_mps < 0.05  # it starts again from rest, at the acceleration limit


def test_bad_options_are_refused() -> None:
    with pytest.raises(ValueError, match="accel_mps2"):
        PlantOptions(accel_mps2=float("nan"))
    with pytest.raises(ValueError, match="command_mode"):
        PlantOptions(command_mode="pwm")  # type: ignore[arg-type]
