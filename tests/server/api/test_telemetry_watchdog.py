"""Telemetry over the WebSocket, and the watchdog and link-loss paths of the runtime."""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path

import pytest
from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.app import build_robot, create_app
from server.robots import SimRobot
from server.settings import Settings
from tests.server.api.conftest import TOKENS


def settings(tmp_path: Path, **kw: object) -> Settings:
    return Settings(
        data_dir=tmp_path,
        tokens=f"viewer:{TOKENS['viewer']},operator:{TOKENS['operator']},admin:{TOKENS['admin']}",
        sim_speed=10.0,
        scene=False,
        planning="thread",
        **kw,  # type: ignore[arg-type]
    )


def test_telemetry_streams_ticks_and_events_to_a_token_holder(tmp_path: Path) -> None:
    app = create_app(settings(tmp_path))
    with TestClient(app) as client:
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect("/api/v1/telemetry?token=nope") as ws:
                ws.receive_text()
        url = f"/api/v1/telemetry?token={TOKENS['viewer']}&rate_hz=5"
        with client.websocket_connect(url) as ws:
            ticks = [json.loads(ws.receive_text()) for _ in range(6)]
            assert all(m["type"] == "tick" for m in ticks)
            times = [m["t_s"] for m in ticks]
            # thinned to 5 Hz of robot time from the 10 Hz loop
            assert all(0.19 <= b - a <= 0.21 for a, b in zip(times, times[1:], strict=False))
            assert {"pose", "error_m", "left_mps", "right_mps", "sonar_m", "status"} <= set(
                ticks[0]
            )
            headers = {"Authorization": f"Bearer {TOKENS['operator']}"}
            r = client.post("/api/v1/robot/estop", headers=headers)
            assert r.status_code == 200
            kinds = []
            for _ in range(40):
                m = json.loads(ws.receive_text())
                if m["type"] == "event":
                    kinds.append(m["kind"])
                    break
            assert kinds == ["estop"]


class HangingRobot(SimRobot):
    """A simulated robot whose command link hangs after a while (a stuck driver)."""

    hang_after = 20

    async def drive(self, v_mps: float, omega_radps: float) -> None:
        self.hang_after -= 1
        if self.hang_after < 0:
            await asyncio.Event().wait()  # never returns
        await super().drive(v_mps, omega_radps)

    stops = 0

    async def stop(self) -> None:
        self.stops += 1
        await super().stop()


async def test_the_watchdog_stops_the_robot_when_the_loop_stalls(tmp_path: Path) -> None:
    s = settings(tmp_path)
    robot, start = build_robot(s, None)  # type: ignore[arg-type]
    assert isinstance(robot, SimRobot)
    hanging = HangingRobot(robot.firmware, speed=10.0)
    app = create_app(s, robot=hanging)
    async with app.router.lifespan_context(app):
        runtime = app.state.runtime
        seen: list[str] = []

        async def listen() -> None:
            async for m in runtime.subscribe():
                if m["type"] == "event":
                    seen.append(m["kind"])

        listener = asyncio.create_task(listen())
        await asyncio.sleep(0.2 + runtime.options.stall_s * 1.5)
        listener.cancel()
        assert hanging.stops >= 1
        assert "watchdog" in seen


class FailingLinkRobot(SimRobot):
    """A simulated robot whose reports stop coming (a cut cable) once told to."""

    cut = False

    async def next_observation(self, timeout_s: float = 2.0):  # type: ignore[no-untyped-def]
        if self.cut:
            from core.errors import RobotLinkError

            await asyncio.sleep(0.01)
            raise RobotLinkError("no SIP for 1.00 s")
        return await super().next_observation(timeout_s)


async def test_a_lost_link_fails_the_mission_with_the_reason_and_recovers(tmp_path: Path) -> None:
    s = settings(tmp_path)
    robot, _ = build_robot(s, None)  # type: ignore[arg-type]
    assert isinstance(robot, SimRobot)
    flaky = FailingLinkRobot(robot.firmware, speed=10.0)
    app = create_app(s, robot=flaky)
    async with app.router.lifespan_context(app):
        runtime = app.state.runtime
        from core.geometry import Pose
        from server.runtime import GoTo

        await runtime.submit(GoTo(Pose(7.87, 2.98, 0.0), None, {"planner": "astar"}))
        await asyncio.sleep(0.3)
        flaky.cut = True
        await asyncio.sleep(0.3)
        state = runtime.state()
        assert state.status == "failed" and "robot link lost" in state.reason
        assert not runtime.link_ok
        flaky.cut = False
        await asyncio.sleep(0.3)
        assert runtime.link_ok


def test_a_message_is_encoded_once_for_every_client() -> None:
    from server.api.routes.telemetry import encoded

    tick = {"type": "tick", "t_s": 1.5, "pose": {"x": 1.0, "y": 2.0, "theta": 0.0}}
    first = encoded(tick)
    assert json.loads(first) == tick
    assert encoded(tick) is first  # the second client gets the same text, not a new encoding
    twin = dict(tick)  # equal content, another message: encoded on its own
    assert encoded(twin) == first and encoded(twin) is not first


def test_every_client_receives_the_same_bytes_for_a_tick(tmp_path: Path) -> None:
    # 20 ticks/s: the three connect within the 64 ticks a subscriber may fall behind
    app = create_app(settings(tmp_path).model_copy(update={"sim_speed": 2.0}))
    url = f"/api/v1/telemetry?token={TOKENS['viewer']}&rate_hz=100"  # every tick of the loop
    with TestClient(app) as client:
        with (
            client.websocket_connect(url) as a,
            client.websocket_connect(url) as b,
            client.websocket_connect(url) as c,
        ):
            texts = [[ws.receive_text() for _ in range(40)] for ws in (a, b, c)]
    by_seq = [
        {json.loads(t)["seq"]: t for t in client_texts if t.startswith('{"seq"')}
        for client_texts in texts
    ]
    common = set(by_seq[0]) & set(by_seq[1]) & set(by_seq[2])
    assert len(common) >= 20  # the clients connected within a second of each other
    for seq in common:
        assert by_seq[0][seq] == by_seq[1][seq] == by_seq[2][seq]


def big_map_png(side_px: int) -> bytes:
    """A ``side_px`` square PNG map with a wall every 50 px (compresses to a few kB)."""
    import io

    import numpy as np
    from PIL import Image

    shade = np.full((side_px, side_px), 254, dtype=np.uint8)
    shade[::50, :] = 0
    buf = io.BytesIO()
    Image.fromarray(shade).save(buf, format="PNG")
    return buf.getvalue()


async def test_the_loop_and_the_watchdog_keep_their_period_during_a_map_upload(
    tmp_path: Path,
) -> None:
    import httpx

    from tests.server.api.conftest import auth
    from tests.server.api.test_runtime_rate import ticks_per_s

    app = create_app(settings(tmp_path, max_map_upload_bytes=64 * 1024 * 1024))
    async with app.router.lifespan_context(app):
        runtime = app.state.runtime
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://localhost") as client:
            await runtime.robot.next_observation(5.0)
            events: list[str] = []

            async def listen() -> None:
                async for m in runtime.subscribe():
                    if m["type"] == "event":
                        events.append(m["kind"])

            listener = asyncio.create_task(listen())
            png = big_map_png(5000)  # 25 M cells: the largest map carga loads
            await asyncio.sleep(0.5)
            idle_rate = await ticks_per_s(runtime, 1.0)
            checks_before = runtime.watchdog.checks
            files = {"files": ("big.png", png, "image/png")}
            t_start = time.monotonic()
            r = await client.post(
                "/api/v1/maps", files=files, data={"resolution_m": "0.05"}, headers=auth("admin")
            )
            t_end = time.monotonic()
            await asyncio.sleep(0.1)  # a loop that was blocked ticks only now
            listener.cancel()
            assert r.status_code == 201, r.text
            walls = [t_start, *(w for w in runtime.tick_wall_s if w >= t_start)]
            after = next(k for k, w in enumerate(walls) if w > t_end)
            gaps = [b - a for a, b in zip(walls[:after], walls[1 : after + 1], strict=True)]
            during = after - 1  # ticks between the request and its answer
            # the loop ticks every 10 ms here: a gap of half the watchdog's limit is a block,
            # and so is a rate under half the idle one (a blocked loop made 6 of 50 ticks)
            assert max(gaps) < runtime.options.stall_s / 2, max(gaps)
            assert during >= 0.5 * idle_rate * (t_end - t_start), (during, idle_rate)
            assert "watchdog" not in events
            assert runtime.watchdog.checks > checks_before
