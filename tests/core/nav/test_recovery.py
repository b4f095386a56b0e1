"""Backing off along the trail when the localized pose jumps (a relocalization): the trail is
kept in the odometric frame, so it never leaps where the estimate did, and a jump while backing
off ends the back-off (its path was placed on the map before the jump). A robot that sees
nothing behind it backs only over ground its footprint swept."""

import math

import numpy as np
import pytest

from core.geometry import Pose
from core.localization.base import OdometryLocalizer
from core.maps.world import World
from core.messages import DriveCommand, Observation
from core.nav.guards import SWEPT_TOLERANCE_M, sees_behind
from core.nav.navigator import Navigator, NavigatorConfig
from core.nav.recovery import TRAIL_STEP_M, Trail
from core.robot import P3DX
from core.sim.robot import MapWorld, SimulatedRobot
from tests.core.nav.test_contact import GOAL, LOW_BOX, START, corridor


def start_mission() -> tuple[Navigator, SimulatedRobot, OdometryLocalizer]:
    """The low-box corridor of ``test_contact``, dead reckoning that can be made to jump."""
    grid = corridor()
    robot = SimulatedRobot(MapWorld(grid, World((LOW_BOX,))), start=START, seed=3)
    localizer = OdometryLocalizer(START, START)
    nav = Navigator(grid, config=NavigatorConfig(planner="astar"), localizer=localizer)
    nav.go_to(START, GOAL)
    return nav, robot, localizer


def jump(localizer: OdometryLocalizer, dy_m: float) -> None:
    """Move the localizer's estimate ``dy_m`` sideways without telling the navigator."""
    here = localizer.estimate.pose
    localizer.set_pose(Pose(here.x, here.y + dy_m, here.theta))


def test_back_off_places_the_odometric_trail_on_the_map_by_the_frame() -> None:
    trail = Trail()
    step_m = 1.25 * TRAIL_STEP_M
    for k in range(50):  # 1.2 m along x in the odometric frame
        trail.record(Pose(k * step_m, 0.0, 0.0))
    frame = Pose(1.0, 2.0, math.pi / 2)  # the map is the odometric frame turned and shifted
    end = frame.compose(Pose(50 * step_m, 0.0, 0.0))
    back = trail.back_off(end, 0.3, frame)
    assert back is not None
    poses, dist_m = back
    assert 0.3 <= dist_m < 0.3 + step_m + 1e-9
    for x, y, theta in poses[1:]:
        q = frame.inverse().compose(Pose(x, y, theta))  # back in the odometric frame
        assert abs(q.y) < 1e-9 and abs(theta - math.pi / 2) < 1e-9
    steps = [math.dist(p[:2], q[:2]) for p, q in zip(poses[:-1], poses[1:], strict=True)]
    assert max(steps) == pytest.approx(step_m)


def test_the_trail_does_not_leap_where_the_estimate_jumps() -> None:
    nav, robot, localizer = start_mission()
    obs: Observation = robot.step(DriveCommand())
    for k in range(60):  # 6 s at up to 0.5 m/s, the estimate jumping 0.6 m after 3 s
        if k == 30:
            jump(localizer, 0.6)
        obs = robot.step(nav.step(obs))
    trail = nav.replanning.trail.poses
    steps = [math.dist(p[:2], q[:2]) for p, q in zip(trail[:-1], trail[1:], strict=True)]
    assert len(trail) > 30 and max(steps) < 3 * TRAIL_STEP_M  # was one step of 0.6 m


def test_a_jump_of_the_estimate_while_backing_off_ends_the_back_off() -> None:
    nav, robot, localizer = start_mission()
    obs: Observation = robot.step(DriveCommand())
    for _ in range(400):  # until the robot feels the low box and backs off
        obs = robot.step(nav.step(obs))
        if nav.replanning.backing:
            break
    assert nav.replanning.backing.startswith("contact ahead")
    nav.drain_events()
    jump(localizer, 0.3)
    nav.step(obs)
    events = [f"{e.kind}: {e.detail}" for e in nav.drain_events()]
    assert any("the estimate moved 0.30 m while backing off" in e for e in events), events
    assert not nav.replanning.backing


def test_a_robot_blind_behind_backs_only_over_the_ground_it_swept() -> None:
    nav, robot, _ = start_mission()
    obs: Observation = robot.step(DriveCommand())
    for _ in range(30):  # 3 s ahead along the corridor: a trail of about 1 m behind it
        obs = robot.step(nav.step(obs))
    front, ring = P3DX.front_sonar_poses, P3DX.sonar_poses
    assert not sees_behind(front) and sees_behind(ring)
    straight_back = DriveCommand(-0.15, 0.0)
    assert nav._back_over_swept_ground(straight_back, obs, front) is straight_back
    swinging = DriveCommand(-0.15, 1.0)  # its tail swings off the trail, into the unseen
    assert nav._back_over_swept_ground(swinging, obs, front) == DriveCommand(0.0, 1.0)
    assert nav._back_over_swept_ground(swinging, obs, ring) is swinging  # it sees behind
    ahead = DriveCommand(0.3, 1.0)
    assert nav._back_over_swept_ground(ahead, obs, front) is ahead


def test_the_swept_ground_covers_points_near_its_poses_only() -> None:
    trail = Trail()
    for k in range(10):
        trail.record(Pose(0.05 * k, 0.0, 0.0))
    near = np.array([[0.1, SWEPT_TOLERANCE_M - 0.01], [0.42, 0.0]])
    assert trail.covers(near, SWEPT_TOLERANCE_M)
    off = np.array([[0.1, 0.0], [0.2, SWEPT_TOLERANCE_M + 0.01]])
    assert not trail.covers(off, SWEPT_TOLERANCE_M)
    assert not Trail().covers(near, SWEPT_TOLERANCE_M)  # nothing swept yet
