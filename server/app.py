"""The composition root: builds the robot, the runtime, the API (and the scene) and wires them."""

from __future__ import annotations

import asyncio
import gc
import logging
import sys
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager
from dataclasses import replace

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from core.geometry import Pose
from core.localization.base import Localizer
from core.localization.registry import make_localizer
from core.maps import OccupancyGrid, load_map
from core.robot import P3DX
from core.sim.plant import PlantOptions, with_profile
from server.api.auth import (
    EdgeGuard,
    EdgePolicy,
    TokenMaskFilter,
    TokenStore,
    is_loopback,
    origin_netloc,
)
from server.api.errors import install_error_handlers
from server.api.routes import api_router, dashboard
from server.arcos.firmware import SimFirmware
from server.arcos.sim_world import build_simulated_robot, start_pose
from server.jobs.service import Jobs
from server.maps_store import MapStore
from server.robots import ArcosRobot, Robot, SimRobot
from server.runtime import Runtime, RuntimeOptions
from server.scene_link import SceneLink
from server.settings import Settings, SettingsError
from server.vda5050 import Vda5050Bridge, Vda5050Settings
from server.vda5050.work_source import resolve_work_source
from web import STATIC_DIR, viser_client_html

log = logging.getLogger("carga.app")


def build_robot(settings: Settings, grid: OccupancyGrid) -> tuple[Robot, Pose]:
    """The robot backend the settings name, and where it stands on the map at odometry zero.

    The simulated robot starts at the map's ``home`` station; a real robot is assumed to have
    been switched on there too (the operator can move it there before starting).
    """
    if settings.robot in ("sim", "sim://"):
        # the simulated robot has a real one's faults: its odometry drifts (CARGA_PLANT_PROFILE)
        plant = replace(
            with_profile(PlantOptions(), settings.plant_profile), cycle_s=1.0 / settings.loop_hz
        )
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
        max_upload_bytes=settings.max_map_upload_bytes,
    )
    scene = Scene(runtime.grid, None, SceneActions(**link.actions()), options)
    app.state.scene, app.state.scene_port = scene, scene.port
    link.start(scene)

    async def stop() -> None:
        await link.stop_feeding()
        scene.stop()
        app.state.scene, app.state.scene_port = None, None

    return stop


#: Loggers whose lines may carry a request's URL or headers (uvicorn's access log shows
#: ``?token=`` of a WebSocket); their records are masked, as is all that reaches a root handler.
MASKED_LOGGERS = ("uvicorn.access", "uvicorn.error", "carga")


def mask_tokens_in_logs() -> None:
    """Install ``TokenMaskFilter`` on ``MASKED_LOGGERS`` and the root handlers (once)."""
    targets: list[logging.Filterer] = [logging.getLogger(n) for n in MASKED_LOGGERS]
    targets += logging.getLogger().handlers
    for target in targets:
        if not any(isinstance(f, TokenMaskFilter) for f in target.filters):
            target.addFilter(TokenMaskFilter())


def freeze_startup_heap() -> None:
    """Collect once, then keep every object that exists now out of later collections.

    After start-up (numba's compiled kernels, scipy, the planners, the app) the heap holds
    about 200,000 tracked objects, and each full collection walked them all on the loop:
    about 80 ms of CPU (110-130 ms wall on the loaded 2-core machine), a stall of the control
    tick and of every REST answer, whenever the objects a busy console makes triggered one.
    Frozen, they are skipped; the lifespan's end unfreezes them.
    """
    gc.collect()
    gc.freeze()


#: the interpreter's GIL switch interval while a console runs (Python's default is 5 ms)
GIL_SWITCH_INTERVAL_S = 0.0005


def shorten_gil_switch() -> float:
    """Let a thread that waits for the GIL get it within 0.5 ms instead of 5 ms; the old
    interval (to restore at the end).

    The console's loop hands the job store, the run log and planning to threads. While the
    loop is busy (a fast simulated robot, a hundred telemetry clients), a thread that dropped
    the GIL for a SQLite step or a socket read waited Python's 5 ms switch interval to get it
    back, at every such step: a jobs listing of 100 jobs (one history query each) took over a
    second, and two consoles sharing a queue at 1000x simulated time ran 100 jobs in 150-310 s
    (the fleet test). With 0.5 ms: 37 s. Switching ten times as often costs microseconds each.
    """
    old = sys.getswitchinterval()
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    return old


def check_open_auth(settings: Settings, api_host: str | None) -> None:
    """``CARGA_AUTH=open`` makes every caller an admin: refuse it unless every listener is
    on the loopback address (the API's ``--host`` and, with the scene, ``CARGA_VISER_HOST``).

    Raises:
        SettingsError: open auth with a non-loopback address, naming it and the fix.
    """
    if settings.auth != "open":
        return
    binds = {"--host (the API)": api_host}
    if settings.scene:
        binds["CARGA_VISER_HOST (the scene)"] = settings.viser_host
    for what, host in binds.items():
        if host is not None and not is_loopback(host):
            raise SettingsError(
                f"CARGA_AUTH=open lets anyone who reaches the console drive the robot, but "
                f"{what} is {host!r}, not a loopback address; bind to 127.0.0.1 or set "
                "CARGA_TOKENS and CARGA_AUTH=tokens"
            )


def edge_policy(settings: Settings, tokens: TokenStore) -> EdgePolicy:
    """The edge guard's rules from the settings."""
    return EdgePolicy(
        trusted_hosts=frozenset(h.strip().lower() for h in settings.trusted_hosts),
        allowed_origins=frozenset(origin_netloc(o) for o in settings.cors_origins),
        max_body_bytes=settings.max_body_bytes,
        open_auth=settings.auth == "open",
        tokens=tokens,
    )


def create_app(
    settings: Settings | None = None, robot: Robot | None = None, *, api_host: str | None = None
) -> FastAPI:
    """The console app.

    Args:
        settings: the configuration (default: from the environment).
        robot: overrides the backend the settings name (for tests).
        api_host: the address the API will listen on, checked against open auth.

    Raises:
        SettingsError: ``CARGA_AUTH=open`` with a listener off the loopback address.
    """
    settings = settings or Settings.from_env()
    check_open_auth(settings, api_host)
    tokens = TokenStore.from_spec(settings.tokens)
    mask_tokens_in_logs()

    app = FastAPI(
        title="carga",
        summary="Navigation and operator console for Pioneer P3-DX transport robots",
        version="0.1.0",
        lifespan=_lifespan(settings, robot),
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
    # outermost, so nothing reads a body or runs a route before it has looked
    app.add_middleware(EdgeGuard, policy=edge_policy(settings, tokens))
    install_error_handlers(app)
    app.include_router(api_router())
    app.include_router(dashboard.router(STATIC_DIR, viser_client_html()))

    return app


def _build_runtime(settings: Settings, robot: Robot | None) -> Runtime:
    """The navigation runtime on the configured map, robot backend and localizer."""
    grid = load_map(settings.map_path)
    backend, initial = (robot, start_pose(grid)) if robot else build_robot(settings, grid)

    def localizer_for(map_grid: OccupancyGrid, pose: Pose) -> Localizer:
        return make_localizer(settings.localization, map_grid, P3DX, pose)

    return Runtime(
        backend,
        grid,
        settings.data_dir,
        options=RuntimeOptions(
            loop_hz=settings.loop_hz, planning=settings.planning, runs_keep=settings.runs_keep
        ),
        initial_pose=initial,
        localizer=localizer_for(grid, initial),
        localizer_factory=localizer_for,
    )


def _lifespan(
    settings: Settings, robot: Robot | None
) -> Callable[[FastAPI], AbstractAsyncContextManager[None]]:
    """The app's lifespan: start the runtime, the jobs queue, the VDA 5050 bridge and the
    scene (one work source at a time), and stop them in the reverse order."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        runtime = _build_runtime(settings, robot)
        app.state.localizer_name = settings.localization
        app.state.runtime = runtime
        app.state.maps = MapStore(settings.data_dir / "maps")
        app.state.active_map = settings.map_path.stem
        vda = Vda5050Settings.from_env()
        # one work source at a time: the jobs dispatcher runs only when the jobs queue owns it
        work_source = resolve_work_source(settings.work_source, vda.broker)
        app.state.work_source = work_source
        await runtime.start()
        app.state.jobs = await Jobs.start(
            settings,
            runtime,
            lease_s=settings.jobs_lease_s,
            heartbeat_s=settings.jobs_heartbeat_s,
            statement_timeout_s=settings.database_statement_timeout_s,
            dispatch=work_source == "jobs",
        )
        app.state.vda5050 = (
            Vda5050Bridge(runtime, vda, runtime.model, work_source) if vda.enabled else None
        )
        if app.state.vda5050 is not None:
            await app.state.vda5050.start()
        stop_scene = start_scene(app, settings) if settings.scene else None
        freeze_startup_heap()
        switch_s = shorten_gil_switch()
        try:
            yield
        finally:
            sys.setswitchinterval(switch_s)
            gc.unfreeze()
            if stop_scene is not None:
                await stop_scene()
            if app.state.vda5050 is not None:
                await app.state.vda5050.stop()
            await app.state.jobs.stop()
            await runtime.stop()

    return lifespan
