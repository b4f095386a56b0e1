import math
from dataclasses import replace

import numpy as np
import pytest

from core.errors import GoalOccupied
from core.geometry import Pose
from core.localization import make_localizer
from core.maps import OccupancyGrid
from core.maps.world import Obstacle, World
from core.messages import DriveCommand, Observation
from core.nav.config import MAX_REPLANS
from core.nav.navigator import Navigator, NavigatorConfig, compute_plan
from core.robot import P3DX
from core.scenarios.mission import run_mission
from core.scenarios.missions import random_mission
from core.sim.plant import plant_profile
from core.sim.robot import MapWorld, SimulatedRobot
from core.trajectory import make_shape


def room(size_m: float = 10.0, res: float = 0.05) -> OccupancyGrid:
    n = round(size_m / res)
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return OccupancyGrid.from_array(occ, res)


BOX = Obstacle(name="box", shape="box", x=5.0, y=5.0, size_m=(0.6, 0.6), height_m=0.5)


@pytest.mark.parametrize("planner", ["astar", "hybrid_astar"])
def test_reaches_a_goal_in_an_empty_room(planner: str) -> None:
    result = run_mission(
        room(), Pose(2.0, 2.0, 0.0), Pose(8.0, 7.0, 0.0), NavigatorConfig(planner=planner)
    )
    assert result.reached, result.reason
    assert result.collisions == 0 and result.replans == 0
    assert math.hypot(result.odom_path[-1, 0] - 8.0, result.odom_path[-1, 1] - 7.0) <= 0.15


def test_an_unmapped_box_on_the_way_is_seen_and_driven_around_without_stopping() -> None:
    result = run_mission(
        room(),
        Pose(2.0, 5.0, 0.0),
        Pose(8.0, 5.0, 0.0),
        NavigatorConfig(planner="astar"),
        world=World(obstacles=(BOX,)),
    )
    assert result.reached, result.reason
    assert result.collisions == 0 and 1 <= result.replans <= 3
    assert result.min_clearance_m > 0.05
    # the detour is spliced onto the path being driven: no stop when the replan comes
    t_replan = next(t for t, kind, _ in result.events if kind == "replanned")
    k = round(t_replan / 0.1)
    speeds = np.hypot(*np.diff(result.true_path[k - 1 : k + 6, :2], axis=0).T) / 0.1
    assert speeds.min() > 0.2


def test_walled_in_goal_fails_with_the_reason() -> None:
    walls = tuple(
        Obstacle(name=f"w{i}", shape="box", x=x, y=y, size_m=size, height_m=0.6)
        for i, (x, y, size) in enumerate(
            [(7.0, 5.0, (0.2, 2.2)), (9.0, 5.0, (0.2, 2.2)), (8.0, 6.0, (2.2, 0.2)),
             (8.0, 4.0, (2.2, 0.2))]
        )
    )  # fmt: skip
    result = run_mission(
        room(),
        Pose(2.0, 5.0, 0.0),
        Pose(8.0, 5.0, 0.0),
        NavigatorConfig(planner="astar", max_replans=3),
        world=World(obstacles=walls),
        time_limit_s=120.0,
    )
    assert not result.reached and result.collisions == 0
    assert result.reason.startswith("no way to the goal") and result.time_s < 120.0


def test_a_detour_that_replans_eight_times_in_a_row_still_reaches() -> None:
    # mission 443 (rooms, the bench's drifting plant and sonar localization): unmapped boxes
    # narrow the way, and the robot replans eight times in a row while the straight-line
    # distance to the goal does not shrink, then gets through and arrives at 83.8 s (since
    # session 20's rounded corners; mission 701, this test's before, needed ten then and now
    # six). Allowed seven in a row, the same mission fails with "no way to the goal".
    m = random_mission(443)
    cfg = NavigatorConfig(planner="astar")
    assert cfg.max_replans == MAX_REPLANS >= 8
    for allowed, reached in ((MAX_REPLANS, True), (7, False)):
        r = run_mission(m.grid, m.start, m.goal, replace(cfg, max_replans=allowed), world=m.world,
                        seed=443, plant=plant_profile("uncalibrated"),
                        localizer=make_localizer("mcl", m.grid, P3DX, m.start, 443))  # fmt: skip
        assert r.reached is reached and r.collisions == 0, (allowed, r.reason)
        if reached:
            assert r.replans >= 8
        else:
            assert r.reason.startswith("no way to the goal: 7 replans without getting closer")


def test_a_goal_inside_an_obstacle_is_refused_with_the_planner_error() -> None:
    nav = Navigator(room())
    with pytest.raises(GoalOccupied):
        nav.go_to(Pose(2.0, 2.0, 0.0), Pose(0.02, 5.0, 0.0))


def test_cancel_stops_the_robot_and_reports_it() -> None:
    nav = Navigator(room())
    nav.go_to(Pose(2.0, 2.0, 0.0), Pose(8.0, 8.0, 0.0))
    nav.step(Observation(0.0, Pose(2.0, 2.0, 0.0)))
    nav.cancel()
    cmd = nav.step(Observation(0.1, Pose(2.0, 2.0, 0.0)))
    assert (cmd.v_mps, cmd.omega_radps) == (0.0, 0.0)
    assert nav.state().status == "cancelled"
    assert [e.kind for e in nav.drain_events()] == ["planned", "cancelled"]


def test_a_formula_trajectory_is_anchored_at_the_robot() -> None:
    nav = Navigator(room())
    nav.follow(make_shape("circle", 40.0, radius_m=1.0), Pose(5.0, 4.0, math.pi / 2), avoid="none")
    assert nav.reference is not None
    mid = nav.reference.sample(20.0)  # half way round: the far side of the circle
    assert math.isclose(mid.x_m, 3.0, abs_tol=1e-9) and math.isclose(mid.y_m, 4.0, abs_tol=1e-9)


def test_deferred_replanning_round_trip_keeps_driving_toward_the_junction() -> None:
    grid, start, goal = room(), Pose(2.0, 5.0, 0.0), Pose(8.0, 5.0, 0.0)
    robot = SimulatedRobot(MapWorld(grid, World(obstacles=(BOX,))), start=start, seed=1)
    nav = Navigator(grid, config=NavigatorConfig(planner="astar", replan="deferred"))
    nav.start_goal(goal, start)
    obs = robot.step(DriveCommand())
    requests, moving_while_planning, waited = 0, [], 0
    while obs.t_s < 90.0 and nav.status in ("moving", "planning"):
        cmd = nav.step(obs)
        if nav.pending is not None:
            if nav.reference is not None:
                moving_while_planning.append(cmd.v_mps)
            waited += 1
            if waited == 3:  # the worker thread answers three cycles later
                request, waited = nav.pending, 0
                requests += 1
                nav.accept_plan(compute_plan(request), request.start)
        obs = robot.step(cmd)
    assert nav.status == "arrived", nav.reason
    assert requests >= 2 and robot.collisions.count == 0
    assert max(moving_while_planning) > 0.1  # it drove on while the replan was computed


def _ranges_left_front(value: float) -> tuple[float, ...]:
    r = [math.inf] * 8
    r[2] = value  # sonar 2 looks 30° to the left
    return tuple(r)


@pytest.mark.parametrize("controller", ["pid", "kanayama"])
def test_impedance_turns_away_from_an_obstacle_ahead_left(controller: str) -> None:
    nav = Navigator(room(), config=NavigatorConfig(planner="astar", controller=controller))
    start = Pose(2.0, 5.0, 0.0)
    nav.go_to(start, Pose(8.0, 5.0, 0.0), avoid="impedance")
    t = 0.0
    for _ in range(30):  # get under way on the straight path
        nav.step(Observation(t, start, v_mps=0.2))
        t += 0.1
    clear = nav.step(Observation(t, start, v_mps=0.2))
    near = nav.step(Observation(t + 0.1, start, v_mps=0.2, sonar_ranges_m=_ranges_left_front(0.5)))
    assert nav.zone in ("deflect", "slow")
    assert near.omega_radps < clear.omega_radps - 0.2  # turns right, away from it
    assert near.v_mps < clear.v_mps
