"""``GET /localization`` and ``POST /robot/pose``: the console's belief, and an operator's fix."""

from __future__ import annotations

import asyncio
import math
from typing import Any

import httpx
import numpy as np
import pytest

from tests.server.api.conftest import auth


async def _localization(client: httpx.AsyncClient, particles: int = 0) -> dict[str, Any]:
    reply = await client.get(f"/api/v1/localization?particles={particles}", headers=auth("viewer"))
    assert reply.status_code == 200, reply.text
    return dict(reply.json())


async def test_the_console_localizes_with_mcl_and_shows_its_cloud(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    app, client = console
    body = await _localization(client, particles=50)
    assert body["localizer"] == "mcl"  # the default of CARGA_LOCALIZATION
    assert body["status"] in ("localized", "uncertain")
    assert 1 < len(body["particles"]) <= 50
    assert all(len(p) == 3 for p in body["particles"])
    truth = app.state.runtime.robot.true_pose
    # the robot stands at home; the belief starts there, within the initial spread
    assert math.hypot(body["x"] - truth.x, body["y"] - truth.y) < 0.3
    cov = body["covariance"]
    assert len(cov) == 3 and all(len(row) == 3 for row in cov)
    largest = float(np.linalg.eigvalsh(np.array(cov)[:2, :2])[-1])
    assert body["std_xy_m"] == pytest.approx(math.sqrt(largest))
    assert body["std_xy_m"] < 0.3  # a robot at its known home is not lost


async def test_setting_the_pose_moves_the_belief_and_needs_the_drive_right(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    app, client = console
    truth = app.state.runtime.robot.true_pose
    target = {"x": truth.x + 0.4, "y": truth.y - 0.2, "theta": truth.theta + 0.3}
    refused = await client.post("/api/v1/robot/pose", json=target, headers=auth("viewer"))
    assert refused.status_code == 403
    before = await _localization(client)
    assert abs(before["x"] - target["x"]) > 0.3  # the viewer changed nothing
    reply = await client.post(
        "/api/v1/robot/pose",
        json={**target, "spread_xy_m": 0.02, "spread_theta_rad": 0.02},
        headers=auth("operator"),
    )
    assert reply.status_code == 200, reply.text
    body = reply.json()
    assert abs(body["x"] - target["x"]) < 0.06 and abs(body["y"] - target["y"]) < 0.06
    assert abs(math.remainder(body["theta"] - target["theta"], math.tau)) < 0.06
    await asyncio.sleep(0.05)
    assert (await _localization(client))["t_s"] >= body["t_s"]


async def test_a_pose_off_any_floor_is_refused_with_the_limit(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    _, client = console
    reply = await client.post(
        "/api/v1/robot/pose", json={"x": 1e9, "y": 0.0, "theta": 0.0}, headers=auth("operator")
    )
    assert reply.status_code == 422
    assert "100000" in reply.text


async def test_a_pose_off_the_map_or_inside_a_wall_is_refused_and_the_belief_kept(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    app, client = console
    grid = app.state.runtime.grid
    before = await _localization(client)
    off = {"x": grid.origin_xy[0] + grid.width_m + 50.0, "y": 0.0, "theta": 0.0}
    reply = await client.post("/api/v1/robot/pose", json=off, headers=auth("operator"))
    assert reply.status_code == 422, reply.text
    assert reply.json()["kind"] == "OutOfMap" and "lies outside the map" in reply.json()["detail"]
    iy, ix = map(int, np.argwhere(grid.occupied())[0])
    x_m, y_m = grid.cell_to_world(ix, iy)
    wall = {"x": x_m, "y": y_m, "theta": 0.0}
    reply = await client.post("/api/v1/robot/pose", json=wall, headers=auth("operator"))
    assert reply.status_code == 422, reply.text
    assert reply.json()["kind"] == "StartOccupied"
    assert "nearest free cell centre" in reply.json()["detail"]
    after = await _localization(client)
    assert math.hypot(after["x"] - before["x"], after["y"] - before["y"]) < 0.05
