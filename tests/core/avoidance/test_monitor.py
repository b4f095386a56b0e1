import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.avoidance.monitor import SpeedLimits, free_travel_m, limit_speed
from core.messages import DriveCommand
from core.robot import P3DX

FRONT = P3DX.front_sonar_poses
RING = P3DX.sonar_poses


def ranges_with(index: int, value: float, count: int = 8) -> list[float]:
    r = [math.inf] * count
    r[index] = value
    return r


def test_free_travel_straight_ahead_stops_the_disc_at_the_point() -> None:
    assert math.isclose(free_travel_m(np.array([[1.0, 0.0]]), 0.0, 0.3), 0.7)
    # a point 0.2 m to the side is touched later than one on the axis
    assert math.isclose(free_travel_m(np.array([[1.0, 0.2]]), 0.0, 0.3), 1.0 - math.sqrt(0.05))
    assert free_travel_m(np.array([[1.0, 0.4]]), 0.0, 0.3) == math.inf  # passed beside


def test_free_travel_along_an_arc_reaches_points_on_the_circle() -> None:
    # turning left on a 1 m circle, the point at the top of the circle is half a turn away
    assert math.isclose(free_travel_m(np.array([[0.0, 2.0]]), 1.0, 0.3), math.pi - 0.3)
    # the same point while turning right is never met within half a turn
    assert free_travel_m(np.array([[0.0, 2.0]]), -1.0, 0.3) == math.inf


def test_a_pinned_robot_may_drive_along_or_away_from_what_touches_its_side() -> None:
    beside = np.array([[0.0, -0.26]])
    assert free_travel_m(beside, 0.0, 0.28) == math.inf
    ahead = np.array([[0.15, -0.2]])
    assert free_travel_m(ahead, 0.0, 0.28) == 0.0


@given(st.floats(0.05, 3.0))
def test_safe_speed_stops_within_the_free_travel(free_m: float) -> None:
    lim = SpeedLimits()
    v = lim.safe_speed(free_m)
    stopping = v * lim.reaction_s + v * v / (2 * lim.decel_mps2)
    if free_m <= lim.stop_m:
        assert v == 0.0
    else:
        assert 0.0 < v and math.isclose(stopping, free_m - lim.stop_m, rel_tol=1e-9)


def test_speed_limiter_slows_then_stops_forward_motion_but_allows_turning() -> None:
    cmd = DriveCommand(0.5, 0.2)
    assert limit_speed(cmd, [math.inf] * 8, FRONT).zone == "clear"
    slow = limit_speed(cmd, ranges_with(4, 0.4), FRONT)
    assert slow.zone == "slow" and 0.0 < slow.command.v_mps < 0.35
    assert math.isclose(slow.command.omega_radps / slow.command.v_mps, 0.4)  # same curvature
    stop = limit_speed(cmd, ranges_with(3, 0.1), FRONT)
    assert stop.zone == "stop" and stop.command == DriveCommand(0.0, 0.2)
    side = limit_speed(cmd, ranges_with(0, 0.3), FRONT)
    assert side.zone == "clear"  # a wall beside the robot does not slow it


def test_a_robot_already_moving_fast_toward_an_obstacle_is_stopped() -> None:
    turning_away = DriveCommand(0.3, -1.5)
    ranges = ranges_with(3, 0.1)
    assert limit_speed(turning_away, ranges, FRONT, moving=(0.5, 0.0)).zone == "stop"


def test_an_echo_the_map_explains_is_checked_as_that_point_not_an_arc() -> None:
    cmd = DriveCommand(0.5, 0.0)
    ranges = ranges_with(2, 0.5)  # sonar 2 looks 30° left
    arc = limit_speed(cmd, ranges, FRONT)
    # the map puts the surface on the left edge of the cone, beside the robot's path
    expected = (np.full(8, 5.0), np.zeros(8))
    expected[0][2], expected[1][2] = 0.5, math.radians(15.0)
    mapped = limit_speed(cmd, ranges, FRONT, mapped=expected)
    assert arc.command.v_mps < mapped.command.v_mps


def test_an_explained_echo_nearer_than_the_map_is_checked_at_its_own_range() -> None:
    # sonar 3 (10° left) reads 0.30 m where the map, at the estimated pose, puts a surface
    # 0.45 m away on the cone's left edge: within the explain tolerance, but nearer
    cmd = DriveCommand(0.5, 0.0)
    lim = SpeedLimits()
    expected = (np.full(8, 5.0), np.zeros(8))
    expected[0][3], expected[1][3] = 0.45, math.radians(15.0)
    near = limit_speed(cmd, ranges_with(3, 0.30), FRONT, lim, mapped=expected)
    sx, sy, th = FRONT[3]
    ray = th + math.radians(15.0)
    point = np.array([[sx + 0.30 * math.cos(ray), sy + 0.30 * math.sin(ray)]])
    free = free_travel_m(point, 0.0, lim.radius_m)
    assert math.isclose(near.free_m, free, rel_tol=1e-9) and 0.2 < free < 0.3
    assert math.isclose(near.command.v_mps, lim.safe_speed(free), rel_tol=1e-9)
    far = limit_speed(cmd, ranges_with(3, 0.45), FRONT, lim, mapped=expected)
    assert far.free_m > free + 0.15 and near.command.v_mps < far.command.v_mps


def test_an_explained_echo_at_the_footprint_keeps_its_own_arc() -> None:
    # mission seed 36, 0.5 s before it touched a mapped rack on its left: the front-left
    # sonars read 0.16-0.24 m, and the map, at a pose estimate 8 cm off, put each surface on
    # an edge of its cone. Checked at the map's points the robot could go on at 0.23 m/s
    # (0.22 m free); on the echoes' own arcs it has 6 cm and stops
    cmd, moving = DriveCommand(0.46, 0.17), (0.15, 0.037)
    ranges = [0.235, 0.157, 0.231, 1.3] + [math.inf] * 4
    expected = (np.array([0.244, 0.177, 0.372, 2.899] + [5.0] * 4),
                np.radians([-15.0, 15.0, 15.0, 15.0, 0.0, 0.0, 0.0, 0.0]))  # fmt: skip
    own = limit_speed(cmd, ranges, FRONT, SpeedLimits(), moving=moving, mapped=expected)
    assert own.zone == "stop" and own.command.v_mps == 0.0 and own.free_m < 0.07
    trusting = SpeedLimits(own_arc_m=0.0)
    mapped = limit_speed(cmd, ranges, FRONT, trusting, moving=moving, mapped=expected)
    assert mapped.zone == "slow" and mapped.command.v_mps > 0.2 and mapped.free_m > 0.2


def test_an_explained_echo_within_the_stopping_distance_keeps_its_own_arc() -> None:
    # sonar 3 (10° left) reads 0.45 m where the map puts a rack's surface on the cone's left
    # edge. A robot at 0.1 m/s (it stops within 0.12 m) is checked at the map's point and
    # goes on slowly; one at 0.45 m/s needs 0.56 m to stop, so the echo is its own arc
    # (anywhere ahead) and the robot, too fast for it, is stopped
    ranges = [math.inf] * 3 + [0.45] + [math.inf] * 4
    expected = (np.array([5.0] * 3 + [0.47] + [5.0] * 4), np.radians([0, 0, 0, 15, 0, 0, 0, 0]))
    lim, cmd = SpeedLimits(), DriveCommand(0.45, 0.0)
    assert lim.stopping_m(0.1) < 0.45 < lim.stopping_m(0.45)
    slow = limit_speed(cmd, ranges, FRONT, lim, moving=(0.1, 0.0), mapped=expected)
    assert slow.zone == "slow" and slow.free_m == pytest.approx(0.45, abs=0.01)
    fast = limit_speed(cmd, ranges, FRONT, lim, moving=(0.45, 0.0), mapped=expected)
    assert fast.zone == "stop" and fast.command.v_mps == 0.0 and fast.free_m < 0.35


def test_stopping_distance_is_the_inverse_of_the_safe_speed() -> None:
    lim = SpeedLimits()
    for v in (0.05, 0.2, 0.45, 0.9):
        assert lim.safe_speed(lim.stopping_m(v)) == pytest.approx(v, rel=1e-9)


def test_reversing_is_capped_blind_and_checked_with_the_rear_ring() -> None:
    back = DriveCommand(-0.4, 0.0)
    blind = limit_speed(back, [math.inf] * 8, FRONT)
    assert math.isclose(blind.command.v_mps, -SpeedLimits().blind_reverse_mps)
    # with all 16 sonars the rear ones see a wall 5 cm behind and stop the robot
    seen = limit_speed(back, ranges_with(11, 0.05, 16), RING)
    assert seen.zone == "stop" and seen.command.v_mps == 0.0


def test_an_obstacle_coming_closer_is_seen_nearer_than_a_still_one() -> None:
    from core.avoidance.approach import ApproachWatch

    still, walker = ApproachWatch(), ApproachWatch()
    for k in range(6):  # the robot drives at 0.3 m/s toward both; the walker comes at 0.4 m/s
        t = 0.1 * k
        seen_still = still.update(t, ranges_with(3, 2.0 - 0.3 * t), FRONT, 0.3)
        seen_walker = walker.update(t, ranges_with(3, 2.0 - 0.7 * t), FRONT, 0.3)
    assert math.isclose(seen_still[3], 2.0 - 0.3 * 0.5, abs_tol=1e-9)
    assert seen_walker[3] < (2.0 - 0.7 * 0.5) - 0.2
