import math

import numpy as np

from core.avoidance.approach import ApproachWatch, static_range_rate
from core.geometry import Pose
from core.robot import P3DX, integrate_arc

FRONT = P3DX.front_sonar_poses


def _range_to(pose: Pose, sonar: tuple[float, float, float], point: tuple[float, float]) -> float:
    """The range from ``sonar`` on a robot at ``pose`` to ``point`` (inf outside a 30° cone)."""
    sx, sy, th = sonar
    ox, oy = pose.transform_point(sx, sy)
    off = math.remainder(math.atan2(point[1] - oy, point[0] - ox) - pose.theta - th, math.tau)
    return math.dist((ox, oy), point) if abs(off) <= math.radians(15.0) else math.inf


def test_the_static_range_rate_is_what_a_world_point_on_the_axis_shows() -> None:
    sonar, v, w, dt = FRONT[5], 0.3, -0.6, 1e-4
    pose = Pose(1.0, 2.0, 0.4)
    sx, sy, th = sonar
    point = pose.transform_point(sx + 1.2 * math.cos(th), sy + 1.2 * math.sin(th))
    after = integrate_arc(pose, v, w, dt)
    ox, oy = after.transform_point(sx, sy)
    rate = (math.dist((ox, oy), point) - 1.2) / dt
    assert math.isclose(rate, static_range_rate(sonar, v, w), abs_tol=1e-3)


def test_a_walker_is_seen_nearer_while_the_robot_turns_and_a_post_is_not() -> None:
    # the robot arcs right at 0.2 m/s and -0.35 rad/s (seed 140's last second before its
    # contact); a post stands where sonar 5 sees it, a walker comes along the same beam at
    # 0.35 m/s; the watch took nothing while the robot turned faster than 0.3 rad/s
    k, pose = 5, Pose(0.0, 0.0, 0.0)
    sx, sy, th = FRONT[k]
    post = pose.transform_point(sx + 1.0 * math.cos(th), sy + 1.0 * math.sin(th))
    still, walker = ApproachWatch(), ApproachWatch()
    for i in range(8):
        t = 0.1 * i
        r_post = _range_to(pose, FRONT[k], post)
        gone = 0.35 * t  # the walker, on the beam, this much nearer than the post would be
        ranges = [math.inf] * len(FRONT)
        seen_still = still.update(t, [*ranges[:k], r_post, *ranges[k + 1 :]], FRONT, 0.2, -0.35)
        seen_walker = walker.update(
            t, [*ranges[:k], r_post - gone, *ranges[k + 1 :]], FRONT, 0.2, -0.35
        )
        pose = integrate_arc(pose, 0.2, -0.35, 0.1)
    assert math.isclose(seen_still[k], r_post, abs_tol=0.01)
    # shortened by the walker's 0.35 m/s times the time to stop from 0.2 m/s (1.32 s)
    assert seen_walker[k] < (r_post - gone) - 0.35
    assert seen_walker[k] > (r_post - gone) - 0.6


def test_a_mapped_wall_swept_by_a_turning_beam_is_not_coming_closer() -> None:
    # turning on the spot beside a wall: the nearest echo in the cone changes fast, as the
    # map predicts; an unexplained echo changing so would read as an approach
    watch = ApproachWatch()
    for i in range(10):
        r = 0.5 / max(math.cos(math.radians(60 - 6 * i)), 0.2)  # the beam turning to the wall
        ranges = [math.inf] * len(FRONT)
        ranges[3] = r
        mapped = np.full(len(FRONT), math.inf)
        mapped[3] = r + 0.01
        seen = watch.update(0.1 * i, ranges, FRONT, 0.0, 1.0, mapped)
        assert seen[3] == r


def test_a_new_surface_in_the_cone_starts_a_new_history() -> None:
    # the echo jumps 0.4 m nearer (a box came into the cone as the robot turned), then stays:
    # a jump is not a speed
    watch = ApproachWatch()
    for i in range(10):
        r = 1.5 if i < 5 else 1.1
        seen = watch.update(0.1 * i, [math.inf, math.inf, math.inf, r], FRONT, 0.0, 0.0)
        assert seen[3] == r


def test_a_fast_walker_is_seen_too() -> None:
    # 1.2 m/s toward a robot driving at 0.3 m/s: 15 cm nearer per reading than the robot's
    # motion explains, more than the jump that starts a new surface (0.10 m) on its own
    watch, r = ApproachWatch(), 2.0
    for i in range(8):
        seen = watch.update(0.1 * i, [math.inf, math.inf, math.inf, r], FRONT, 0.3, 0.0)
        r -= (0.3 * math.cos(FRONT[3][2]) + 1.2) * 0.1
    stop_s = 0.35 + 0.3 / 0.3 + 0.3
    assert math.isclose(seen[3], (r + 0.15) - 1.2 * stop_s, abs_tol=0.02)


def test_a_correction_of_the_estimate_is_not_an_approach() -> None:
    # the robot stands before a mapped wall; the localizer moves its estimate 3 cm a cycle
    # away from it, so the map's predicted range grows while the echo stays
    watch = ApproachWatch()
    for i in range(10):
        mapped = np.full(len(FRONT), math.inf)
        mapped[3] = 1.0 + 0.03 * i
        seen = watch.update(0.1 * i, [math.inf, math.inf, math.inf, 1.0], FRONT, 0.0, 0.0, mapped)
        assert seen[3] == 1.0


def test_an_echo_that_leaves_the_mapped_wall_is_watched_without_a_gap() -> None:
    # a walker steps off a wall toward the still robot at 0.4 m/s: explained by the map for
    # its first 0.2 m (the monitor's explain tolerance), then not; the shortening goes on
    watch, short = ApproachWatch(), []
    for i in range(12):
        r = 1.5 - 0.04 * i
        mapped = np.full(len(FRONT), math.inf)
        mapped[3] = 1.5
        seen = watch.update(0.1 * i, [math.inf, math.inf, math.inf, r], FRONT, 0.0, 0.0, mapped)
        short.append(r - seen[3])
    assert min(short[4:]) > 0.25  # from the fourth reading on: 0.4 m/s × 0.65 s to stop
