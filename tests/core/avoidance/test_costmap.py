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


def test_an_echo_is_marked_where_the_beam_ends_and_forgotten_later() -> None:
    layer = ObstacleLayer(EMPTY)
    layer.update(0.0, Pose(2.0, 5.0, 0.0), ranges_with(3, 1.0), FRONT)
    sx, sy, th = FRONT[3]
    hx = 2.0 + sx + 1.0 * math.cos(th)
    hy = 5.0 + sy + 1.0 * math.sin(th)
    assert not layer.combined().is_free(hx, hy)
    layer.update(20.0, Pose(2.0, 5.0, 0.0), [math.inf] * 8, [])
    assert layer.combined().is_free(hx, hy)


def test_a_beam_that_sees_farther_clears_an_old_mark() -> None:
    layer = ObstacleLayer(EMPTY)
    layer.update(0.0, Pose(2.0, 5.0, 0.0), ranges_with(3, 1.0), FRONT)
    v = layer.version
    layer.update(1.0, Pose(2.0, 5.0, 0.0), ranges_with(3, 2.5), FRONT)
    assert layer.version > v
    assert layer.marked().sum() > 0  # the new echo at 2.5 m
    sx, sy, th = FRONT[3]
    assert layer.combined().is_free(2.0 + sx + math.cos(th), 5.0 + sy + math.sin(th))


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
