"""The console driving the robot over ARCOS: `carga sim-server`'s simulator on loopback."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import httpx

from server.app import create_app
from server.arcos.firmware import SimFirmware
from server.arcos.sim_server import SimServer, SimServerOptions
from server.arcos.sim_world import build_simulated_robot
from server.robots import ArcosRobot
from server.settings import Settings
from tests.server.api.conftest import wait_for_status

SPEED = 10.0


async def test_the_console_reaches_a_goal_through_the_arcos_sim_server(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, auth="open", scene=False, planning="thread")
    body, start = build_simulated_robot(settings.map_path, settings.world_path)
    served = SimServer(SimFirmware(body, start), SimServerOptions(speed=SPEED))
    tcp = await served.serve_tcp("127.0.0.1", 0)
    port = tcp.sockets[0].getsockname()[1]
    try:
        app = create_app(settings, robot=ArcosRobot(f"tcp://127.0.0.1:{port}"))
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(
                transport=transport, base_url="http://localhost"
            ) as client:
                # the link is up; its first SIP (the pose) may still be on the way
                for _ in range(500):
                    if app.state.runtime.observation is not None:
                        break
                    await asyncio.sleep(0.01)
                robot = (await client.get("/api/v1/robot")).json()
                assert robot["connected"] and math.isclose(
                    robot["pose"]["x"], start.x, abs_tol=0.01
                )
                r = await client.post(
                    "/api/v1/navigation/goal",
                    json={"goal": {"x": 1.5, "y": 4.8, "theta": 1.57}, "planner": "astar"},
                )
                assert r.status_code == 200, r.text
                # poll on the wall clock: the ARCOS link runs at SPEED x real time
                state = await wait_for_status(
                    client, {"arrived", "failed"}, sim_s=60.0 * 25 / SPEED
                )
                assert state["status"] == "arrived", state
                truth = body.true_pose
                assert math.hypot(truth.x - 1.5, truth.y - 4.8) < 0.2  # odometry ≈ truth here
    finally:
        tcp.close()
        await served.close()
