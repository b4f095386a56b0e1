"""A real ARCOS link that drops: the simulator server is stopped under a driving console and
started again on the same port; the runtime reports the loss, refuses goals at once while the
link is down, reconnects by itself and takes a new goal."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest

from core.errors import RobotLinkError
from core.geometry import Pose
from server.arcos.client import ClientOptions
from server.arcos.firmware import SimFirmware
from server.arcos.sim_server import SimServer, SimServerOptions
from server.arcos.sim_world import build_simulated_robot, empty_room
from server.robots import ArcosRobot
from server.runtime import GoTo, Runtime, RuntimeOptions
from tests.server.runtime.conftest import until

SPEED = 5.0  # simulated seconds per wall second
LINK_TIMEOUT_S = 0.5


async def serve(firmware: SimFirmware, port: int = 0) -> tuple[SimServer, asyncio.Server, int]:
    served = SimServer(firmware, SimServerOptions(speed=SPEED))
    tcp = await served.serve_tcp("127.0.0.1", port)
    return served, tcp, int(tcp.sockets[0].getsockname()[1])


async def stop_serving(served: SimServer, tcp: asyncio.Server) -> None:
    tcp.close()
    await served.close()
    await tcp.wait_closed()


async def test_a_dropped_arcos_link_is_reported_refused_and_recovered(tmp_path: Path) -> None:
    body, start = build_simulated_robot()
    firmware = SimFirmware(body, start)
    served, tcp, port = await serve(firmware)
    robot = ArcosRobot(
        f"tcp://127.0.0.1:{port}",
        ClientOptions(reconnect=True, backoff_initial_s=0.05, backoff_max_s=0.2),
    )
    options = RuntimeOptions(planning="thread", link_timeout_s=LINK_TIMEOUT_S)
    runtime = Runtime(robot, empty_room(), tmp_path, options=options, initial_pose=start)
    events: list[dict[str, Any]] = []
    await runtime.start()

    async def listen() -> None:
        async for m in runtime.subscribe():
            if m["type"] == "event":
                events.append(m)

    listener = asyncio.ensure_future(listen())
    goal = Pose(start.x + 3.0, start.y, 0.0)
    try:
        await until(lambda: runtime.observation is not None, "the first report")
        state = await runtime.submit(GoTo(goal, None, {"planner": "astar"}), timeout_s=20.0)
        assert state.status == "moving"
        await stop_serving(served, tcp)
        await until(lambda: not runtime.link_ok, "the loss", polls=int(4 * LINK_TIMEOUT_S / 0.001))
        state = runtime.state()
        assert state.status == "failed" and "robot link lost" in state.reason
        assert any(e["kind"] == "link" and "lost" in e["detail"] for e in events)
        with pytest.raises(RobotLinkError, match="link is down"):
            await runtime.submit(GoTo(goal), timeout_s=5.0)
        served, tcp, _ = await serve(firmware, port)
        await until(lambda: runtime.link_ok, "the reconnect", polls=10_000)
        await until(
            lambda: any(e["kind"] == "link" and "restored" in e["detail"] for e in events),
            "the event that the link is back",
        )
        state = await runtime.submit(GoTo(goal, None, {"planner": "astar"}), timeout_s=20.0)
        assert state.status == "moving"
    finally:
        listener.cancel()
        await runtime.stop()
        await stop_serving(served, tcp)
