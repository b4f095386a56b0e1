import math

import numpy as np

from core.avoidance.costmap import (
    ObstacleLayer,
    SpeedLimits,
    first_blocked_index,
    limit_speed,
)
from core.geometry import Pose
from core.maps import OccupancyGrid
from core.messages import DriveCommand
from core.robot import P3DX

FRONT = P3DX.front_sonar_poses
EMPTY = OccupancyGrid.from_array(np.zeros((100, 100), dtype=bool), 0.1)


def ranges_with(index: int, value: float) -> list[float]:
    r = [math.inf] * 8
    r[index] = value
    return r


def hit_point(pose: Pose, sensor: int, range_m: float) -> tuple[float, float]:
    sx, sy, th = FRONT[sensor]
    return pose.transform_point(sx + range_m * math.cos(th), sy + range_m * math.sin(th))


def test_repeated_echoes_mark_an_obstacle_that_fades_when_no_longer_seen() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    layer.update(0.0, pose, ranges_with(3, 1.0), FRONT)
    assert layer.combined().is_free(*hit_point(pose, 3, 1.0))  # one echo is not enough
    for k in range(1, 4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    assert not layer.combined().is_free(*hit_point(pose, 3, 1.0))
    layer.update(60.0, pose, [math.inf] * 8, [])
    assert layer.combined().is_free(*hit_point(pose, 3, 1.0))


def test_beams_that_see_farther_clear_an_obstacle_that_left() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    v = layer.version
    for k in range(4, 12):
        layer.update(0.1 * k, pose, ranges_with(3, 2.5), FRONT)
    assert layer.version > v
    assert layer.combined().is_free(*hit_point(pose, 3, 1.0))


def test_far_echoes_are_not_marked() -> None:
    layer = ObstacleLayer(EMPTY)
    layer.update(0.0, Pose(2.0, 5.0, 0.0), ranges_with(3, 4.0), FRONT)
    assert not layer.marked().any()


def test_first_blocked_index_finds_the_pose_entering_an_obstacle() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[40:60, 50:55] = True
    inflated = OccupancyGrid.from_array(occ, 0.1).inflate(0.25)
    xs = np.linspace(1.0, 9.0, 81)
    poses = np.stack([xs, np.full_like(xs, 5.0), np.zeros_like(xs)], axis=1)
    i = first_blocked_index(inflated, poses)
    assert i is not None and math.isclose(poses[i, 0], 4.8, abs_tol=0.11)
    assert first_blocked_index(inflated, poses[:30]) is None


def test_speed_limiter_slows_then_stops_forward_motion_but_allows_turning() -> None:
    cmd = DriveCommand(0.5, 0.2)
    assert limit_speed(cmd, [math.inf] * 8, FRONT).zone == "clear"
    slow = limit_speed(cmd, ranges_with(4, 0.6), FRONT)
    assert slow.zone == "slow" and 0.25 * 0.5 < slow.command.v_mps < 0.5
    stop = limit_speed(cmd, ranges_with(3, 0.2), FRONT)
    assert stop.zone == "stop" and stop.command == DriveCommand(0.0, 0.2)
    side = limit_speed(cmd, ranges_with(0, 0.2), FRONT, SpeedLimits())
    assert side.zone == "clear"  # a wall beside the robot does not stop it
