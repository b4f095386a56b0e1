"""One episode loop: mission and BARN give what their own loops gave (ideal plant, fixed seed)."""

import math
from pathlib import Path

import numpy as np
import pytest

from core.geometry import Pose
from core.maps import load_map, load_world
from core.maps.grid import OccupancyGrid
from core.maps.world import Obstacle, World
from core.nav.navigator import NavigatorConfig
from core.robot import P3DX
from core.scenarios.barn import load_course, run_course
from core.scenarios.episode import (
    EpisodeSetup,
    StepView,
    Stop,
    default_time_limit_s,
    run_episode,
    true_floor_duration_s,
)
from core.scenarios.mission import run_mission
from core.scenarios.missions import random_mission

ROOT = Path(__file__).resolve().parents[3]

#: What core/mission.py's and core/barn.py's own loops gave before the episode loop, measured
#: at commit 338e798: (time_s, path_m, replans, end x, y) and BARN (time_s, end x, y). The two
#: missions were re-measured at d368f67, when the navigator learnt to turn to the goal's
#: heading before it arrives (a few seconds more, the end a few millimetres over). Mission 3
#: and BARN were re-measured at 635b717, when the collision monitor began to take an echo the
#: map explains at its own range where that is nearer (mission 3's path 0.4 mm shorter; BARN
#: world 12 0.1 s sooner, world 0 0.6 s later, both still reached without a contact). Mission
#: 3 and BARN world 12 again in session 6, when an echo nearer than 0.3 m, or than the stopping
#: distance for a sonar facing the way the robot moves, began to keep its own arc where the
#: map explains it (mission 3 2.5 s later, its path 0.32 m longer, no replan; world 12 0.1 s
#: sooner; both ends within 2.3 cm of before). The courtyard, mission 3 and BARN world 0 again
#: in session 14 (81c18b8), when a robot blind behind stopped backing over ground it had not
#: swept: it no longer backs while it turns at the start (the courtyard 5.9 s sooner, its path
#: 0.21 m shorter; mission 3's path 1 mm longer; world 0 0.1 s sooner; every end within 2 cm of
#: before, still reached, no contact). All four again in session 15, when one sonar's repeated
#: looks from one place stopped piling its whole arc up to certainty and the collision monitor
#: began to see an echo's approach while the robot turns (the courtyard 6.6 s later, its path
#: 0.14 m longer; mission 3 4.3 s sooner, its path 0.33 m shorter; BARN world 12 1.4 s sooner,
#: world 0 1.6 s sooner; every end within 2 cm of before, still reached, no contact). All four
#: again in session 20, when sharp polyline corners began to be driven round on an arc that
#: keeps the plan's clearance instead of being turned on the spot (the courtyard 11.4 s
#: sooner, its path 0.47 m shorter; mission 3 2.9 s sooner; BARN world 12 4.7 s sooner, world
#: 0 2.8 s sooner; every end within 2 cm of before, still reached, no contact).
BEFORE_COURTYARD_ASTAR = (35.6, 8.76197, 4, 7.874965331851639, 2.9744303221680655)
BEFORE_MISSION_3 = (28.1, 9.8209, 0, 9.175219551432207, 2.0754762279005288)
BEFORE_BARN = {12: (22.2, -2.0215670595198483, 12.065380541674276),
               0: (46.6, -2.224188620771935, 12.036093975645986)}  # fmt: skip


def test_courtyard_mission_is_the_one_the_old_loop_drove() -> None:
    grid = load_map(ROOT / "maps" / "courtyard.yaml")
    world = load_world(ROOT / "maps" / "courtyard.world.yaml")
    r = run_mission(grid, Pose(*grid.stations["home"]), Pose(*grid.stations["goal"]),
                    NavigatorConfig(planner="astar"), world=world, seed=1)  # fmt: skip
    t, length, replans, x, y = BEFORE_COURTYARD_ASTAR
    assert r.time_s == pytest.approx(t, abs=1e-6) and r.replans == replans
    assert r.path_length_m == pytest.approx(length, abs=1e-4)
    assert r.true_path[-1, 0] == pytest.approx(x, abs=1e-9)
    assert r.true_path[-1, 1] == pytest.approx(y, abs=1e-9)
    assert r.nav_status == "arrived" and r.true_error_m <= 0.15


def test_random_mission_is_the_one_the_old_loop_drove() -> None:
    m = random_mission(3)
    r = run_mission(m.grid, m.start, m.goal, NavigatorConfig(planner="astar"), world=m.world,
                    seed=3)  # fmt: skip
    t, length, replans, x, y = BEFORE_MISSION_3
    assert r.time_s == pytest.approx(t, abs=1e-6) and r.replans == replans
    assert r.path_length_m == pytest.approx(length, abs=1e-4)
    assert (r.true_path[-1, 0], r.true_path[-1, 1]) == pytest.approx((x, y), abs=1e-9)


@pytest.mark.parametrize("world", [12, 0])
def test_barn_run_is_the_one_the_old_loop_drove(world: int) -> None:
    run = run_course(load_course(ROOT / "bench" / "data" / "barn", world), "mapped", seed=1)
    t, x, y = BEFORE_BARN[world]
    assert run.success and not run.collided and run.time_s == pytest.approx(t, abs=1e-6)
    assert (run.true_path[-1, 0], run.true_path[-1, 1]) == pytest.approx((x, y), abs=1e-9)
    assert run.true_error_m <= 1.0  # the challenge's success radius, on the truth


def test_observer_sees_every_cycle_and_can_stop_the_episode() -> None:
    grid = load_map(ROOT / "maps" / "courtyard.yaml")
    seen: list[float] = []

    def stop_at_5_s(view: StepView) -> Stop | None:
        seen.append(view.t_s)
        return Stop(False, "stopped by the test") if view.t_s >= 5.0 - 1e-9 else None

    setup = EpisodeSetup(grid, Pose(1.0, 3.05, 0.0), (Pose(6.0, 3.05, math.nan),), seed=1)
    ep = run_episode(setup, observer=stop_at_5_s)
    assert ep.stop == Stop(False, "stopped by the test")
    assert len(seen) == len(ep.t_s) == 49  # cycles at 0.2 … 5.0 s (the first is before planning)
    assert ep.legs[0].verdict.reason == "stopped by the test" and not ep.legs[0].verdict.reached


def test_two_goals_are_one_drive_with_odometry_never_reset() -> None:
    grid = load_map(ROOT / "maps" / "courtyard.yaml")
    goals = (Pose(4.0, 3.05, math.nan), Pose(1.0, 3.05, math.nan))
    config = NavigatorConfig(planner="astar")
    ep = run_episode(EpisodeSetup(grid, Pose(1.0, 3.05, 0.0), goals, config=config, seed=1))
    assert [leg.verdict.reached for leg in ep.legs] == [True, True]
    assert ep.legs[1].t_start_s == ep.legs[0].t_end_s  # the second leg starts where the first ended
    assert ep.distance_m[-1] == pytest.approx(6.0, abs=0.3)  # 3 m out, 3 m back
    steps = np.hypot(np.diff(ep.odom_path[:, 0]), np.diff(ep.odom_path[:, 1]))
    assert steps.max() < 0.06  # one chain: no jump at the second goal (0.5 m/s × 0.1 s)
    assert ep.collisions == 0


def _two_doors() -> tuple[OccupancyGrid, World, Pose, Pose]:
    """Two rooms joined by a door in the middle and one at the top; an unmapped box closes
    the middle door (the map does not show it)."""
    res = 0.05
    occ = np.zeros((round(4.0 / res), round(6.0 / res)), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    wall = round(3.0 / res)
    occ[:, wall - 2 : wall + 2] = True
    occ[round(1.55 / res) : round(2.45 / res), wall - 2 : wall + 2] = False  # middle door
    occ[round(3.0 / res) : round(3.9 / res), wall - 2 : wall + 2] = False  # top door
    box = Obstacle("box in the door", "box", 3.0, 2.0, height_m=0.5, size_m=(0.4, 1.0))
    start, goal = Pose(1.0, 2.0, 0.0), Pose(5.0, 2.0, 0.0)
    return OccupancyGrid.from_array(occ, res), World((box,)), start, goal


def test_the_time_limit_counts_the_way_the_true_floor_leaves() -> None:
    # the first plan goes through the middle door, which an unmapped box closes: a robot
    # that knew the box would go round by the top door, and the limit is three times that
    grid, world, start, goal = _two_doors()
    config = NavigatorConfig(planner="astar")
    on_map = true_floor_duration_s(grid, P3DX, config, start, goal)
    on_truth = true_floor_duration_s(world.rasterise(grid), P3DX, config, start, goal)
    assert on_map is not None and on_truth is not None
    assert on_truth > on_map + 5.0  # about 3 m more at under 0.5 m/s
    # the episode's limit is 3 x the longer (the true floor's) plus a minute
    setup = EpisodeSetup(grid, start, (goal,), config=config, world=world, seed=1)
    leg = run_episode(setup).legs[0]
    assert leg.time_limit_s == pytest.approx(default_time_limit_s(on_truth), rel=1e-9)
    assert leg.time_limit_s > default_time_limit_s(on_map) + 15.0
    # with both doors closed the true floor leaves no way: the limit keeps the first plan's
    closed = World(world.obstacles + (Obstacle("top", "box", 3.0, 3.45, height_m=0.5,
                                               size_m=(0.4, 1.0)),))  # fmt: skip
    assert true_floor_duration_s(closed.rasterise(grid), P3DX, config, start, goal) is None
