import asyncio
import math

from tests.server.api.conftest import auth, nav, wait_for_status


async def test_health_is_open_and_the_robot_starts_at_home(console) -> None:
    _, client = console
    assert (await client.get("/api/v1/health")).json()["status"] == "ok"
    robot = (await client.get("/api/v1/robot", headers=auth("viewer"))).json()
    assert robot["connected"] and math.isclose(robot["pose"]["x"], 0.35, abs_tol=0.01)
    assert len(robot["sonar_m"]) == 16


async def test_plan_returns_a_path_without_moving(console) -> None:
    _, client = console
    r = await client.post(
        "/api/v1/plan",
        json={"goal": {"x": 7.87, "y": 2.98}, "planner": "astar"},
        headers=auth("operator"),  # the plan right (a viewer's is refused: test_auth_roles)
    )
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["length_m"] >= math.hypot(7.87 - 0.35, 2.98 - 3.05)  # no shorter than straight
    # A* runs through cell centres: the first lies within half a 5 cm cell of the start
    assert math.hypot(body["poses"][0][0] - 0.35, body["poses"][0][1] - 3.05) <= 0.036
    assert (await nav(client))["status"] == "idle"


async def test_goal_is_reached_and_logged(console) -> None:
    _, client = console
    r = await client.post(
        "/api/v1/navigation/goal",
        json={"goal": {"x": 1.5, "y": 4.8, "theta": 1.57}, "planner": "astar"},
        headers=auth("operator"),
    )
    assert r.status_code == 200, r.text
    state = await wait_for_status(client, {"arrived", "failed"})
    assert state["status"] == "arrived", state
    assert math.hypot(state["pose"]["x"] - 1.5, state["pose"]["y"] - 4.8) <= 0.15
    runs = (await client.get("/api/v1/runs", headers=auth("viewer"))).json()
    assert runs[0]["status"] == "arrived"
    csv = await client.get(f"/api/v1/runs/{runs[0]['id']}/log.csv", headers=auth("viewer"))
    lines = csv.text.splitlines()
    assert lines[0].startswith("t_s,status,ref_x_m") and len(lines) > 20


async def test_a_rose_runs_and_its_log_has_small_error(console) -> None:
    _, client = console
    r = await client.post(
        "/api/v1/navigation/trajectory",
        json={"shape": "rose", "radius_m": 0.5, "duration_s": 40, "avoid": "none"},
        headers=auth("operator"),
    )
    assert r.status_code == 200, r.text
    state = await wait_for_status(client, {"arrived", "failed"}, sim_s=80)
    assert state["status"] == "arrived", state
    run = (await client.get("/api/v1/runs", headers=auth("viewer"))).json()[0]
    # measured 0.145 m (the localized pose on the drifting plant; 0.5 m is the rose's size)
    assert run["kind"] == "trajectory" and run["max_error_m"] < 0.2


async def test_cancel_mid_way_stops_the_robot(console) -> None:
    app, client = console
    await client.post(
        "/api/v1/navigation/goal",
        json={"goal": {"x": 7.87, "y": 2.98}, "planner": "astar"},
        headers=auth("operator"),
    )
    for _ in range(2000):  # under way: the cancel comes while the robot drives
        if abs(app.state.runtime.observation.v_mps) >= 0.1:
            break
        await asyncio.sleep(0.005)
    assert abs(app.state.runtime.observation.v_mps) >= 0.1, "the robot never got under way"
    r = await client.post("/api/v1/navigation/cancel", headers=auth("operator"))
    assert r.json()["status"] == "cancelled"
    await asyncio.sleep(0.3)
    robot = (await client.get("/api/v1/robot", headers=auth("viewer"))).json()
    assert abs(robot["v_mps"]) < 0.05
    assert (await nav(client))["status"] == "cancelled"
    pose = app.state.runtime.observation.pose  # mid way: well short of the goal
    assert math.hypot(pose.x - 7.87, pose.y - 2.98) > 0.5


async def test_estop_blocks_motion_until_reset(console) -> None:
    _, client = console
    assert (await client.post("/api/v1/robot/estop", headers=auth("viewer"))).json()["estopped"]
    r = await client.post(
        "/api/v1/navigation/goal", json={"goal": {"x": 1.5, "y": 4.8}}, headers=auth("operator")
    )
    assert r.status_code == 503 and "reset" in r.json()["detail"]
    reset = await client.post("/api/v1/robot/reset", headers=auth("operator"))
    assert not reset.json()["estopped"]
    r = await client.post(
        "/api/v1/navigation/goal",
        json={"goal": {"x": 1.5, "y": 4.8}, "planner": "astar"},
        headers=auth("operator"),
    )
    assert r.status_code == 200
    assert (await wait_for_status(client, {"arrived", "failed"}))["status"] == "arrived"


async def test_teleop_moves_the_robot_and_the_dead_man_stops_it(console) -> None:
    _, client = console
    start = (await client.get("/api/v1/robot", headers=auth("viewer"))).json()["pose"]
    r = await client.post(
        "/api/v1/robot/teleop",
        json={"v_mps": 0.2, "omega_radps": 0.0, "hold_s": 1.0},
        headers=auth("operator"),
    )
    assert r.status_code == 200
    await asyncio.sleep(4.0 / 25.0)  # 4 s of simulated time: 1 s driving, then stopped
    robot = (await client.get("/api/v1/robot", headers=auth("viewer"))).json()
    moved = math.hypot(robot["pose"]["x"] - start["x"], robot["pose"]["y"] - start["y"])
    assert 0.02 < moved < 0.25 and abs(robot["v_mps"]) < 0.02


async def test_maps_list_and_image_and_switching_the_active_map(console) -> None:
    _, client = console
    maps = {m["id"]: m for m in (await client.get("/api/v1/maps", headers=auth("viewer"))).json()}
    assert maps["courtyard"]["active"] and "home" in maps["courtyard"]["stations"]
    png = await client.get("/api/v1/maps/courtyard/image", headers=auth("viewer"))
    assert png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
    r = await client.put("/api/v1/maps/active", json={"id": "warehouse"}, headers=auth("admin"))
    assert r.status_code == 200 and r.json()["active"]
    missing = await client.put("/api/v1/maps/active", json={"id": "moon"}, headers=auth("admin"))
    assert missing.status_code == 404 and "courtyard" in missing.json()["detail"]
