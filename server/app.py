"""The composition root: builds the robot, the runtime, the API (and the scene) and wires them."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import RedirectResponse

from core.geometry import Pose
from core.maps import OccupancyGrid, load_map
from core.sim.plant import PlantOptions
from server.api.auth import TokenStore
from server.api.errors import install_error_handlers
from server.api.routes import api_router
from server.arcos.firmware import SimFirmware
from server.arcos.sim_world import build_simulated_robot, start_pose
from server.maps_store import MapStore
from server.robots import ArcosRobot, Robot, SimRobot
from server.runtime import Runtime, RuntimeOptions
from server.settings import Settings

log = logging.getLogger("carga.app")


def build_robot(settings: Settings, grid: OccupancyGrid) -> tuple[Robot, Pose]:
    """The robot backend the settings name, and where it stands on the map at odometry zero.

    The simulated robot starts at the map's ``home`` station; a real robot is assumed to have
    been switched on there too (the operator can move it there before starting).
    """
    if settings.robot in ("sim", "sim://"):
        plant = PlantOptions(cycle_s=1.0 / settings.loop_hz)
        body, start = build_simulated_robot(settings.map_path, settings.world_path, plant=plant)
        return SimRobot(SimFirmware(body, start), speed=settings.sim_speed), start
    return ArcosRobot(settings.robot), start_pose(grid)


def create_app(settings: Settings | None = None, robot: Robot | None = None) -> FastAPI:
    """The console app; ``robot`` overrides the backend the settings name (for tests)."""
    settings = settings or Settings.from_env()
    tokens = TokenStore.from_spec(settings.tokens)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        grid = load_map(settings.map_path)
        backend, initial = (robot, start_pose(grid)) if robot else build_robot(settings, grid)
        runtime = Runtime(
            backend,
            grid,
            settings.data_dir,
            options=RuntimeOptions(loop_hz=settings.loop_hz, planning=settings.planning),
            initial_pose=initial,
        )
        app.state.runtime = runtime
        app.state.maps = MapStore(settings.data_dir / "maps")
        app.state.active_map = settings.map_path.stem
        await runtime.start()
        try:
            yield
        finally:
            await runtime.stop()

    app = FastAPI(
        title="carga",
        summary="Navigation and operator console for Pioneer P3-DX transport robots",
        version="0.1.0",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.tokens = tokens
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "PUT"],
            allow_headers=["Authorization", "Content-Type"],
        )
    install_error_handlers(app)
    app.include_router(api_router())

    @app.get("/", include_in_schema=False)
    async def index() -> RedirectResponse:
        return RedirectResponse("/docs")

    return app
