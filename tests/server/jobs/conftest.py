"""Job tests: both stores (SQLite, and a real PostgreSQL server started here), consoles with
the simulated robot on the warehouse map with test stations a few metres apart."""

from __future__ import annotations

import asyncio
import os
import shutil
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest

from server.app import create_app
from server.settings import Settings
from tests.server.api.conftest import TOKENS, auth
from tests.server.jobs.postgres_server import fresh_database, postgres_server

MAPS = Path(__file__).resolve().parents[3] / "maps"
SIM_SPEED = 100.0
#: stations in the open north-east corner of the warehouse, 1.5 m apart
TEST_STATIONS = {
    "home": (25.0, 16.0, 0.0, "home"),
    "a": (23.0, 17.5, 0.0, "pickup"),
    "b": (24.5, 17.5, 0.0, "dropoff"),
    "c": (23.0, 14.5, 0.0, "pickup"),
    "d": (24.5, 14.5, 0.0, "dropoff"),
    "dock": (26.5, 17.5, 0.0, "dock"),
}

__all__ = ["TOKENS", "auth"]


@pytest.fixture(scope="session", autouse=True)
def compiled_planner() -> None:
    """Compile A* (numba) once before any console runs, so that no job leg waits for it."""
    import numpy as np

    from core.maps.grid import OccupancyGrid
    from core.planning import plan

    plan(OccupancyGrid.from_array(np.zeros((40, 40), dtype=bool), 0.1), (0.5, 0.5, 0.0),
         (3.5, 3.5, 0.0), "astar")  # fmt: skip


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """A PostgreSQL server for the session. It must start: only an explicit
    ``CARGA_TEST_POSTGRES=unavailable`` turns the PostgreSQL tests into (reported) skips."""
    if os.environ.get("CARGA_TEST_POSTGRES", "").lower() == "unavailable":
        pytest.skip("CARGA_TEST_POSTGRES=unavailable: PostgreSQL tests not run")
    with postgres_server() as url:
        yield url


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """An empty jobs database of each kind, as a ``CARGA_DATABASE_URL``."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'shared' / 'jobs.sqlite3'}"
    return fresh_database(request.getfixturevalue("postgres_url"))


def write_test_map(directory: Path, stations: dict[str, tuple[float, float, float, str]]) -> Path:
    """The warehouse map copied into ``directory`` with ``stations`` beside it."""
    directory.mkdir(parents=True, exist_ok=True)
    for name in ("warehouse.yaml", "warehouse.png"):
        shutil.copy(MAPS / name, directory / name)
    lines = ["stations:"]
    for name, (x, y, theta, kind) in stations.items():
        lines.append(f"  {name}: {{x: {x}, y: {y}, theta: {theta}, kind: {kind}}}")
    (directory / "warehouse.stations.yaml").write_text("\n".join(lines) + "\n")
    return directory / "warehouse.yaml"


@pytest.fixture
def test_map(tmp_path: Path) -> Path:
    return write_test_map(tmp_path / "map", TEST_STATIONS)


def job_settings(data_dir: Path, map_path: Path, **overrides: Any) -> Settings:
    """A console for job tests: fast legs (A*, no sonar avoidance in an empty world), short
    dwell and retry delay, quick polling. These tests are about the queue, so the robot
    drives the ideal plant on dead reckoning (at 1000× real time a particle filter per
    console would be most of their cost); localization is tested on its own and in the
    console's API tests with its defaults (MCL on the drifting plant)."""
    values: dict[str, Any] = {
        "data_dir": data_dir,
        "tokens": ",".join(f"{r}:{s}" for r, s in TOKENS.items()),
        "sim_speed": SIM_SPEED,
        "scene": False,
        "planning": "thread",
        "map_path": map_path,
        "world_path": None,
        "console_id": "robot-1",
        "jobs_dwell_s": 0.5,
        "jobs_retry_delay_s": 0.5,
        "jobs_planner": "astar",
        "jobs_avoid": "none",
        "jobs_poll_s": 0.1,
        "localization": "odometry",
        "plant_profile": "ideal",
    }
    values.update(overrides)
    return Settings(**values)


@asynccontextmanager
async def running_console(settings: Settings) -> AsyncIterator[tuple[Any, httpx.AsyncClient]]:
    """The app running (lifespan) with an ASGI client."""
    app = create_app(settings)
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://127.0.0.1") as client:
            await app.state.runtime.robot.next_observation(5.0)
            while app.state.runtime.observation is None:
                await asyncio.sleep(0.01)
            yield app, client


@pytest.fixture
async def console(tmp_path: Path, test_map: Path) -> AsyncIterator[tuple[Any, httpx.AsyncClient]]:
    """One console on SQLite."""
    async with running_console(job_settings(tmp_path / "data", test_map)) as pair:
        yield pair


async def wait_job(
    client: httpx.AsyncClient, job_id: int, states: set[str], wall_s: float = 30.0
) -> dict[str, Any]:
    """Poll ``GET /jobs/{id}`` until its state is one of ``states``."""
    job: dict[str, Any] = {}
    for _ in range(int(wall_s / 0.02)):
        job = (await client.get(f"/api/v1/jobs/{job_id}", headers=auth("viewer"))).json()
        if job["state"] in states:
            return job
        await asyncio.sleep(0.02)
    raise AssertionError(f"job {job_id} did not reach {states} in {wall_s} s: {job}")


def states_of(job: dict[str, Any]) -> list[str]:
    """The states of a job's history, in order."""
    return [h["state"] for h in job["history"]]
