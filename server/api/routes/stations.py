"""Stations: the named poses of the active map (pick-up, drop-off, dock, home, goals)."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from pydantic import BaseModel, Field

from core.maps.stations import infer_kind
from server.api.deps import Reader, RuntimeDep

router = APIRouter(prefix="/stations", tags=["stations"])


class StationPublic(BaseModel):
    """A named pose on the active map (metres, radians)."""

    name: str
    x: float = Field(description="x in metres")
    y: float = Field(description="y in metres")
    theta: float = Field(description="heading the robot ends with, in radians")
    kind: Literal["home", "dock", "pickup", "dropoff", "goal"]


@router.get("", operation_id="list_stations", response_model=list[StationPublic])
async def list_stations(runtime: RuntimeDep, _: Reader) -> list[StationPublic]:
    """The stations of the active map, by name; any two distinct ones make a job."""
    grid = runtime.grid
    return [
        StationPublic(
            name=name,
            x=x,
            y=y,
            theta=theta,
            kind=grid.station_kinds.get(name) or infer_kind(name),
        )
        for name, (x, y, theta) in sorted(grid.stations.items())
    ]
