import math

import numpy as np
import pytest

from core.errors import GoalOccupied
from core.geometry import Pose
from core.maps import OccupancyGrid
from core.maps.world import Obstacle, World
from core.messages import Observation
from core.mission import run_mission
from core.navigator import Navigator, NavigatorConfig
from core.trajectory import make_shape


def room(size_m: float = 10.0, res: float = 0.05) -> OccupancyGrid:
    n = round(size_m / res)
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return OccupancyGrid.from_array(occ, res)


@pytest.mark.parametrize("planner", ["astar", "hybrid_astar"])
def test_reaches_a_goal_in_an_empty_room(planner: str) -> None:
    result = run_mission(
        room(), Pose(2.0, 2.0, 0.0), Pose(8.0, 7.0, 0.0), NavigatorConfig(planner=planner)
    )
    assert result.reached, result.reason
    assert result.collisions == 0 and result.replans == 0
    assert math.hypot(result.odom_path[-1, 0] - 8.0, result.odom_path[-1, 1] - 7.0) <= 0.15


def test_an_unmapped_box_on_the_way_is_seen_and_driven_around() -> None:
    box = Obstacle(name="box", shape="box", x=5.0, y=5.0, size_m=(0.6, 0.6), height_m=0.5)
    result = run_mission(
        room(),
        Pose(2.0, 5.0, 0.0),
        Pose(8.0, 5.0, 0.0),
        NavigatorConfig(planner="astar"),
        world=World(obstacles=(box,)),
    )
    assert result.reached, result.reason
    assert result.collisions == 0 and result.replans >= 1
    assert result.min_clearance_m > 0.0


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
