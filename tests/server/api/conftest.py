"""A console app with the simulated robot at high simulated speed, driven over ASGI."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from server.app import create_app
from server.settings import Settings

TOKENS = {
    "viewer": "viewer-secret-1",
    "operator": "operator-secret-1",
    "mes": "mes-secret-1",
    "admin": "admin-secret-1",
}
SIM_SPEED = 25.0


def auth(role: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKENS[role]}"}


@pytest.fixture
def planning() -> str:
    """Plan in a thread (starts fast); the loop-rate test asks for the worker process."""
    return "thread"


@pytest.fixture
def sim_speed() -> float:
    """Simulated seconds per wall second of the console's robot."""
    return SIM_SPEED


@pytest.fixture
async def console(
    tmp_path: Path, planning: str, sim_speed: float
) -> AsyncIterator[tuple[Any, httpx.AsyncClient]]:
    settings = Settings(
        data_dir=tmp_path,
        tokens=",".join(f"{r}:{s}" for r, s in TOKENS.items()),
        sim_speed=sim_speed,
        scene=False,
        planning=planning,
    )
    app = create_app(settings)
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://localhost") as client:
            await app.state.runtime.robot.next_observation(5.0)
            yield app, client


async def wait_for_status(
    client: httpx.AsyncClient, done: set[str], sim_s: float = 200.0
) -> dict[str, Any]:
    """Poll GET /navigation until its status is in ``done`` (or the simulated time runs out)."""
    state: dict[str, Any] = {}
    for _ in range(int(sim_s / SIM_SPEED / 0.05)):
        state = (await client.get("/api/v1/navigation", headers=auth("viewer"))).json()
        if state["status"] in done:
            return state
        await asyncio.sleep(0.05)
    return state


async def nav(client: httpx.AsyncClient) -> dict[str, Any]:
    """GET /navigation as a viewer."""
    return dict((await client.get("/api/v1/navigation", headers=auth("viewer"))).json())
