"""Jobs through the REST API with the simulated robot: stations, validation, idempotency, a job
from POST to done with its events, confirmation, cancel, retries, battery, webhooks."""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path
from typing import Any

from server.jobs.events import verify_signature
from server.robots import SimRobot
from tests.server.jobs.conftest import (
    auth,
    job_settings,
    running_console,
    states_of,
    wait_job,
    write_test_map,
)

HAPPY = ["queued", "assigned", "to_pickup", "loading", "to_dropoff", "unloading", "done"]


async def test_stations_of_the_warehouse_have_poses_and_kinds(tmp_path: Path) -> None:
    warehouse = Path(__file__).resolve().parents[3] / "maps" / "warehouse.yaml"
    async with running_console(job_settings(tmp_path, warehouse)) as (app, client):
        r = await client.get("/api/v1/stations", headers=auth("viewer"))
        assert r.status_code == 200
        stations = {s["name"]: s for s in r.json()}
        kinds = {s["kind"] for s in stations.values()}
        assert {"pickup", "dropoff", "dock"} <= kinds
        assert stations["pickup_2"] == {
            "name": "pickup_2", "x": 15.0, "y": 8.4, "theta": math.pi / 2, "kind": "pickup"
        }  # fmt: skip
        # the robot starts at its dock (the warehouse has no home station)
        pose = app.state.runtime.observation.pose
        assert math.hypot(pose.x - 29.0, pose.y - 17.5) < 0.05
        assert (await client.get("/api/v1/stations")).status_code == 401


async def test_bad_jobs_are_refused_with_what_to_fix(console: Any) -> None:
    _, client = console
    cases = [
        ({"pickup": "nowhere", "dropoff": "b"}, "pickup station 'nowhere' is not on the map"),
        ({"pickup": "a", "dropoff": "b2"}, "dropoff station 'b2' is not on the map"),
        ({"pickup": "a", "dropoff": "a"}, "pickup and dropoff are both 'a'"),
        ({"pickup": "a", "dropoff": "b", "payload_kg": 17.5}, "rated payload of 17 kg"),
    ]
    for body, message in cases:
        r = await client.post("/api/v1/jobs", json=body, headers=auth("mes"))
        assert r.status_code == 422 and message in r.json()["detail"], r.text
    r = await client.post("/api/v1/jobs", json={"pickup": "x", "dropoff": "b"}, headers=auth("mes"))
    assert "a, b, c, d, dock, home" in r.json()["detail"]  # it lists the stations there are
    for body in (
        {"pickup": "a", "dropoff": "b", "payload_kg": -1},
        {"pickup": "a", "dropoff": "b", "payload_kg": "heavy"},
        {"pickup": "a", "dropoff": "b", "deadline": "2030-01-01T10:00:00"},  # no time zone
        {"pickup": "a", "dropoff": "b", "colour": "red"},
    ):
        r = await client.post("/api/v1/jobs", json=body, headers=auth("mes"))
        assert r.status_code == 422 and r.json()["kind"] == "ValidationError", body
    assert (await client.get("/api/v1/jobs", headers=auth("viewer"))).json()["total"] == 0


async def test_roles_and_unknown_jobs(console: Any) -> None:
    _, client = console
    body = {"pickup": "a", "dropoff": "b"}
    assert (await client.post("/api/v1/jobs", json=body)).status_code == 401
    assert (await client.post("/api/v1/jobs", json=body, headers=auth("viewer"))).status_code == 403
    r = await client.post("/api/v1/jobs", json=body, headers=auth("operator"))
    assert r.status_code == 403 and "may not jobs" in r.json()["detail"]
    r = await client.post("/api/v1/jobs", json=body, headers=auth("admin"))
    assert r.status_code == 201
    job_id = r.json()["id"]
    cancel = f"/api/v1/jobs/{job_id}/cancel"
    assert (await client.post(cancel, headers=auth("operator"))).status_code == 403
    confirm = f"/api/v1/jobs/{job_id}/confirm"
    assert (await client.post(confirm, headers=auth("viewer"))).status_code == 403
    r = await client.get("/api/v1/jobs/999999", headers=auth("viewer"))
    assert r.status_code == 404
    assert {k: r.json()[k] for k in ("kind", "detail")} == {
        "kind": "JobNotFound",
        "detail": "no job has id 999999",
    }
    assert (await client.get("/api/v1/jobs/0", headers=auth("viewer"))).status_code == 422


async def test_a_job_goes_from_post_to_done_with_events_and_the_load_on_board(
    console: Any,
) -> None:
    app, client = console
    events: list[dict[str, Any]] = []
    payloads: list[float] = []

    async def listen() -> None:
        async for message in app.state.runtime.subscribe():
            if message["type"] == "job":
                events.append(message)
            elif message["type"] == "tick":
                payloads.append(app.state.runtime.robot.payload_kg)

    listener = asyncio.create_task(listen())
    body = {"pickup": "a", "dropoff": "b", "payload_kg": 12.5, "priority": 2,
            "external_id": "MES-42", "deadline": "2030-01-01T10:00:00+01:00"}  # fmt: skip
    r = await client.post("/api/v1/jobs", json=body, headers=auth("mes"))
    assert r.status_code == 201 and r.headers["location"] == f"/api/v1/jobs/{r.json()['id']}"
    job = r.json()
    assert job["state"] == "queued" and job["deadline"] == "2030-01-01T09:00:00Z"
    again = await client.post("/api/v1/jobs", json=body, headers=auth("mes"))
    assert again.status_code == 200 and again.json()["id"] == job["id"]
    done = await wait_job(client, job["id"], {"done", "failed", "cancelled"})
    for _ in range(200):  # the event follows the commit that GET already sees
        if events and events[-1]["kind"] == done["state"]:
            break
        await asyncio.sleep(0.01)
    listener.cancel()
    assert states_of(done) == HAPPY and done["robot"] == "robot-1"
    stamps = [h["at"] for h in done["history"]]
    assert stamps == sorted(stamps)
    pose = app.state.runtime.observation.pose
    assert math.hypot(pose.x - 24.5, pose.y - 17.5) <= 0.15  # delivered at b
    assert [e["kind"] for e in events if e["job"]["id"] == job["id"]] == HAPPY
    assert events[-1]["job"] == done  # an event carries the job as GET returns it
    assert max(payloads) == 12.5 and app.state.runtime.robot.payload_kg == 0.0
    listed = (await client.get("/api/v1/jobs?state=done&external_id=MES-42",
                               headers=auth("viewer"))).json()  # fmt: skip
    assert listed["total"] == 1 and listed["items"][0]["id"] == job["id"]


async def test_loading_waits_for_a_confirmation_when_asked_to(
    tmp_path: Path, test_map: Path
) -> None:
    settings = job_settings(tmp_path, test_map, jobs_auto_confirm=False)
    async with running_console(settings) as (app, client):
        r = await client.post("/api/v1/jobs", json={"pickup": "c", "dropoff": "d"},
                              headers=auth("mes"))  # fmt: skip
        job_id = r.json()["id"]
        await wait_job(client, job_id, {"loading"})
        await asyncio.sleep(0.2)  # 20 s of robot time: far past the dwell
        assert (await client.get(f"/api/v1/jobs/{job_id}", headers=auth("viewer"))).json()[
            "state"
        ] == "loading"
        url = f"/api/v1/jobs/{job_id}/confirm"
        late = await client.post(url, json={"state": "unloading"}, headers=auth("operator"))
        assert late.status_code == 409 and "asked to confirm unloading" in late.json()["detail"]
        ok = await client.post(url, json={"state": "loading"}, headers=auth("operator"))
        assert ok.status_code == 200
        await wait_job(client, job_id, {"unloading"})
        assert (await client.post(url, headers=auth("mes"))).status_code == 200
        done = await wait_job(client, job_id, {"done"})
        details = [h["detail"] for h in done["history"]]
        assert "confirmed by operator" in details and "confirmed by mes" in details


async def test_cancel_mid_leg_stops_the_robot(tmp_path: Path, test_map: Path) -> None:
    # a slower simulation, so that the cancel lands well within the 2.5 m leg
    async with running_console(job_settings(tmp_path, test_map, sim_speed=10)) as console:
        await _cancel_mid_leg(*console)


async def _cancel_mid_leg(app: Any, client: Any) -> None:
    r = await client.post("/api/v1/jobs", json={"pickup": "c", "dropoff": "a"},
                          headers=auth("mes"))  # fmt: skip
    job_id = r.json()["id"]
    await wait_job(client, job_id, {"to_pickup"})
    for _ in range(2000):
        if abs(app.state.runtime.observation.v_mps) >= 0.1:  # under way
            break
        await asyncio.sleep(0.005)
    r = await client.post(f"/api/v1/jobs/{job_id}/cancel", headers=auth("mes"))
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    assert r.json()["reason"] == "cancelled by mes"
    for _ in range(200):
        if app.state.runtime.state().status == "cancelled":
            break
        await asyncio.sleep(0.01)
    assert app.state.runtime.state().status == "cancelled"
    for _ in range(300):
        if abs(app.state.runtime.observation.v_mps) < 0.01:
            break
        await asyncio.sleep(0.01)
    obs = app.state.runtime.observation
    assert abs(obs.v_mps) < 0.01
    assert math.hypot(obs.pose.x - 23.0, obs.pose.y - 14.5) > 0.5  # stopped short of c
    again = await client.post(f"/api/v1/jobs/{job_id}/cancel", headers=auth("mes"))
    assert again.status_code == 200 and again.json()["history"] == r.json()["history"]


async def test_an_unreachable_station_is_retried_then_the_job_fails(tmp_path: Path) -> None:
    walled = {
        "home": (25.0, 16.0, 0.0, "home"),
        "a": (23.0, 17.5, 0.0, "pickup"),
        "inside_rack": (5.0, 6.6, 0.0, "dropoff"),  # in a rack: no path can end there
    }
    map_path = write_test_map(tmp_path / "map", walled)
    async with running_console(job_settings(tmp_path, map_path, jobs_leg_retries=2)) as (_, c):
        r = await c.post("/api/v1/jobs", json={"pickup": "a", "dropoff": "inside_rack"},
                         headers=auth("mes"))  # fmt: skip
        failed = await wait_job(c, r.json()["id"], {"done", "failed", "cancelled"})
    assert failed["state"] == "failed"
    assert failed["reason"].startswith("the leg to inside_rack failed 3 times; last: ")
    retries = [h["detail"] for h in failed["history"] if h["state"] == "to_dropoff"]
    assert len(retries) == 3 and "try 2 of 3" in retries[2]  # driving, try 1, try 2


async def test_a_low_battery_takes_no_job_and_sends_the_robot_to_its_dock(console: Any) -> None:
    app, client = console
    robot = app.state.runtime.robot
    assert isinstance(robot, SimRobot)
    robot.set_battery(11.0)
    await asyncio.sleep(0.05)
    r = await client.post("/api/v1/jobs", json={"pickup": "a", "dropoff": "b"},
                          headers=auth("mes"))  # fmt: skip
    job_id = r.json()["id"]
    for _ in range(500):
        s = app.state.runtime.state()
        if s.status == "arrived" and s.goal is not None and s.goal.x == 26.5:
            break
        await asyncio.sleep(0.01)
    pose = app.state.runtime.observation.pose
    assert math.hypot(pose.x - 26.5, pose.y - 17.5) <= 0.15  # at the dock
    job = (await client.get(f"/api/v1/jobs/{job_id}", headers=auth("viewer"))).json()
    assert job["state"] == "queued"
    robot.set_battery(12.8)  # charged
    assert states_of(await wait_job(client, job_id, {"done"})) == HAPPY


async def test_job_events_reach_a_webhook_signed(tmp_path: Path, test_map: Path) -> None:
    received: list[tuple[dict[str, str], bytes]] = []

    async def handle(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        head = await reader.readuntil(b"\r\n\r\n")
        lines = head.decode().split("\r\n")
        headers = {k.lower(): v.strip() for k, _, v in (x.partition(":") for x in lines[1:] if x)}
        body = await reader.readexactly(int(headers["content-length"]))
        received.append((headers, body))
        writer.write(b"HTTP/1.1 204 No Content\r\nContent-Length: 0\r\nConnection: close\r\n\r\n")
        await writer.drain()
        writer.close()

    server = await asyncio.start_server(handle, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    settings = job_settings(tmp_path, test_map, jobs_webhook_url=f"http://127.0.0.1:{port}/hook",
                            jobs_webhook_secret="s3cret-key")  # fmt: skip
    async with server, running_console(settings) as (_, client):
        r = await client.post("/api/v1/jobs", json={"pickup": "a", "dropoff": "b"},
                              headers=auth("mes"))  # fmt: skip
        await wait_job(client, r.json()["id"], {"done"})
        for _ in range(200):
            if len(received) >= len(HAPPY):
                break
            await asyncio.sleep(0.01)
    assert [json.loads(body)["kind"] for _, body in received] == HAPPY
    for headers, body in received:
        assert verify_signature(b"s3cret-key", headers["x-carga-signature"], body)


async def test_list_pages_and_filters(console: Any) -> None:
    app, client = console
    await app.state.jobs.dispatcher.stop()  # keep them queued
    for i in range(7):
        body = {"pickup": "a" if i % 2 else "c", "dropoff": "b", "external_id": f"e{i}"}
        assert (
            await client.post("/api/v1/jobs", json=body, headers=auth("mes"))
        ).status_code == 201
    page = (await client.get("/api/v1/jobs?limit=3&offset=3", headers=auth("viewer"))).json()
    assert page["total"] == 7 and [j["external_id"] for j in page["items"]] == ["e3", "e2", "e1"]
    page = (await client.get("/api/v1/jobs?pickup=a&order=oldest",
                             headers=auth("viewer"))).json()  # fmt: skip
    assert [j["external_id"] for j in page["items"]] == ["e1", "e3", "e5"]
    r = await client.get("/api/v1/jobs?state=nonsense", headers=auth("viewer"))
    assert r.status_code == 422
    r = await client.get("/api/v1/jobs?limit=501", headers=auth("viewer"))
    assert r.status_code == 422
