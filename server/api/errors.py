"""carga's exceptions mapped to HTTP statuses, in one place."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from core.errors import (
    CargaError,
    GoalOccupied,
    MapFormatError,
    NoPath,
    OutOfMap,
    PlanningTimeout,
    RobotLinkError,
    StartOccupied,
)

#: Status for each error kind; the first matching class in this order wins.
STATUS_BY_ERROR: tuple[tuple[type[CargaError], int], ...] = (
    (StartOccupied, 422),
    (GoalOccupied, 422),
    (OutOfMap, 422),
    (MapFormatError, 422),
    (NoPath, 409),
    (PlanningTimeout, 504),
    (RobotLinkError, 503),
)


def status_for(err: CargaError) -> int:
    """The HTTP status that reports ``err``."""
    for cls, status in STATUS_BY_ERROR:
        if isinstance(err, cls):
            return status
    return 400


async def _carga_error_handler(_request: Request, err: Exception) -> JSONResponse:
    assert isinstance(err, CargaError)
    return JSONResponse(status_code=status_for(err), content={"kind": err.kind, "detail": str(err)})


def install_error_handlers(app: FastAPI) -> None:
    """Answer every ``CargaError`` with its status and ``{"kind", "detail"}``."""
    app.add_exception_handler(CargaError, _carga_error_handler)
