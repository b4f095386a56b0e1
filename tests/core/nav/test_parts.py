"""The navigator's parts on their own: checkers, clock rules, avoidance strategies."""

import math

import pytest

from core.control.registry import make_controller
from core.geometry import Pose
from core.messages import DriveCommand, Observation
from core.nav.avoidance import (
    CostmapAvoidance,
    FiltersVelocity,
    ImpedanceAvoidance,
    NoAvoidance,
    make_avoidance,
)
from core.nav.checkers import GoalChecker, ProgressChecker
from core.nav.clock import ClockView, junction_rate, lag_rate, lead_rate
from core.nav.navigator import Navigator, NavigatorConfig
from tests.core.test_navigator import room

GOAL = Pose(5.0, 5.0, 0.0)


def at(x: float, t: float = 0.0, v: float = 0.0) -> Observation:
    return Observation(t, Pose(x, 5.0, 0.0), v_mps=v)


def test_the_goal_checker_wants_the_reference_ended_the_robot_near_and_slow() -> None:
    check = GoalChecker(0.15)
    assert check.arrived(GOAL, at(4.9), reference_ended=True)
    assert not check.arrived(GOAL, at(4.9), reference_ended=False)
    assert not check.arrived(GOAL, at(4.8), reference_ended=True)  # 0.2 m off
    assert not check.arrived(GOAL, at(4.9, v=0.05), reference_ended=True)  # still rolling


def test_the_progress_checker_replans_after_the_window_without_progress() -> None:
    check = ProgressChecker(window_s=15.0, min_m=0.15, settle_s=10.0)
    assert check.check(at(0.0, 0.0), 5.0, 0.0, None, goal=True).kind == "closer"
    assert check.check(at(0.0, 15.0), 5.0, 0.0, None, goal=True).kind == "going"
    stalled = check.check(at(0.0, 15.2), 5.0, 0.0, None, goal=True)
    assert stalled.kind == "stalled" and stalled.reason == "no progress for 15 s"
    check.pause(30.0)  # a lost spell: left out of the window
    assert check.check(at(0.0, 40.0), 5.0, 0.0, None, goal=True).kind == "going"


def test_the_progress_checker_ends_a_reference_that_stops_off_the_goal() -> None:
    check = ProgressChecker(window_s=15.0, min_m=0.15, settle_s=10.0)
    check.check(at(0.0, 0.0), 1.0, 0.0, None, goal=True)
    assert check.check(at(0.0, 1.0), 1.0, 0.0, 0.5, goal=True).kind == "going"
    ended = check.check(at(0.0, 1.6), 1.0, 0.0, 0.5, goal=True)  # at rest 1.1 s after the end
    assert ended.kind == "ended" and ended.reason == "ended 1.00 m from the goal"


def test_the_clock_holds_as_the_robot_lags_and_turns() -> None:
    assert lag_rate(ClockView(0.0, behind_m=0.1, turn_rad=0.0), 0.35) == 1.0
    assert math.isclose(lag_rate(ClockView(0.0, behind_m=0.2625, turn_rad=0.0), 0.35), 0.5)
    assert lag_rate(ClockView(0.0, behind_m=0.35, turn_rad=0.0), 0.35) == 0.0
    assert math.isclose(lag_rate(ClockView(0.0, behind_m=0.0, turn_rad=0.6), 0.35), 0.5)
    assert lag_rate(ClockView(0.5), 0.35) == 0.0  # no path: the error counts
    assert lead_rate(ClockView(0.0, ahead_m=0.5), 0.5) == 1.0
    assert math.isclose(lead_rate(ClockView(0.0, ahead_m=0.75), 0.5), 0.5)
    assert lead_rate(ClockView(0.0, ahead_m=9.0), math.inf) == 1.0
    assert junction_rate(9.5, 10.0) == 0.5 and junction_rate(10.5, 10.0) == 0.0


@pytest.mark.parametrize(
    ("avoid", "kind", "replans"),
    [("costmap", CostmapAvoidance, True), ("impedance", ImpedanceAvoidance, False),
     ("none", NoAvoidance, False)],
)  # fmt: skip
def test_the_strategy_is_the_one_the_config_names(avoid: str, kind: type, replans: bool) -> None:
    nav = Navigator(room(), config=NavigatorConfig(avoid=avoid))  # type: ignore[arg-type]
    assert isinstance(nav.avoidance, kind) and nav.avoidance.replans_when_blocked is replans
    request = nav.plan_request(Pose(2.0, 2.0, 0.0), Pose(8.0, 8.0, 0.0))
    assert len(request.fallback_grids) == (2 if replans else 0)


def test_impedance_plans_at_its_own_pace() -> None:
    cfg = NavigatorConfig(avoid="impedance", max_speed_mps=0.5, impedance_max_speed_mps=0.25)
    strategy = make_avoidance(cfg, room(), Navigator(room()).layer, Navigator(room()).model)
    assert strategy.max_speed_mps == 0.25


@pytest.mark.parametrize(("controller", "inside"), [("pid", True), ("kanayama", False)])
def test_impedance_acts_inside_a_controller_that_takes_a_velocity_filter(
    controller: str, inside: bool
) -> None:
    nav = Navigator(room(), config=NavigatorConfig(controller=controller, avoid="impedance"))
    nav.go_to(Pose(2.0, 5.0, 0.0), Pose(8.0, 5.0, 0.0))
    assert isinstance(nav.controller, FiltersVelocity) is inside
    if inside:
        assert nav.controller.velocity_filter is not None  # type: ignore[union-attr]
    assert isinstance(make_controller("pid"), FiltersVelocity)


def test_no_avoidance_passes_the_command_through() -> None:
    nav = Navigator(room(), config=NavigatorConfig(avoid="none"))
    cmd = DriveCommand(0.4, 0.1)
    out, zone = nav.avoidance.filter(cmd, at(2.0), (0.3,) * 8, nav.sonar_poses(8))
    assert out == cmd and zone == "clear"
