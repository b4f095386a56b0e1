"""Arriving at a station: position and heading, judged on the simulator's true pose."""

import math

import pytest

from core.geometry import Pose, angle_diff
from core.localization.registry import make_localizer
from core.messages import DriveCommand, Observation
from core.nav.arrival import LOCALIZATION_WAIT_S, TurnLaw
from core.nav.checkers import GoalChecker
from core.nav.navigator import Navigator, NavigatorConfig
from core.robot import P3DX
from core.scenarios.mission import run_mission
from core.sim.plant import plant_profile
from core.sim.robot import MapWorld, SimulatedRobot
from tests.core.nav.test_localization import ScriptedLocalizer
from tests.core.test_navigator import room

START = Pose(2.0, 5.0, 0.0)
STATION_RAD = math.radians(10.0)  # the station tolerance the runners judge with (issue 11)

#: The robot drives east (heading 0) onto the goal: each heading asks for a different turn.
HEADINGS = {
    "ahead": 0.0,
    "left": math.pi / 2,
    "right back": -3 * math.pi / 4,
    "behind": math.pi,
}


def drive_to(
    goal: Pose, localizer: ScriptedLocalizer | None = None, steps: int = 600
) -> tuple[Navigator, SimulatedRobot, list[DriveCommand]]:
    """Drive from START to ``goal`` on the ideal plant until the mission ends."""
    grid = room()
    robot = SimulatedRobot(MapWorld(grid, None), start=START, seed=1)
    nav = Navigator(grid, config=NavigatorConfig(planner="astar"), localizer=localizer)
    nav.go_to(START, goal)
    obs, commands = robot.step(DriveCommand()), []
    for _ in range(steps):
        if nav.status != "moving":
            break
        commands.append(nav.step(obs))
        obs = robot.step(commands[-1])
    return nav, robot, commands


@pytest.mark.parametrize("heading", list(HEADINGS), ids=list(HEADINGS))
def test_the_robot_ends_on_the_goal_heading_on_the_ideal_plant(heading: str) -> None:
    goal = Pose(8.0, 5.0, HEADINGS[heading])
    result = run_mission(room(), START, goal, NavigatorConfig(planner="astar"))
    assert result.reached, result.reason
    assert result.true_error_m <= 0.08
    assert result.true_heading_error_rad <= math.radians(5.0)
    assert result.collisions == 0 and result.replans == 0


@pytest.mark.parametrize("heading", ["left", "behind"])
def test_on_the_drifting_plant_with_mcl_the_truth_is_within_the_station(heading: str) -> None:
    grid, goal = room(), Pose(8.0, 5.0, HEADINGS[heading])
    mcl = make_localizer("mcl", grid, P3DX, START, seed=2)
    plant = plant_profile("uncalibrated")
    result = run_mission(grid, START, goal, NavigatorConfig(planner="astar"), plant=plant,
                         seed=2, localizer=mcl)  # fmt: skip
    assert result.reached, result.reason
    assert result.true_error_m <= 0.15 and result.true_heading_error_rad <= STATION_RAD


def test_a_free_heading_goal_is_reached_without_a_final_turn() -> None:
    nav, robot, commands = drive_to(Pose(8.0, 7.0, math.nan))
    assert nav.status == "arrived", nav.reason
    # the path runs north-east to the goal: the robot ends facing the way it came
    assert abs(angle_diff(robot.true_pose.theta, math.atan2(2.0, 6.0))) < math.radians(3.0)
    # (a goal heading of 0 would turn it 18° at up to 1 rad/s)
    assert max(abs(cmd.omega_radps) for cmd in commands[-20:]) < 0.05
    assert "heading" not in nav.drain_events()[-1].detail


def test_the_final_turn_is_on_the_spot_and_the_robot_stands_still_on_arrival() -> None:
    goal = Pose(8.0, 5.0, math.pi)
    nav, robot, commands = drive_to(goal)
    assert nav.status == "arrived", nav.reason
    turn = [cmd for cmd in commands if cmd.omega_radps != 0.0 and cmd.v_mps == 0.0]
    assert len(turn) >= 20  # about 180° at ≤ 1 rad/s: seconds of turning on the spot
    assert max(abs(cmd.omega_radps) for cmd in turn) <= 1.0 + 1e-9
    assert commands[-1] == DriveCommand()
    assert abs(angle_diff(robot.true_pose.theta, math.pi)) <= math.radians(5.0)
    assert math.hypot(robot.true_pose.x - goal.x, robot.true_pose.y - goal.y) <= 0.08


def test_no_arrival_on_an_uncertain_pose_until_the_bounded_wait_is_over() -> None:
    nav, robot, commands = drive_to(
        Pose(8.0, 5.0, 0.0), ScriptedLocalizer(uncertain_calls=range(0, 10_000))
    )
    assert nav.status == "arrived"
    assert nav.reason.startswith("arrived with localization uncertain")
    # it stood still at the goal for the wait: the last commands are all rest
    still = round(LOCALIZATION_WAIT_S / 0.1)
    assert all(abs(cmd.v_mps) < 1e-3 and abs(cmd.omega_radps) < 0.02 for cmd in commands[-still:])


def test_an_uncertain_spell_at_the_goal_ends_in_a_clean_arrival_once_localized() -> None:
    # uncertain from the start until a while after the robot stands at the goal (about 17 s)
    nav, _, commands = drive_to(
        Pose(8.0, 5.0, 0.0), ScriptedLocalizer(uncertain_calls=range(0, 180))
    )
    assert nav.status == "arrived" and nav.reason == ""
    assert len(commands) >= 180


def test_the_goal_checker_asks_for_the_heading_unless_it_is_free() -> None:
    check = GoalChecker(0.08, math.radians(5.0))
    here = Observation(0.0, Pose(4.95, 5.0, math.radians(4.0)))
    assert check.arrived(Pose(5.0, 5.0, 0.0), here, reference_ended=True)
    assert not check.arrived(Pose(5.0, 5.0, math.radians(-2.0)), here, reference_ended=True)
    assert check.arrived(Pose(5.0, 5.0, math.nan), here, reference_ended=True)
    turning = Observation(0.0, Pose(4.95, 5.0, 0.0), omega_radps=0.1)
    assert not check.arrived(Pose(5.0, 5.0, 0.0), turning, reference_ended=True)
    assert check.in_position(Pose(5.0, 5.0, 0.0), turning, reference_ended=True)


def test_the_turn_law_stays_within_the_rotational_limits() -> None:
    law = TurnLaw.for_robot(P3DX)
    accel = 0.8 * P3DX.rot_accel_radps2
    rate, rates = 0.0, []
    for _ in range(10):  # from rest toward a half turn: the rate ramps at the limit
        rate = law.rate_radps(math.pi, rate, 0.1)
        rates.append(rate)
    assert math.isclose(rates[0], accel * 0.1, rel_tol=1e-9)
    assert max(rates) == pytest.approx(1.0)
    # near the goal heading the law asks only what the robot can stop from, and turns back
    # for an overshoot
    assert law.rate_radps(math.radians(2.0), 0.0, 0.1) == pytest.approx(math.radians(2.0))
    assert law.rate_radps(-0.5, 0.2, 0.1) < 0.2
