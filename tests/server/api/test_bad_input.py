import math

import pytest

from tests.server.api.conftest import auth, wait_for_status

NAN_BODY = b'{"goal": {"x": NaN, "y": 1.0}}'


@pytest.mark.parametrize(
    ("body", "status", "says", "after"),
    [
        ({"goal": {"x": 70.0, "y": 3.0}}, 422, "outside the map", "idle"),
        # a goal in an obstacle is found by the plan: the mission fails, saying why
        ({"goal": {"x": 3.2, "y": 1.5}}, 422, "occupied", "failed"),
        ({"goal": {"x": "east", "y": 3.0}}, 422, "valid number", "idle"),
        ({"goal": {"x": 1.0}}, 422, "Field required", "idle"),
        ({"goal": {"x": 1.5, "y": 4.8}, "planner": "dijkstra"}, 422, "astar", "idle"),
        ({"goal": {"x": 1.5, "y": 4.8}, "controller": "mpc9"}, 422, "kanayama-pred", "idle"),
        ({"goal": {"x": 1.5, "y": 4.8}, "options": {"connect": 7}}, 422, "connect", "idle"),
        ({"goal": {"x": 1.5, "y": 4.8}, "speed": 3}, 422, "Extra inputs", "idle"),
    ],
)
async def test_bad_goals_get_4xx_with_a_message_and_nothing_moves(
    console, body, status, says, after
):
    _, client = console
    r = await client.post("/api/v1/navigation/goal", json=body, headers=auth("operator"))
    assert r.status_code == status, r.text
    assert says in r.text
    state = (await client.get("/api/v1/navigation", headers=auth("viewer"))).json()
    assert state["status"] == after  # idle: refused before anything was submitted
    if after == "failed":
        assert says in state["reason"]
    robot = (await client.get("/api/v1/robot", headers=auth("viewer"))).json()
    assert robot["v_mps"] == 0.0 and robot["omega_radps"] == 0.0


async def test_nan_is_refused(console) -> None:
    _, client = console
    headers = {**auth("operator"), "Content-Type": "application/json"}
    r = await client.post("/api/v1/navigation/goal", content=NAN_BODY, headers=headers)
    assert r.status_code == 422 and "finite" in r.text


async def test_malformed_and_oversized_map_uploads_are_refused(console) -> None:
    app, client = console
    bad = {"files": ("broken.map", b"2D-Map\nLineMinPos: zero\nDATA\n1 2 x\n")}
    r = await client.post("/api/v1/maps", files=bad, headers=auth("admin"))
    assert r.status_code == 422 and "broken.map" in r.json()["detail"]
    limit = app.state.settings.max_map_upload_bytes
    big = {"files": ("big.map", b"2D-Map\n" + b"0" * (limit + 10))}
    r = await client.post("/api/v1/maps", files=big, headers=auth("admin"))
    assert r.status_code == 413
    odd = {"files": ("notes.txt", b"hello")}
    assert (await client.post("/api/v1/maps", files=odd, headers=auth("admin"))).status_code == 422


async def test_the_console_still_works_after_bad_input(console) -> None:
    _, client = console
    await client.post("/api/v1/navigation/goal", json={"goal": {"x": 3.2, "y": 1.5}},
                      headers=auth("operator"))  # fmt: skip
    r = await client.post(
        "/api/v1/navigation/goal",
        json={"goal": {"x": 1.5, "y": 4.8}, "planner": "astar"},
        headers=auth("operator"),
    )
    assert r.status_code == 200
    state = await wait_for_status(client, {"arrived", "failed"})
    assert state["status"] == "arrived" and math.isfinite(state["error_m"])


async def test_a_validation_error_names_each_bad_field_and_its_limit(console) -> None:
    _, client = console
    body = {"v_mps": 5.0, "omega_radps": -9.0, "hold_s": 0}
    r = await client.post("/api/v1/robot/teleop", json=body, headers=auth("operator"))
    assert r.status_code == 422 and r.headers["content-type"] == "application/problem+json"
    problem = r.json()
    assert (problem["kind"], problem["status"], problem["instance"]) == (
        "ValidationError", 422, "/api/v1/robot/teleop")  # fmt: skip
    limits = {e["field"]: e["limit"] for e in problem["errors"]}
    assert limits == {"body.v_mps": "<= 1.2", "body.omega_radps": ">= -5.3", "body.hold_s": "> 0.0"}
    assert "body.v_mps" in problem["detail"] and "<= 1.2" in problem["detail"]
    headers = {**auth("operator"), "Content-Type": "application/json"}
    nan = await client.post("/api/v1/navigation/goal", content=NAN_BODY, headers=headers)
    assert [(e["field"], e["limit"]) for e in nan.json()["errors"]] == [("body.goal.x", "finite")]
