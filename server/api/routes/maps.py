"""Maps: list, upload (validated, size-limited), inspect, image, and choose the active one.

Loading, validating and encoding maps runs in a thread (``asyncio.to_thread``): the event loop
also runs the control loop and its watchdog, which must keep their period meanwhile.
"""

from __future__ import annotations

import asyncio
import io
from typing import Annotated

import numpy as np
from fastapi import APIRouter, File, Form, HTTPException, Request, UploadFile, status
from fastapi.responses import Response
from PIL import Image
from pydantic import WithJsonSchema

from core.maps import OccupancyGrid
from core.maps.grid import FREE, OCCUPIED
from server.api.deps import MapsAdmin, Reader, RuntimeDep, SettingsDep
from server.api.problems import problems
from server.api.schemas import ActiveMapRequest, MapPublic, PoseOut
from server.maps_store import MapEntry, MapStore
from server.runtime import SetMap

router = APIRouter(prefix="/maps", tags=["maps"])

_NO_MAP = "no map with this id (GET /maps lists them)"
#: A form field is absent or a number: a form has no null, so the schema offers none.
_RESOLUTION_SCHEMA = WithJsonSchema(
    {
        "type": "number",
        "exclusiveMinimum": 0,
        "exclusiveMaximum": 100,
        "description": "metres per pixel of an image sent without its YAML (needed then)",
    }
)


def _store(request: Request) -> MapStore:
    store: MapStore = request.app.state.maps
    return store


def _public(entry: MapEntry, grid: OccupancyGrid, active_id: str) -> MapPublic:
    return MapPublic(
        id=entry.id,
        name=grid.name,
        width_m=grid.width_m,
        height_m=grid.height_m,
        resolution_m=grid.resolution_m,
        origin=grid.origin_xy,
        cells=grid.shape,
        stations={n: PoseOut(x=x, y=y, theta=t) for n, (x, y, t) in grid.stations.items()},
        source="builtin" if entry.source == "builtin" else "uploaded",
        active=entry.id == active_id,
    )


async def _entry(store: MapStore, map_id: str) -> MapEntry:
    """The map ``map_id`` (its folder is listed in a thread); 404 naming the known ones."""
    try:
        return await asyncio.to_thread(store.get, map_id)
    except KeyError:
        known = ", ".join(e.id for e in await asyncio.to_thread(store.entries))
        raise HTTPException(
            status.HTTP_404_NOT_FOUND, f"no map {map_id!r}; known: {known}"
        ) from None


@router.get("", operation_id="list_maps", response_model=list[MapPublic])
async def list_maps(request: Request, _: Reader) -> list[MapPublic]:
    """Every built-in and uploaded map."""
    store = _store(request)
    active = request.app.state.active_map

    def listing() -> list[MapPublic]:
        return [_public(e, store.grid(e.id), active) for e in store.entries()]

    return await asyncio.to_thread(listing)


@router.post(
    "",
    operation_id="upload_map",
    response_model=MapPublic,
    status_code=status.HTTP_201_CREATED,
    responses=problems(
        {
            413: "the files are larger than CARGA_MAX_MAP_UPLOAD_BYTES",
            422: "the files are not a map carga reads (the detail names the file and line)",
        }
    ),
)
async def upload_map(
    request: Request,
    settings: SettingsDep,
    _: MapsAdmin,
    files: Annotated[
        list[UploadFile],
        File(min_length=1, description="a .map, a .yaml + image, or an image"),
    ],
    resolution_m: Annotated[float | None, Form(gt=0, lt=100), _RESOLUTION_SCHEMA] = None,
) -> MapPublic:
    """Upload a map; it is loaded (and so validated) before it is kept."""
    limit = settings.max_map_upload_bytes
    data: dict[str, bytes] = {}
    for f in files:
        content = await f.read(limit + 1)
        if sum(len(v) for v in data.values()) + len(content) > limit:
            raise HTTPException(
                status.HTTP_413_CONTENT_TOO_LARGE,
                f"the upload exceeds {limit} bytes (CARGA_MAX_MAP_UPLOAD_BYTES); send less",
            )
        data[f.filename or "map"] = content
    store = _store(request)
    entry = await asyncio.to_thread(store.add, data, resolution_m)
    grid = await asyncio.to_thread(store.grid, entry.id)
    return _public(entry, grid, request.app.state.active_map)


@router.put(
    "/active",
    operation_id="set_active_map",
    response_model=MapPublic,
    responses=problems({404: _NO_MAP, 503: "the navigation loop is not answering"}),
)
async def set_active_map(
    body: ActiveMapRequest, request: Request, runtime: RuntimeDep, _: MapsAdmin
) -> MapPublic:
    """Navigate on another map (the current mission is cancelled)."""
    store = _store(request)
    entry = await _entry(store, body.id)
    grid = await asyncio.to_thread(store.grid, entry.id)
    await runtime.submit(SetMap(grid))
    request.app.state.active_map = entry.id
    return _public(entry, grid, entry.id)


@router.get(
    "/{map_id}",
    operation_id="get_map",
    response_model=MapPublic,
    responses=problems({404: _NO_MAP}),
)
async def get_map(map_id: str, request: Request, _: Reader) -> MapPublic:
    """One map's metadata and stations."""
    store = _store(request)
    entry = await _entry(store, map_id)
    grid = await asyncio.to_thread(store.grid, entry.id)
    return _public(entry, grid, request.app.state.active_map)


@router.get(
    "/{map_id}/image",
    operation_id="get_map_image",
    response_class=Response,
    responses={
        200: {
            "description": "the map as a PNG image",
            "content": {"image/png": {"schema": {"type": "string", "format": "binary"}}},
        },
        **problems({404: _NO_MAP}),
    },
)
async def get_map_image(map_id: str, request: Request, _: Reader) -> Response:
    """The map as a PNG, north up (row 0 of the image is the highest y)."""
    store = _store(request)
    entry = await _entry(store, map_id)
    png = await asyncio.to_thread(lambda: map_png(store.grid(entry.id)))
    return Response(content=png, media_type="image/png")


def map_png(grid: OccupancyGrid) -> bytes:
    """Free white, occupied black, unknown grey; flipped so the image's top is the highest y."""
    shade = np.full(grid.shape, 205, dtype=np.uint8)
    shade[grid.cells == FREE] = 254
    shade[grid.cells == OCCUPIED] = 0
    buf = io.BytesIO()
    Image.fromarray(np.flipud(shade)).save(buf, format="PNG")
    return buf.getvalue()
