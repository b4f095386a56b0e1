"""Run logs of missions: list, one, and the per-tick CSV."""

from __future__ import annotations

import asyncio
from dataclasses import asdict
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, status
from fastapi.responses import FileResponse

from server.api.deps import Reader, RuntimeDep
from server.api.problems import problems
from server.api.schemas import RunPublic

router = APIRouter(prefix="/runs", tags=["runs"])

_NO_RUN = "no run with this id (GET /runs lists them)"


@router.get("", operation_id="list_runs", response_model=list[RunPublic])
async def list_runs(
    runtime: RuntimeDep,
    _: Reader,
    limit: Annotated[int, Query(ge=1, le=500, description="the most runs to list")] = 50,
) -> list[RunPublic]:
    """The newest runs first."""
    runs = await asyncio.to_thread(runtime.runs.list)  # file reads stay off the control loop
    return [RunPublic(**vars(r)) for r in runs[:limit]]  # a shallow view: nothing is changed


@router.get(
    "/{run_id}",
    operation_id="get_run",
    response_model=RunPublic,
    responses=problems({404: _NO_RUN}),
)
async def get_run(run_id: str, runtime: RuntimeDep, _: Reader) -> RunPublic:
    """One run's summary."""
    info = await asyncio.to_thread(runtime.runs.get, run_id)
    if info is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no run {run_id!r}; see GET /api/v1/runs")
    return RunPublic(**asdict(info))


@router.get(
    "/{run_id}/log.csv",
    operation_id="get_run_log",
    response_class=FileResponse,
    responses={
        200: {
            "description": "one CSV row per tick, with a header row",
            "content": {"text/csv": {"schema": {"type": "string"}}},
        },
        **problems({404: _NO_RUN}),
    },
)
async def get_run_log(run_id: str, runtime: RuntimeDep, _: Reader) -> FileResponse:
    """Every tick of the run: reference, odometric pose, command, wheel speeds, sonar."""
    path = runtime.runs.csv_path(run_id)
    if path is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no run {run_id!r}; see GET /api/v1/runs")
    return FileResponse(path, media_type="text/csv", filename=f"{run_id}.csv")
