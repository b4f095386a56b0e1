import math

import numpy as np

from core.geometry import Pose
from core.maps import OccupancyGrid
from core.messages import DriveCommand
from core.sim.robot import SimulatedRobot, StaticWorld


def room_with_wall_at_x(x_m: float) -> StaticWorld:
    occ = np.zeros((200, 200), dtype=bool)  # 10 m at 0.05 m
    occ[:, round(x_m / 0.05) :] = True
    return StaticWorld(OccupancyGrid.from_array(occ, 0.05))


def test_driving_into_a_wall_stops_at_contact_counts_one_collision_and_stalls() -> None:
    robot = SimulatedRobot(room_with_wall_at_x(3.0), start=Pose(1.0, 5.0, 0.0))
    reports = [robot.step(DriveCommand(0.3, 0.0)) for _ in range(150)]
    stalls = [r.stalled for r in reports]
    assert robot.collisions.count == 1 and any(stalls)
    # the contact is logged when and where it began: the first stalled report, at the wall
    first = next(r for r in reports if r.stalled)
    assert robot.collisions.times_s == [first.t_s]
    assert 2.75 < robot.collisions.poses[0].x <= 3.0 - 0.25 + 0.05
    # the footprint (0.25 m radius) never overlaps the wall at x = 3.0
    assert 2.6 < robot.true_pose.x <= 2.75
    for _ in range(30):
        robot.step(DriveCommand(-0.2, 0.0))
    assert robot.true_pose.x < 2.6 and robot.collisions.count == 1


def test_sonar_ranges_come_with_each_observation() -> None:
    robot = SimulatedRobot(room_with_wall_at_x(3.0), start=Pose(1.0, 5.0, 0.0))
    obs = robot.step(DriveCommand())
    assert len(obs.sonar_ranges_m) == 8
    assert math.isclose(min(obs.sonar_ranges_m), 2.0 - 0.166, abs_tol=0.08)


def test_low_obstacles_block_the_robot_but_the_sonars_miss_them() -> None:
    from core.maps.world import Obstacle, World
    from core.sim.robot import MapWorld

    base = OccupancyGrid.from_array(np.zeros((200, 200), dtype=bool), 0.05)
    low = Obstacle(name="pallet", shape="box", x=3.0, y=5.0, size_m=(0.4, 0.4), height_m=0.15)
    world = MapWorld(base, World(obstacles=(low,)))
    robot = SimulatedRobot(world, start=Pose(1.5, 5.0, 0.0))
    seen = [min(robot.step(DriveCommand(0.3, 0.0)).sonar_ranges_m) for _ in range(100)]
    assert all(r == math.inf for r in seen)
    assert robot.collisions.count == 1 and robot.true_pose.x < 2.8
