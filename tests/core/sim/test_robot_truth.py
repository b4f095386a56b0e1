"""The simulated robot keeps the truth apart from what it reports: kidnap, profiles."""

import math
from dataclasses import replace

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.geometry import Pose
from core.maps import OccupancyGrid
from core.messages import DriveCommand
from core.sim.plant import PlantOptions, plant_profile
from core.sim.robot import SimulatedRobot, StaticWorld


def open_room() -> StaticWorld:
    occ = np.zeros((200, 200), dtype=bool)  # 10 m at 0.05 m
    occ[:, 180:] = True  # a wall from x = 9 m
    return StaticWorld(OccupancyGrid.from_array(occ, 0.05))


def test_kidnap_moves_the_truth_and_leaves_the_odometric_chain_alone() -> None:
    robot = SimulatedRobot(open_room(), start=Pose(2.0, 5.0, 0.0))
    for _ in range(30):
        before = robot.step(DriveCommand(0.3, 0.0))
    robot.kidnap(Pose(5.0, 2.0, math.pi / 2))
    assert robot.true_pose == Pose(5.0, 2.0, math.pi / 2)
    after = robot.step(DriveCommand(0.3, 0.0))
    # odometry continues from where it was (one cycle at about 0.3 m/s along +x) ...
    assert after.pose.y == before.pose.y and after.pose.theta == before.pose.theta
    assert after.pose.x - before.pose.x == pytest.approx(0.03, abs=0.002)
    # ... while the robot, still driving, moves along +y from where it was put
    assert robot.true_pose.x == pytest.approx(5.0, abs=1e-9)
    assert robot.true_pose.y - 2.0 == pytest.approx(0.03, abs=0.002)


def test_kidnap_into_an_obstacle_is_refused() -> None:
    robot = SimulatedRobot(open_room(), start=Pose(2.0, 5.0, 0.0))
    with pytest.raises(InvalidParameter, match="overlap an obstacle; pick a free pose"):
        robot.kidnap(Pose(8.9, 5.0, 0.0))
    assert robot.true_pose == Pose(2.0, 5.0, 0.0)


def test_observations_carry_odometry_and_true_pose_the_truth() -> None:
    noiseless = replace(plant_profile("uncalibrated"), odom_noise_frac=0.0, slip_noise_frac=0.0)
    robot = SimulatedRobot(open_room(), start=Pose(2.0, 5.0, 0.0), plant=noiseless)
    path_m = 0.0
    for _ in range(100):
        obs = robot.step(DriveCommand(0.3, 0.2))
        path_m += obs.v_mps * noiseless.cycle_s
    assert obs.pose == robot.plant.odom_pose and robot.true_pose == robot.plant.true_pose
    # the truth turns by the odometric turn / E_b plus the E_d curvature over the path
    e_d, e_b, track = 1.003, 1.015, robot.model.track_m
    turn = obs.pose.theta / e_b + path_m * 2 * (e_d - 1) / (e_d + 1) / (e_b * track)
    assert robot.true_pose.theta == pytest.approx(turn, rel=1e-9)
    assert obs.pose.theta - robot.true_pose.theta == pytest.approx(0.0045, abs=0.0005)


def test_the_robot_names_its_plant_profile() -> None:
    room = open_room()
    assert SimulatedRobot(room).profile == "ideal"
    unc = SimulatedRobot(room, plant=plant_profile("uncalibrated"), seed=4)
    assert unc.profile == "uncalibrated" and unc.plant_options.seed == 4
    assert SimulatedRobot(room, plant=PlantOptions(track_scale=1.01)).profile == "custom"
