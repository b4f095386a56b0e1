"""The composition root: builds the robot, the runtime, the API (and the scene) and wires them."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from core.geometry import Pose
from core.maps import OccupancyGrid, load_map
from core.sim.plant import PlantOptions
from server.api.auth import TokenStore
from server.api.errors import install_error_handlers
from server.api.routes import api_router, dashboard
from server.arcos.firmware import SimFirmware
from server.arcos.sim_world import build_simulated_robot, start_pose
from server.jobs.service import Jobs
from server.maps_store import MapStore
from server.robots import ArcosRobot, Robot, SimRobot
from server.runtime import Runtime, RuntimeOptions
from server.scene_link import SceneLink
from server.settings import Settings
from web import STATIC_DIR, viser_client_html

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


def start_scene(app: FastAPI, settings: Settings) -> Callable[[], Awaitable[None]]:
    """Serve the 3-D scene wired to the app's runtime; returns the coroutine that stops it."""
    from web.scene import Scene, SceneActions, SceneOptions  # imports viser: only when asked

    runtime: Runtime = app.state.runtime
    link = SceneLink(app, asyncio.get_running_loop())
    options = SceneOptions(
        host=settings.viser_host,
        port=settings.viser_port,
        model=runtime.model,
        inflate_m=runtime.defaults.inflate_m,
        authorize=None if settings.auth == "open" else link.authorize,
    )
    scene = Scene(runtime.grid, None, SceneActions(**link.actions()), options)
    app.state.scene, app.state.scene_port = scene, scene.port
    link.start(scene)

    async def stop() -> None:
        await link.stop_feeding()
        scene.stop()
        app.state.scene, app.state.scene_port = None, None

    return stop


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
        app.state.jobs = await Jobs.start(settings, runtime)
        stop_scene = start_scene(app, settings) if settings.scene else None
        try:
            yield
        finally:
            if stop_scene is not None:
                await stop_scene()
            await app.state.jobs.stop()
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
    app.include_router(dashboard.router(STATIC_DIR, viser_client_html()))

    return app
