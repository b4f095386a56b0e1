"""``bench shift``: consecutive legs between the warehouse stations, judged on the truth."""

from pathlib import Path

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.maps import load_map
from core.scenarios.shift import run_shift, shift_goals

WAREHOUSE = Path(__file__).resolve().parents[3] / "maps" / "warehouse.yaml"
SHIFT_KEYS = [
    "legs", "reached", "success_rate", "collisions", "distance_m", "true_error_m",
    "localization_error_m", "failures", "wall_s", "collided",
]  # fmt: skip


def test_legs_alternate_pickups_and_dropoffs_from_the_dock() -> None:
    grid = load_map(WAREHOUSE)
    start, names = shift_goals(grid, 6, seed=4)
    assert start.x == 29.0 and start.y == 17.5  # the dock
    assert [n.split("_")[0] for n in names] == ["pickup", "dropoff"] * 3
    assert shift_goals(grid, 6, seed=4)[1] == names  # the seed fixes the stations


def test_a_shift_without_legs_is_refused() -> None:
    with pytest.raises(InvalidParameter, match="at least 1 leg"):
        shift_goals(load_map(WAREHOUSE), 0, seed=1)


def test_three_leg_shift_on_odometry_and_the_ideal_plant() -> None:
    grid = load_map(WAREHOUSE)
    result = run_shift(grid, 3, seed=1, localization="odometry")
    doc = result.summary(wall_s=1.0)
    assert list(doc) == SHIFT_KEYS
    assert doc["legs"] == 3 and len(result.episode.legs) == 3
    assert set(doc["true_error_m"]) == {"p50", "p95", "max"}
    assert doc["reached"] == 3 - len(doc["failures"])
    assert len(doc["collided"]) == doc["collisions"] == len(result.episode.contacts)
    # one continuous drive: every leg starts where the one before ended
    legs = result.episode.legs
    assert all(b.t_start_s == a.t_end_s for a, b in zip(legs, legs[1:], strict=False))
    assert doc["distance_m"] > 30.0  # the dock is 13 m or more from every pickup
    # the ideal plant does not drift: the estimate stays on the truth
    assert doc["localization_error_m"]["max"] < 0.1
    for f in doc["failures"]:
        assert f["leg"] in (0, 1, 2) and f["goal"] == result.stations[f["leg"]] and f["reason"]


def test_each_contact_names_the_leg_under_way_and_its_goal() -> None:
    from types import SimpleNamespace

    from core.geometry import Pose
    from core.scenarios.shift import ShiftResult

    legs = (SimpleNamespace(t_start_s=0.0, t_end_s=40.0), SimpleNamespace(t_start_s=40.0,
            t_end_s=95.5))  # fmt: skip
    contacts = ((12.34, Pose(3.456, 7.0)), (60.0, Pose(20.0, 1.234)))
    episode = SimpleNamespace(legs=legs, contacts=contacts)
    result = ShiftResult(("pickup_1", "dropoff_2"), episode)  # type: ignore[arg-type]
    assert [result._contact(t, p) for t, p in contacts] == [
        {"leg": 0, "goal": "pickup_1", "t_s": 12.3, "x_m": 3.46, "y_m": 7.0},
        {"leg": 1, "goal": "dropoff_2", "t_s": 60.0, "x_m": 20.0, "y_m": 1.23},
    ]


def test_the_kidnap_sets_the_robot_down_with_room_to_brake() -> None:
    # a 20 m room, the robot at (10, 5) heading east: the first spot tried is 3 m to its left,
    # (10, 8); a box 0.9 m ahead of it (0.5 m between the footprint and the box, less than
    # the robot needs to stop with its wheels still turning) rules it out, one 2.5 m ahead
    # does not
    from types import SimpleNamespace

    from core.geometry import Pose
    from core.maps.world import Obstacle, World
    from core.scenarios.shift import KIDNAP_DISTANCE_M, _Kidnapper
    from core.sim.robot import MapWorld, SimulatedRobot
    from tests.core.test_navigator import room

    grid = room(20.0)
    at = Pose(10.0, 5.0, 0.0)
    for box_x, moved_to_first in ((10.9, False), (12.5, True)):
        box = Obstacle("box", "box", box_x, 8.0, 0.5, size_m=(0.3, 0.3))
        robot = SimulatedRobot(MapWorld(grid, World((box,))), at)
        view = SimpleNamespace(t_s=60.0, true_pose=at, robot=robot)
        _Kidnapper(grid, 60.0)(view)  # type: ignore[arg-type]
        q = robot.true_pose
        assert q.distance_to(at) == pytest.approx(KIDNAP_DISTANCE_M)
        assert (q.distance_to(Pose(10.0, 8.0, 0.0)) < 1e-9) == moved_to_first


def test_a_carried_robot_stops_and_stays_put_until_an_operator_sets_its_pose() -> None:
    # warehouse shift seed 1, carried 3 m at 60 s on the drifting plant with the sonar filter:
    # the filter says lost within seconds and the robot brakes (it was set down with room to:
    # before, 0.5 m in front of a box at 0.4 m/s, it hit it); from then on it only turns on the
    # spot and waits (core.nav.lost; the rule for an "uncertain" return has its own test in
    # tests/core/nav/test_localization.py)
    from core.sim.plant import plant_profile

    grid = load_map(WAREHOUSE)
    result = run_shift(grid, 1, seed=1, plant=plant_profile("uncalibrated"), kidnap_at_s=60.0)
    kidnap, ep = result.kidnap, result.episode
    assert kidnap is not None and kidnap.detected_after_s is not None
    assert kidnap.detected_after_s <= 10.0  # measured: 2.9 s
    assert kidnap.stopped_after_s is not None and kidnap.stopped_after_s <= 10.0  # 5.1 s
    assert ep.collisions == 0
    after = ep.t_s >= kidnap.t_s + kidnap.stopped_after_s
    assert ep.t_s[-1] - ep.t_s[after][0] >= 150.0  # it waited out the leg's time limit ...
    xy = ep.true_path[after, :2]
    assert float(np.max(np.hypot(*(xy - xy[0]).T))) <= 0.05  # ... on the spot (measured 4 mm)
    assert not ep.legs[0].verdict.reached
