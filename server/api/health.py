"""``GET /api/v1/health``: open to everyone, for load balancers and ``make run`` checks."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Request
from pydantic import BaseModel

router = APIRouter(tags=["health"])


class HealthPublic(BaseModel):
    """Liveness of the console."""

    status: Literal["ok"]
    version: str
    auth: str


@router.get("/health", operation_id="get_health", response_model=HealthPublic)
async def get_health(request: Request) -> HealthPublic:
    """The console is up."""
    from importlib.metadata import version

    return HealthPublic(status="ok", version=version("carga"), auth=request.app.state.settings.auth)
