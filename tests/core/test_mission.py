import math
from pathlib import Path

import pytest

from core.geometry import Pose
from core.maps import load_map, load_world
from core.nav.navigator import NavigatorConfig
from core.scenarios.judge import StationTolerance
from core.scenarios.mission import run_mission

MAPS = Path(__file__).resolve().parents[2] / "maps"
SUMMARY_KEYS = [
    "reached", "reason", "time_s", "path_length_m", "collisions", "min_clearance_m",
    "max_track_error_m", "replans", "true_error_m", "true_heading_error_rad",
    "localization_error_m", "max_localization_error_m", "settle_error_m", "lost_s",
]  # fmt: skip
#: Position only: the navigator does not turn to a goal's heading (yet), and this test is
#: about getting there past the unmapped obstacles.
POSITION_ONLY = StationTolerance(theta_rad=math.pi)


@pytest.mark.parametrize("planner", ["astar", "rrt", "rrtstar", "hybrid_astar"])
def test_courtyard_every_planner_reaches_the_goal_with_costmap_and_no_collision(
    planner: str,
) -> None:
    grid = load_map(MAPS / "courtyard.yaml")
    world = load_world(MAPS / "courtyard.world.yaml")
    options = {"seed": 1} if planner.startswith("rrt") else {}
    result = run_mission(
        grid,
        Pose(*grid.stations["home"]),
        Pose(*grid.stations["goal"]),
        NavigatorConfig(planner=planner, planner_options=options),
        world=world,
        seed=1,
        tolerance=POSITION_ONLY,
    )
    summary = result.summary()
    assert list(summary) == SUMMARY_KEYS
    assert summary["reached"] and summary["reason"] == ""
    assert summary["true_error_m"] <= 0.15 and summary["localization_error_m"] < 0.01  # ideal
    assert summary["collisions"] == 0 and summary["min_clearance_m"] > 0.0
    # the three unmapped obstacles stand on the straight line: at least one replan, not many
    assert 1 <= summary["replans"] <= 6
    assert summary["path_length_m"] > 7.5  # the goal is 7.52 m away in a straight line
    assert len(result.plans) == summary["replans"] + 1 and len(result.sonar_hits) > 100
