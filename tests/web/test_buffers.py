"""The chunked trail, the plot series, the GUI's parameter lists and the jobs rows."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.catalogue import CONTROLLERS, PLANNERS
from core.errors import InvalidParameter
from core.params import changed_params
from server.scene_link import job_line, job_rows
from web.params import controller_params, planner_params
from web.series import RollingSeries
from web.trail import ChunkedTrail

PLANNERS_AND_CONTROLLERS = {
    **{n: s.params for n, s in PLANNERS.items()},
    **{n: s.params for n, s in CONTROLLERS.items()},
}


def test_trail_chunks_stay_bounded_and_join() -> None:
    trail = ChunkedTrail(chunk=100, max_chunks=5, min_step_m=0.0)
    for i in range(1000):
        trail.append(i * 0.1, 0.0)
    assert all(len(c) <= 100 for c in trail.chunks)
    assert len(trail.chunks) == 5 and trail.first_index == trail.open_index - 4
    for a, b in zip(trail.chunks, trail.chunks[1:], strict=False):
        assert a[-1] == b[0]  # drawn line has no gap between chunks
    assert trail.points(trail.open_index)[-1, 0] == pytest.approx(99.9)


@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), max_size=400))
def test_trail_keeps_every_point_that_moved_in_order(points: list[tuple[float, float]]) -> None:
    trail = ChunkedTrail(chunk=7, max_chunks=10_000, min_step_m=0.02)
    kept: list[tuple[float, float]] = []
    for x, y in points:
        if trail.append(x, y):
            kept.append((x, y))
    joined = [p for i, c in enumerate(trail.chunks) for p in (c if i == 0 else c[1:])]
    assert joined == kept and len(trail) == len(kept)
    assert all(math.dist(a, b) >= 0.02 for a, b in zip(kept, kept[1:], strict=False))


def test_series_keeps_the_window_and_restarts_when_time_goes_back() -> None:
    s = RollingSeries(2, window_s=10.0)
    for step in range(30):
        s.add(float(step), step * 0.1, -step * 0.1)
    t, a, b = s.data()
    assert t[0] == 19.0 and t[-1] == 29.0 and b[-1] == pytest.approx(-2.9)
    s.add(3.0, 0.0, 0.0)  # the robot's clock restarted
    assert len(s) == 1
    with pytest.raises(ValueError):
        s.add(4.0, 1.0)


def test_parameters_come_from_the_catalogue() -> None:
    astar = {p.name: p for p in planner_params("astar")}
    assert astar["connect"].default == 1
    assert (astar["connect"].minimum, astar["connect"].maximum) == (1, 3)
    hybrid = {p.name for p in planner_params("hybrid_astar")}
    assert "turning_radius_m" in hybrid and "iterations" not in hybrid  # None = map-scaled
    rrt = {p.name: p for p in planner_params("rrt")}
    assert rrt["steering"].choices == ("straight", "dubins")
    pid = {p.name: p for p in controller_params("pid")}
    assert pid["kp"].default == 0.64 and pid["kp"].unit == "1/s"


def test_gui_values_go_through_cores_one_coercion() -> None:
    # only what differs from the defaults goes into a request, coerced to the field's type
    pid = PLANNERS_AND_CONTROLLERS["pid"]
    assert changed_params(pid, {"kp": 0.64, "ti_s": 3, "feedforward": False}) == {
        "ti_s": 3.0,
        "feedforward": False,
    }
    astar = PLANNERS_AND_CONTROLLERS["astar"]
    assert changed_params(astar, {"connect": 2.0, "smooth": "true"}) == {
        "connect": 2,
        "smooth": True,
    }
    with pytest.raises(InvalidParameter, match=r"connect must be ≥ 1 and ≤ 3"):
        changed_params(astar, {"connect": 4.0})  # viser does not enforce an input's max


def test_job_rows_accept_lists_and_wrapped_lists() -> None:
    rows = job_rows(
        {"items": [{"id": "j1", "from": {"name": "home"}, "eta_s": 1.23456, "history": []}]}
    )
    assert rows == [{"id": "j1", "from": "home", "eta_s": 1.235}]
    assert job_rows([{"id": 2}]) == [{"id": 2}]
    assert job_rows("nonsense") == []
    event = {"kind": "to_pickup", "detail": "", "job": {"id": 3, "pickup": "a", "dropoff": "b"}}
    assert job_line(event) == "#3 to_pickup: a → b"
