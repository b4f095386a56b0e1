"""``GET /planners``, ``GET /controllers`` and ``POST /plan`` against the catalogue."""

from __future__ import annotations

import typing

import pytest

from core.catalogue import CONTROLLERS, PLANNERS, ControllerName, PlannerName
from core.planning.params import MAX_RRT_ITERATIONS
from server.api.schemas import GoalRequest
from tests.server.api.conftest import auth


def test_the_rest_literals_and_defaults_are_the_catalogues() -> None:
    fields = GoalRequest.model_fields
    assert typing.get_args(fields["planner"].annotation) == typing.get_args(PlannerName)
    assert typing.get_args(fields["controller"].annotation) == typing.get_args(ControllerName)
    assert typing.get_args(PlannerName) == tuple(PLANNERS)


async def test_planners_list_every_option_with_type_default_unit_bounds_and_help(
    console,
) -> None:
    _, client = console
    r = await client.get("/api/v1/planners", headers=auth("viewer"))
    assert r.status_code == 200
    listed = {a["name"]: a for a in r.json()}
    assert list(listed) == list(PLANNERS)
    for name, spec in PLANNERS.items():
        assert listed[name]["description"] == spec.summary
        assert [p["name"] for p in listed[name]["params"]] == [p.name for p in spec.param_specs]
        assert all(p["help"] for p in listed[name]["params"])
    iterations = {p["name"]: p for p in listed["rrt"]["params"]}["iterations"]
    assert iterations == {
        "name": "iterations", "type": "integer", "default": None, "unit": "",
        "minimum": 1, "maximum": MAX_RRT_ITERATIONS, "exclusive_minimum": False,
        "exclusive_maximum": False, "nullable": True,
        "help": "samples (none = scaled with the map)", "choices": [],
    }  # fmt: skip
    radius = {p["name"]: p for p in listed["hybrid_astar"]["params"]}["turning_radius_m"]
    assert (radius["unit"], radius["minimum"], radius["exclusive_minimum"]) == ("m", 0, True)
    assert listed["hybrid_astar"]["capabilities"] == {
        "returns_curves": True, "supports_dubins": False, "supports_reverse": True,
        "may_fall_back_to": "astar",
    }  # fmt: skip


async def test_controllers_list_their_parameters_with_units_and_bounds(console) -> None:
    _, client = console
    listed = {a["name"]: a for a in (await client.get("/api/v1/controllers",
                                                       headers=auth("viewer"))).json()}  # fmt: skip
    assert list(listed) == list(CONTROLLERS)
    kp = {p["name"]: p for p in listed["pid"]["params"]}["kp"]
    assert (kp["type"], kp["default"], kp["unit"], kp["minimum"]) == ("number", 0.64, "1/s", 0)
    mapping = {p["name"]: p for p in listed["pid"]["params"]}["mapping"]
    assert mapping["choices"] == ["sound", "thesis"]
    assert listed["pid"]["capabilities"] is None


async def test_plan_over_a_bound_is_a_422_that_names_the_limit(console) -> None:
    _, client = console
    body = {"start": {"x": 1.5, "y": 4.8}, "goal": {"x": 4.6, "y": 4.5}, "planner": "rrt",
            "options": {"iterations": 300_000_000}}  # fmt: skip
    r = await client.post("/api/v1/plan", json=body, headers=auth("operator"))
    assert r.status_code == 422, r.text
    assert r.json()["kind"] == "InvalidOption"
    assert "iterations must be ≥ 1 and ≤ 200000 (its limit); got 300000000" in r.json()["detail"]


@pytest.mark.parametrize(
    ("options", "says"),
    [
        ({"time_limit_s": 3600}, "time_limit_s must be > 0 and ≤ 30 s (its limit); got 3600"),
        ({"inflate_m": -0.1}, "inflate_m must be ≥ 0 m; got -0.1"),
        ({"heading_bins": 4}, "heading_bins must be ≥ 8 and ≤ 720"),
    ],
)
async def test_a_goal_over_a_bound_is_refused_and_nothing_moves(
    console, options: dict[str, float], says: str
) -> None:
    _, client = console
    body = {"goal": {"x": 4.6, "y": 4.5}, "options": options}
    r = await client.post("/api/v1/navigation/goal", json=body, headers=auth("operator"))
    assert r.status_code == 422, r.text
    assert says in r.json()["detail"]
    state = (await client.get("/api/v1/navigation", headers=auth("viewer"))).json()
    assert state["status"] == "idle"  # refused before anything was submitted
