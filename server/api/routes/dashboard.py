"""The dashboard at ``/``: the page, its static files, its settings, and the scene relay.

The 3-D scene is viser's own server on its own port. The dashboard embeds it either
directly (``CARGA_SCENE_EMBED=direct``: an iframe on ``http://<host>:<viser port>/``) or
through this app (``relay``: the viser client page is served at ``/viser/`` and its websocket
is relayed byte for byte to viser on loopback, so the console needs one port and the relay
checks the token). The composition root passes the paths, since ``server`` does not import
``web``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from pathlib import Path
from typing import Literal

import websockets
from fastapi import APIRouter, HTTPException, Request, WebSocket, status
from fastapi.responses import FileResponse, Response
from pydantic import BaseModel, Field
from websockets.asyncio.client import connect

from server.api.deps import Reader, websocket_principal
from server.api.problems import problems

log = logging.getLogger("carga.dashboard")

_MEDIA = {".html": "text/html", ".js": "text/javascript", ".css": "text/css",
          ".png": "image/png", ".svg": "image/svg+xml"}  # fmt: skip
_HTML = {"content": {"text/html": {"schema": {"type": "string"}}}}


class SceneConfig(BaseModel):
    """Where the dashboard finds the 3-D scene."""

    mode: Literal["direct", "relay"] = Field(description="iframe on the scene's port, or relayed")
    port: int = Field(description="the scene's own port")


class DashboardConfig(BaseModel):
    """What the page needs before login."""

    auth: str = Field(description="'tokens' or 'open'")
    scene: SceneConfig | None = Field(description="null: no scene is served")


class WhoAmI(BaseModel):
    """The caller's role."""

    role: Literal["viewer", "operator", "mes", "admin"]


def router(static_dir: Path, viser_client: Path | None) -> APIRouter:
    """The dashboard's routes.

    Args:
        static_dir: the page and its scripts (``index.html`` and what it loads).
        viser_client: viser's bundled client page, for the relay (None: no relay).
    """
    r = APIRouter(tags=["dashboard"])
    files = {p.name: p for p in static_dir.iterdir() if p.suffix in _MEDIA}
    static_media = {m: {"schema": {"type": "string"}} for m in sorted(set(_MEDIA.values()))}

    @r.get("/", operation_id="get_dashboard", response_class=FileResponse,
           responses={200: {"description": "the dashboard page", **_HTML}})  # fmt: skip
    async def index() -> FileResponse:
        """The dashboard page (jobs, robot state, telemetry charts, the scene)."""
        return FileResponse(static_dir / "index.html", media_type="text/html")

    @r.get(
        "/static/{name}",
        operation_id="get_static_file",
        response_class=FileResponse,
        responses={
            200: {"description": "a script, style sheet or image", "content": static_media},
            **problems({404: "no static file of this name"}),
        },
    )
    async def static(name: str) -> FileResponse:
        """One of the page's files (scripts, style sheets, images)."""
        path = files.get(name)
        if path is None:
            raise HTTPException(status.HTTP_404_NOT_FOUND, f"no static file {name!r}")
        return FileResponse(path, media_type=_MEDIA[path.suffix])

    @r.get("/dashboard/config.json", operation_id="get_dashboard_config")
    async def config(request: Request) -> DashboardConfig:
        """What the page needs before login: the auth mode and where the scene is."""
        settings = request.app.state.settings
        port = getattr(request.app.state, "scene_port", None)
        scene = None if port is None else SceneConfig(mode=settings.scene_embed, port=port)
        return DashboardConfig(auth=settings.auth, scene=scene)

    @r.get("/dashboard/whoami", operation_id="whoami")
    async def whoami(principal: Reader) -> WhoAmI:
        """The caller's role (the page enables what the role may do)."""
        return WhoAmI(role=principal.role)

    @r.get(
        "/viser/",
        operation_id="get_scene_page",
        response_class=FileResponse,
        responses={
            200: {"description": "viser's client page", **_HTML},
            **problems({404: "the scene is not running on this console"}),
        },
    )
    async def viser_page(request: Request) -> Response:
        """The 3-D scene's page, for the relay (``CARGA_SCENE_EMBED=relay``)."""
        if viser_client is None or getattr(request.app.state, "scene_port", None) is None:
            raise HTTPException(status.HTTP_404_NOT_FOUND, "the scene is not served")
        return FileResponse(viser_client, media_type="text/html")

    @r.websocket("/viser")
    async def viser_relay(websocket: WebSocket) -> None:
        await relay(websocket)

    return r


async def relay(websocket: WebSocket) -> None:
    """Relay one viser client's websocket to the scene on loopback (query string included,
    so the scene sees the client's token too)."""
    port = getattr(websocket.app.state, "scene_port", None)
    if port is None:
        await websocket.close(code=status.WS_1011_INTERNAL_ERROR, reason="no scene")
        return
    if websocket_principal(websocket) is None:
        await websocket.close(code=status.WS_1008_POLICY_VIOLATION, reason="invalid token")
        return
    offered = websocket.scope.get("subprotocols", [])
    protocols = [p for p in offered if p.startswith("viser-v")]
    query = websocket.url.query
    url = f"ws://127.0.0.1:{port}/" + (f"?{query}" if query else "")
    try:
        upstream = await connect(
            url,
            subprotocols=protocols or None,
            max_size=None,
            compression=None,
            open_timeout=5,
        )
    except (OSError, websockets.exceptions.WebSocketException) as err:
        log.warning("scene relay: cannot reach the scene: %s", err)
        await websocket.close(code=status.WS_1011_INTERNAL_ERROR, reason="scene unreachable")
        return
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def down() -> None:
        async for message in upstream:
            if isinstance(message, bytes):
                await websocket.send_bytes(message)
            else:
                await websocket.send_text(message)

    async def up() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text") or "")

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        await upstream.close()
        with contextlib.suppress(RuntimeError):
            await websocket.close()
