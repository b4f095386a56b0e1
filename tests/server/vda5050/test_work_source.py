"""One work source at a time: with ``vda5050`` the jobs dispatcher does not run and REST goals,
trajectories and jobs are refused with 409 naming the owner (stop, e-stop and teleoperation
still work and reach the master as safetyState and operatingMode); with ``jobs`` a master's
orders are refused with an orderError. Both shown in ``/api/v1/health``."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from core.geometry import Pose
from core.requests import GoalRequest, TrajectoryRequest
from server.app import create_app
from server.scene_link import SceneLink
from server.settings import Settings, SettingsError
from server.vda5050.master import MasterControl, NodeSpec, action, order_message
from server.vda5050.schemas import schema_errors
from server.vda5050.work_source import (
    WorkSourceBusy,
    WorkSourceError,
    check_jobs_source,
    resolve_work_source,
)
from tests.server.vda5050.conftest import Broker, link_settings

SERIAL = "console-1"
#: Slower than the other tests' robot: an operator's dead-man teleoperation (2 s holds) must
#: be renewed in time through the ASGI client on a loaded machine.
SIM_SPEED = 5.0
GOAL = {"goal": {"x": 7.87, "y": 2.98, "theta": 0.0}}
Console = tuple[Any, httpx.AsyncClient, MasterControl]


def test_auto_is_vda5050_with_a_broker_and_jobs_without() -> None:
    assert resolve_work_source("auto", "mqtt://127.0.0.1:1883") == "vda5050"
    assert resolve_work_source("auto", "") == "jobs"
    assert resolve_work_source("jobs", "mqtt://127.0.0.1:1883") == "jobs"


def test_vda5050_without_a_broker_says_which_variable_to_set() -> None:
    with pytest.raises(WorkSourceError, match="set CARGA_VDA5050_BROKER=mqtt://host:port"):
        resolve_work_source("vda5050", "")


def test_console_work_is_refused_only_while_a_master_owns_the_robot() -> None:
    check_jobs_source("jobs", "a goal from the scene")  # no error
    with pytest.raises(WorkSourceBusy, match="^a goal from the scene refused: .* VDA 5050"):
        check_jobs_source("vda5050", "a goal from the scene")


def test_an_unknown_work_source_names_the_variable() -> None:
    with pytest.raises(SettingsError, match=r"work_source \(CARGA_WORK_SOURCE\) = 'mes'"):
        Settings.from_env({"CARGA_WORK_SOURCE": "mes"})


async def _console(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, broker: Broker, source: str
) -> AsyncIterator[Console]:
    monkeypatch.setenv("CARGA_VDA5050_BROKER", broker.url)
    monkeypatch.setenv("CARGA_VDA5050_SERIAL_NUMBER", SERIAL)
    monkeypatch.setenv("CARGA_VDA5050_DRIVING_STATE_INTERVAL_S", "0.2")
    settings = Settings(
        data_dir=tmp_path, auth="open", scene=False, planning="thread", sim_speed=SIM_SPEED,
        localization="odometry", plant_profile="ideal", work_source=source, jobs_poll_s=0.05,
    )  # fmt: skip
    app = create_app(settings)
    async with MasterControl(link_settings(broker.url, serial_number=SERIAL)) as master:
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://localhost") as c:
                await app.state.runtime.robot.next_observation(5.0)
                await master.position_state()
                yield app, c, master


@pytest.fixture
async def vda_console(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, broker: Broker
) -> AsyncIterator[Console]:
    async for console in _console(tmp_path, monkeypatch, broker, "auto"):
        yield console


@pytest.fixture
async def jobs_console(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, broker: Broker
) -> AsyncIterator[Console]:
    async for console in _console(tmp_path, monkeypatch, broker, "jobs"):
        yield console


async def test_with_a_master_rest_goals_and_jobs_are_refused_naming_the_owner(
    vda_console: Console,
) -> None:
    app, client, _ = vda_console
    health = (await client.get("/api/v1/health")).json()
    assert (health["work_source"], health["vda5050"]) == ("vda5050", "ONLINE")
    trajectory = {"shape": "circle", "duration_s": 10.0, "radius_m": 1.0}
    job = {"pickup": "home", "dropoff": "goal"}
    for path, body in (("/navigation/goal", GOAL), ("/navigation/trajectory", trajectory),
                       ("/jobs", job)):  # fmt: skip
        r = await client.post(f"/api/v1{path}", json=body)
        assert r.status_code == 409, (path, r.text)
        problem = r.json()
        assert problem["kind"] == "Conflict" and problem["instance"] == f"/api/v1{path}"
        assert "VDA 5050 master control (CARGA_WORK_SOURCE=vda5050)" in problem["detail"]
    assert (await client.get("/api/v1/navigation")).json()["status"] == "idle"


async def test_with_a_master_the_dispatcher_takes_no_job(vda_console: Console) -> None:
    app, _, _ = vda_console
    jobs = app.state.jobs
    from server.jobs.models import JobSpec

    job, _ = await jobs.create(JobSpec(pickup="home", dropoff="goal"))  # e.g. from another MES
    await asyncio.sleep(1.0)  # 20 polls of the queue
    assert (await jobs.get(job.id)).state == "queued"
    assert app.state.runtime.state().status == "idle"


async def test_operator_stop_estop_and_teleop_work_and_reach_the_master(
    vda_console: Console,
) -> None:
    app, client, master = vda_console
    assert master.states[-1]["operatingMode"] == "AUTOMATIC"
    runtime = app.state.runtime
    teleop = {"v_mps": 0.0, "omega_radps": 0.5, "hold_s": 2.0}  # a turn on the spot
    until_s = runtime.observation.t_s + 8.0
    while runtime.observation.t_s < until_s:  # an operator holding the dead-man for 8 s
        assert (await client.post("/api/v1/robot/teleop", json=teleop)).status_code == 200
        await asyncio.sleep(0.02)
    driven = await master.wait_for("state", lambda s: s["driving"], 5.0)
    assert driven["operatingMode"] == "MANUAL"
    assert (await client.post("/api/v1/robot/stop")).status_code == 200
    # the mode stays MANUAL 2 robot seconds after the robot stood still, then AUTOMATIC
    await master.wait_for("state", lambda s: s["operatingMode"] == "AUTOMATIC", 5.0)
    assert (await client.post("/api/v1/robot/estop")).status_code == 200
    await master.instant(action("stateRequest", "NONE"))
    await master.wait_for("state", lambda s: s["safetyState"]["eStop"] == "MANUAL", 5.0)
    assert (await client.post("/api/v1/robot/reset")).status_code == 200
    await master.instant(action("stateRequest", "NONE"))
    await master.wait_for("state", lambda s: s["safetyState"]["eStop"] == "NONE", 5.0)
    for topic, messages in master.received.messages.items():
        assert all(schema_errors(topic, m) == [] for m in messages), topic  # type: ignore[arg-type]


async def test_with_the_jobs_queue_orders_are_refused_with_an_order_error(
    jobs_console: Console,
) -> None:
    app, client, master = jobs_console
    health = (await client.get("/api/v1/health")).json()
    assert (health["work_source"], health["vda5050"]) == ("jobs", "ONLINE")
    here = master.states[-1]["agvPosition"]
    nodes = [NodeSpec("here", here["x"], here["y"]), NodeSpec("goal", 7.87, 2.98)]
    await master.send_order(order_message(master.headers, "j1", nodes, "courtyard"))
    s = await master.wait_for("state", lambda s: s["errors"] != [], 5.0)
    [error] = s["errors"]
    assert error["errorType"] == "orderError"
    assert "MES jobs queue (CARGA_WORK_SOURCE=jobs)" in error["errorDescription"]
    assert {"referenceKey": "orderId", "referenceValue": "j1"} in error["errorReferences"]
    assert s["orderId"] == "" and s["nodeStates"] == []
    init = action("initPosition", "HARD", x=1.0, y=3.0, theta=0.0, mapId="courtyard")
    await master.instant(init)
    s = await master.wait_for(
        "state", lambda s: any(a["actionId"] == init["actionId"] for a in s["actionStates"]), 5.0
    )
    entry = next(a for a in s["actionStates"] if a["actionId"] == init["actionId"])
    assert entry["actionStatus"] == "FAILED" and "jobs queue" in entry["resultDescription"]
    pose = app.state.runtime.state().pose
    assert abs(pose.x - here["x"]) < 0.05 and abs(pose.y - here["y"]) < 0.05  # not moved
    # the REST API drives it as before
    r = await client.post("/api/v1/navigation/goal", json=GOAL)
    assert r.status_code == 200 and r.json()["status"] in ("moving", "planning")


async def test_with_a_master_the_scenes_go_and_trajectory_are_refused_too(
    vda_console: Console,
) -> None:
    app, _, _ = vda_console
    link = SceneLink(app, asyncio.get_running_loop())
    goal = GoalRequest(goal=Pose(1.0, 1.0, 0.0))
    # from another thread, as viser calls the link: were the call let through, it would wait
    # for the loop, and on the loop's own thread that wait would block it
    with pytest.raises(WorkSourceBusy, match=r"a goal from the scene.*CARGA_WORK_SOURCE=vda5050"):
        await asyncio.to_thread(link.go, goal)
    trajectory = TrajectoryRequest(shape="circle", radius_m=1.0, duration_s=10.0)
    with pytest.raises(WorkSourceBusy, match="a trajectory from the scene"):
        await asyncio.to_thread(link.follow, trajectory)
    assert app.state.runtime.state().status == "idle"
