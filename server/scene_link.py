"""The wiring between the runtime and the 3-D scene (which lives in ``web/``; this module does
not import it: ``server/app.py`` builds the scene and hands it here).

Two directions:

* scene → runtime: viser runs GUI callbacks on its own worker threads, so each request hops
  onto the app's event loop with :func:`asyncio.run_coroutine_threadsafe` and the callback
  waits for the runtime's answer (errors come back as the exceptions the REST API reports);
* runtime → scene: one task reads the telemetry stream and draws the newest tick at most
  ``max_hz`` times per wall second (a fast simulation ticks far more often than anyone can
  see), forwards every event as a notification, and polls the jobs list.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import httpx
import numpy as np
from fastapi import FastAPI
from numpy.typing import NDArray

from core.geometry import Pose
from core.localization.base import PoseEstimate, PoseSpread
from core.maps.grid import OccupancyGrid
from core.messages import Observation
from core.nav.navigator import NavState
from core.requests import GoalRequest, TrajectoryRequest
from server.api.auth import ROLE_PERMISSIONS
from server.runtime import (
    Cancel,
    EStop,
    Follow,
    GoTo,
    Request,
    Reset,
    Runtime,
    SetMap,
    SetPose,
    Stop,
)
from server.vda5050.work_source import app_work_source, check_jobs_source

log = logging.getLogger("carga.scene")

#: How often (wall seconds) the particle cloud is redrawn, and how many particles are drawn.
PARTICLES_EVERY_S = 0.5
PARTICLES_DRAWN = 300
#: How long a GUI callback waits for the runtime (planning included).
ANSWER_TIMEOUT_S = 40.0
#: How sure an operator's "Set pose" click is: 0.25 m and 15° (one standard deviation), the
#: defaults of ``POST /robot/pose`` (RViz's 2D pose estimate uses 0.5 m and 15°).
SET_POSE_SPREAD = PoseSpread(xy_m=0.25, theta_rad=math.radians(15.0))


class SceneView(Protocol):
    """What the link needs of the scene."""

    def update(
        self,
        state: NavState,
        obs: Observation | None,
        *,
        obstacles: NDArray[np.bool_] | None = None,
        reference_xy: NDArray[np.float64] | None = None,
        estopped: bool = False,
        link_ok: bool = True,
        localization: PoseEstimate | None = None,
        particles: NDArray[np.float64] | None = None,
    ) -> None: ...

    def notify(self, kind: str, detail: str) -> None: ...

    def set_map(self, grid: OccupancyGrid) -> None: ...

    def set_vda5050(self, snapshot: Mapping[str, Any] | None) -> None: ...

    def set_jobs(self, rows: Sequence[Mapping[str, object]] | None) -> None: ...


class SceneLink:
    """Requests from the scene's threads to the runtime, and telemetry back to the scene.

    Args:
        app: the console app (its state holds the runtime, the maps and the tokens).
        loop: the app's event loop (the runtime's).
        max_hz: scene redraws per wall second at most.
        jobs_every_s: how often the jobs list is fetched without a job event.
    """

    def __init__(
        self,
        app: FastAPI,
        loop: asyncio.AbstractEventLoop,
        max_hz: float = 20.0,
        jobs_every_s: float = 30.0,
    ) -> None:
        self.app = app
        self.loop = loop
        self.max_hz = max_hz
        self.jobs_every_s = jobs_every_s
        self._tasks: list[asyncio.Task[None]] = []
        self._jobs_now = asyncio.Event()

    @property
    def runtime(self) -> Runtime:
        """The app's runtime."""
        runtime: Runtime = self.app.state.runtime
        return runtime

    # -- scene → runtime ------------------------------------------------------------------

    def _call(self, request: Request) -> Any:
        """Submit from a foreign thread and wait for the answer (raises what the loop raised)."""
        future = asyncio.run_coroutine_threadsafe(self.runtime.submit(request), self.loop)
        return future.result(ANSWER_TIMEOUT_S)

    def go(self, request: GoalRequest) -> Any:
        """Start a goal mission (refused while a VDA 5050 master owns the robot)."""
        check_jobs_source(app_work_source(self.app), "a goal from the scene")
        return self._call(GoTo(request.goal, request.start, request.overrides()))

    def follow(self, request: TrajectoryRequest) -> Any:
        """Start a formula trajectory (refused while a VDA 5050 master owns the robot)."""
        check_jobs_source(app_work_source(self.app), "a trajectory from the scene")
        return self._call(Follow(request.reference(), request.overrides()))

    def cancel(self) -> Any:
        """End the mission."""
        return self._call(Cancel())

    def stop(self) -> Any:
        """Stop the robot and the mission."""
        return self._call(Stop())

    def estop(self) -> Any:
        """Emergency stop."""
        return self._call(EStop())

    def reset(self) -> Any:
        """Clear an emergency stop."""
        return self._call(Reset())

    def set_pose(self, pose: Pose) -> PoseEstimate:
        """Tell the localizer where the robot stands (spread :data:`SET_POSE_SPREAD`)."""
        estimate: PoseEstimate = self._call(SetPose(pose, SET_POSE_SPREAD))
        return estimate

    def upload_map(self, name: str, content: bytes) -> str:
        """Keep an uploaded map (validated by loading it) and navigate on it."""
        limit = self.app.state.settings.max_map_upload_bytes
        if len(content) > limit:
            raise ValueError(f"the map file exceeds {limit} bytes (CARGA_MAX_MAP_UPLOAD_BYTES)")
        store = self.app.state.maps
        entry = store.add({name: content}, None)
        self._call(SetMap(store.grid(entry.id)))
        self.app.state.active_map = entry.id
        return str(entry.id)

    def authorize(self, token: str) -> tuple[str, frozenset[str]] | None:
        """A token's role and rights, or None."""
        principal = self.app.state.tokens.authenticate(token)
        if principal is None:
            return None
        return principal.role, frozenset(ROLE_PERMISSIONS[principal.role])

    def actions(self) -> dict[str, Callable[..., Any]]:
        """The callables the scene's ``SceneActions`` takes."""
        return {
            "go": self.go,
            "follow": self.follow,
            "cancel": self.cancel,
            "stop": self.stop,
            "estop": self.estop,
            "reset": self.reset,
            "upload_map": self.upload_map,
            "set_pose": self.set_pose,
        }

    # -- runtime → scene ------------------------------------------------------------------

    def start(self, scene: SceneView) -> None:
        """Start feeding ``scene`` (from the app's loop)."""
        self._tasks = [
            asyncio.create_task(self._feed(scene), name="carga-scene-feed"),
            asyncio.create_task(self._poll_jobs(scene), name="carga-scene-jobs"),
        ]

    async def stop_feeding(self) -> None:
        """Stop the feeding tasks."""
        for task in self._tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        self._tasks = []

    async def _feed(self, scene: SceneView) -> None:
        period = 1.0 / self.max_hz
        last_draw = -1.0
        last_layer = last_cloud = last_vda = -1.0
        grid = self.runtime.grid
        reference: object = None
        async for message in self.runtime.subscribe():
            try:
                if message["type"] == "event":
                    scene.notify(str(message["kind"]), str(message["detail"]))
                    continue
                if message["type"] == "job":
                    scene.notify("job", job_line(message))
                    self._jobs_now.set()
                    continue
                now = time.monotonic()
                if message["type"] != "tick" or now - last_draw < period:
                    continue
                last_draw = now
                runtime = self.runtime
                if runtime.grid is not grid:
                    grid = runtime.grid
                    scene.set_map(grid)
                nav = runtime.nav
                obstacles = None
                if now - last_layer >= 0.5:  # the layer changes slowly; sending it is not free
                    last_layer = now
                    obstacles = nav.layer.marked()
                if now - last_vda >= 0.5:  # the order changes slowly too
                    last_vda = now
                    bridge = getattr(self.app.state, "vda5050", None)
                    scene.set_vda5050(bridge.snapshot() if bridge is not None else None)
                particles = None
                if now - last_cloud >= PARTICLES_EVERY_S:
                    last_cloud = now
                    particles = runtime.particles(PARTICLES_DRAWN)
                reference_xy = None
                if nav.mode == "trajectory" and nav.reference is not reference:
                    reference = nav.reference
                    ref = nav.reference
                    if ref is not None:
                        rows = ref.sample_many(np.linspace(0.0, ref.duration_s, 400))
                        reference_xy = rows[:, 1:3]
                scene.update(
                    runtime.state(),
                    runtime.observation,
                    obstacles=obstacles,
                    reference_xy=reference_xy,
                    estopped=runtime.estopped,
                    link_ok=runtime.link_ok,
                    localization=runtime.localization(),
                    particles=particles,
                )
            except Exception:  # a drawing fault must not end the scene's feed
                log.exception("scene update failed")

    async def _poll_jobs(self, scene: SceneView) -> None:
        """Show ``GET /api/v1/jobs`` in the scene; if the console has no jobs route, say so."""
        headers = {}
        if self.app.state.settings.auth != "open":
            token = self.app.state.tokens.add_generated("viewer")
            headers = {"Authorization": f"Bearer {token}"}
        logging.getLogger("httpx").addFilter(_QuietInProcess())
        transport = httpx.ASGITransport(app=self.app)
        async with httpx.AsyncClient(transport=transport, base_url=_IN_PROCESS) as client:
            while True:
                try:
                    reply = await client.get("/api/v1/jobs", headers=headers)
                except Exception:
                    log.exception("jobs poll failed")
                    reply = None
                if reply is not None and reply.status_code == 404:
                    scene.set_jobs(None)
                    return
                if reply is not None and reply.status_code == 200:
                    scene.set_jobs(job_rows(reply.json()))
                self._jobs_now.clear()
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._jobs_now.wait(), self.jobs_every_s)


_IN_PROCESS = "http://in-process.carga"


class _QuietInProcess(logging.Filter):
    """Drops httpx's INFO line for each in-process request (one per job change)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return _IN_PROCESS not in record.getMessage()


def job_line(message: Mapping[str, Any]) -> str:
    """One line about a job event: ``#3 to_pickup: home → dock (detail)``."""
    job = message.get("job") or {}
    where = f"{job.get('pickup', '?')} → {job.get('dropoff', '?')}"
    detail = f" ({message['detail']})" if message.get("detail") else ""
    return f"#{job.get('id', '?')} {message.get('kind', '')}: {where}{detail}"


def job_rows(body: Any) -> list[dict[str, object]]:
    """Rows of a jobs listing: a list of objects, or an object holding one under ``items`` or
    ``jobs``; nested objects are flattened to short strings, lists (histories) left out."""
    if isinstance(body, dict):
        body = body.get("items", body.get("jobs", []))
    rows: list[dict[str, object]] = []
    for item in body if isinstance(body, list) else []:
        if isinstance(item, dict):
            rows.append({k: _cell(v) for k, v in item.items() if not isinstance(v, list)})
    return rows


def _cell(value: object) -> object:
    if isinstance(value, dict):
        if "name" in value:
            return value["name"]
        return ", ".join(f"{k}={v}" for k, v in value.items())
    if isinstance(value, float):
        return round(value, 3)
    return value
