"""A lost robot turns slowly on the spot for its sonars to show the filter more of the map,
once per lost spell, then waits; relocalized meanwhile, it resumes its goal."""

import math

import pytest

from core.avoidance.monitor import SpeedLimits
from core.geometry import Pose, angle_diff
from core.messages import DriveCommand, Observation
from core.nav.lost import DONE_RAD, LOST_TURN_RATE_RADPS, LostTurn
from core.nav.navigator import NavigatorConfig
from core.robot import P3DX
from tests.core.nav.test_localization import GOAL, ScriptedLocalizer, drive, setup

#: Cycles of the drive before the localizer loses the robot (it cruises by then).
LOST_AT = 30


def turned_true_rad(poses: list[Pose]) -> float:
    """Total turn (rad, summed magnitude) of a sequence of true poses."""
    return sum(abs(angle_diff(b.theta, a.theta)) for a, b in zip(poses, poses[1:], strict=False))


def drive_lost(steps: int) -> tuple[list[DriveCommand], list[Pose], list[str]]:
    """A mission whose localizer loses the robot at ``LOST_AT`` for good: the commands and
    true poses from then on, and the events' details."""
    nav, robot = setup(ScriptedLocalizer(lost_calls=range(LOST_AT, 10**9)))
    drive(nav, robot, LOST_AT)
    nav.drain_events()
    commands, poses, obs = [], [robot.true_pose], robot.step(DriveCommand())
    for _ in range(steps):
        commands.append(nav.step(obs))
        obs = robot.step(commands[-1])
        poses.append(robot.true_pose)
    assert nav.status == "moving" and nav.state().zone == "lost"  # its mission waits
    return commands, poses, [f"{e.kind}: {e.detail}" for e in nav.drain_events()]


def test_a_lost_robot_turns_once_on_the_spot_then_stops_and_says_so() -> None:
    commands, poses, events = drive_lost(500)  # 50 s: a turn takes about 20 s
    turned = turned_true_rad(poses)
    # one full turn on the odometry: the uncalibrated-free sim plant turns it within a few deg;
    # the robot stops from cruise first (no turn while it runs on) and overshoots by little
    assert math.radians(350) <= turned <= math.radians(375), math.degrees(turned)
    # the turn is at most the lost rate, and it moves (brakes from cruise) only a little
    assert max(abs(c.omega_radps) for c in commands) <= LOST_TURN_RATE_RADPS + 1e-9
    assert all(c.v_mps == 0.0 for c in commands)
    # it brakes from cruise before it turns (0.5 m/s, 0.3 m/s², the lag: about 0.6 m), then
    # turns on the spot: within a few cm of where it stopped
    first_turn = next(k for k, c in enumerate(commands) if c.omega_radps != 0.0)
    stopped = poses[first_turn]
    braked = math.dist((poses[0].x, poses[0].y), (stopped.x, stopped.y))
    turning = max(math.dist((p.x, p.y), (stopped.x, stopped.y)) for p in poses[first_turn:])
    assert turning <= 0.03, turning
    assert braked <= 0.8, braked
    # then it rests: the last 20 s are zero commands
    assert all(c == DriveCommand() for c in commands[-200:])
    assert len(events) == 2
    assert events[0].startswith("lost: localization lost") and "turning on the spot" in events[0]
    assert events[1].startswith("lost: not localized after turning") and "operator" in events[1]


def test_a_robot_relocalized_during_its_turn_resumes_its_goal() -> None:
    # lost for 9 s: it brakes (about 2 s) and turns a while
    nav, robot = setup(ScriptedLocalizer(lost_calls=range(LOST_AT, LOST_AT + 90)))
    commands = drive(nav, robot, LOST_AT + 91)
    assert any(abs(c.omega_radps) > 0.5 * LOST_TURN_RATE_RADPS for c in commands[LOST_AT:])
    kinds = [e.kind for e in nav.drain_events()]
    assert kinds[-3:] == ["lost", "relocalized", "replanned"]  # no "not localized": it was found
    assert nav.lost_turn is None
    drive(nav, robot, 500)
    assert nav.status == "arrived", nav.reason
    assert math.hypot(robot.true_pose.x - GOAL.x, robot.true_pose.y - GOAL.y) <= 0.15


def test_without_a_mission_a_lost_robot_does_not_turn() -> None:
    nav, robot = setup(ScriptedLocalizer(lost_calls=range(LOST_AT, 10**9)))
    nav.cancel()
    commands = drive(nav, robot, 100)
    assert all(c == DriveCommand() for c in commands)
    assert nav.lost_turn is None


def odom(t_s: float, theta: float, ranges: tuple[float, ...] = ()) -> Observation:
    return Observation(t_s, Pose(1.0, 1.0, theta), sonar_ranges_m=ranges)


def test_an_echo_touching_the_footprint_holds_the_turn_and_a_clear_one_lets_it_go() -> None:
    sonar = P3DX.front_sonar_poses
    turn = LostTurn(P3DX, odom(0.0, 0.0), SpeedLimits())
    theta, rate = 0.0, 0.0
    for k in range(1, 30):  # 3 s of turning: up to the rate cap
        step = turn.step(odom(0.1 * k, theta), sonar, 0.1)
        rate = step.command.omega_radps
        theta += 0.1 * rate
    assert step.kind == "turning" and math.isclose(rate, LOST_TURN_RATE_RADPS, rel_tol=1e-9)
    touched = tuple(0.02 if k == 3 else math.inf for k in range(len(sonar)))
    held = [turn.step(odom(3.0 + 0.1 * k, theta, touched), sonar, 0.1) for k in range(1, 20)]
    assert all(s.kind == "held" for s in held) and held[-1].command.omega_radps == 0.0
    clear = tuple(1.0 for _ in sonar)
    assert turn.step(odom(5.0, theta, clear), sonar, 0.1).kind == "turning"


def test_the_turn_ends_within_its_bound_from_the_odometric_heading() -> None:
    turn = LostTurn(P3DX, odom(0.0, 0.0), SpeedLimits(), total_rad=math.pi)
    theta, t = 0.0, 0.0
    for _ in range(400):
        t += 0.1
        step = turn.step(odom(t, theta), (), 0.1)
        if step.kind == "done":
            break
        theta += 0.1 * step.command.omega_radps  # an ideal drive, no lag
    assert step.kind == "done" and step.command == DriveCommand()
    assert math.pi - DONE_RAD <= turn.turned_rad <= math.pi + 1e-9


@pytest.mark.parametrize(("name", "value"), [("lost_turn_rad", -1.0), ("lost_turn_rad", math.inf),
                                             ("lost_turn_rate_radps", 0.0)])  # fmt: skip
def test_bad_lost_turn_settings_are_refused_with_their_bounds(name: str, value: float) -> None:
    with pytest.raises(ValueError, match=name):
        NavigatorConfig(**{name: value})  # type: ignore[arg-type]
