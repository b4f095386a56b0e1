"""``GET /api/v1/health``: open to everyone, for load balancers and ``make run`` checks."""

from __future__ import annotations

from functools import cache
from importlib.metadata import version
from typing import Literal

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field

from server.vda5050.work_source import console_work_source

router = APIRouter(tags=["health"])


class HealthPublic(BaseModel):
    """Liveness of the console, and where its robot takes work from."""

    status: Literal["ok"]
    version: str
    auth: str
    work_source: Literal["jobs", "vda5050"] = Field(
        description="who gives the robot its work, one source at a time (CARGA_WORK_SOURCE): "
        "'jobs' (the MES queue; VDA 5050 orders are refused) or 'vda5050' (a master control; "
        "REST goals and jobs are refused with 409)"
    )
    vda5050: Literal["ONLINE", "OFFLINE", "DISABLED"] = Field(
        description="the VDA 5050 link to the broker: DISABLED without CARGA_VDA5050_BROKER, "
        "OFFLINE while (re)connecting"
    )


@cache
def _version() -> str:
    """The installed package's version, read once: the metadata lookup scans the
    installation (about 0.4 ms a request, while load balancers poll this route)."""
    return version("carga")


@router.get("/health", operation_id="get_health", response_model=HealthPublic)
async def get_health(request: Request) -> HealthPublic:
    """The console is up."""
    bridge = getattr(request.app.state, "vda5050", None)
    link = bridge.status()["connection"] if bridge is not None else "DISABLED"
    return HealthPublic(
        status="ok",
        version=_version(),
        auth=request.app.state.settings.auth,
        work_source=console_work_source(request),
        vda5050=link,
    )
