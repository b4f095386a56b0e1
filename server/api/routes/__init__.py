"""One router per resource, gathered in :func:`server.api.routes.api_router`."""

from fastapi import APIRouter

from server.api import health
from server.api.routes import (
    algorithms,
    jobs,
    localization,
    maps,
    navigation,
    robot,
    runs,
    stations,
    telemetry,
)


def api_router() -> APIRouter:
    """Every route under ``/api/v1``."""
    router = APIRouter(prefix="/api/v1")
    router.include_router(health.router)
    for module in (
        maps,
        algorithms,
        navigation,
        robot,
        localization,
        runs,
        telemetry,
        stations,
        jobs,
    ):
        router.include_router(module.router)
    return router
