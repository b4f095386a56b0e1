"""carga's exceptions mapped to HTTP statuses, in one place."""

from __future__ import annotations

import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from core.errors import (
    CargaError,
    GoalOccupied,
    InvalidOption,
    InvalidParameter,
    MapFormatError,
    NoPath,
    OutOfMap,
    PlanningTimeout,
    RobotLinkError,
    StartOccupied,
)
from server.jobs.errors import InvalidJob, JobConflict, JobNotFound, JobStoreUnavailable

#: Status for each error kind; the first matching class in this order wins.
STATUS_BY_ERROR: tuple[tuple[type[CargaError], int], ...] = (
    (StartOccupied, 422),
    (GoalOccupied, 422),
    (OutOfMap, 422),
    (MapFormatError, 422),
    (InvalidOption, 422),
    (InvalidParameter, 422),
    (NoPath, 409),
    (PlanningTimeout, 422),  # the budget ran out: the message says which to raise
    (RobotLinkError, 503),
    (InvalidJob, 422),
    (JobNotFound, 404),
    (JobConflict, 409),
    (JobStoreUnavailable, 503),
)


ERROR_MEDIA_TYPE = "application/json"
"""The media type of every error body."""


def error_body(kind: str, detail: Any) -> dict[str, Any]:
    """The one shape of an error response: ``{"kind": <error class>, "detail": <what to fix>}``.

    Route errors and the edge's refusals (``server.api.auth.EdgeGuard``) both use it.
    """
    return {"kind": kind, "detail": detail}


def status_for(err: CargaError) -> int:
    """The HTTP status that reports ``err``."""
    for cls, status in STATUS_BY_ERROR:
        if isinstance(err, cls):
            return status
    return 400


async def _carga_error_handler(_request: Request, err: Exception) -> JSONResponse:
    assert isinstance(err, CargaError)
    return JSONResponse(status_code=status_for(err), content=error_body(err.kind, str(err)))


def _json_safe(value: Any) -> Any:
    """Non-finite floats as strings, so an error about a NaN can itself be sent as JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


async def _validation_handler(_request: Request, err: Exception) -> JSONResponse:
    assert isinstance(err, RequestValidationError)
    errors = _json_safe(jsonable_encoder(err.errors(), custom_encoder={float: lambda f: f}))
    return JSONResponse(status_code=422, content=error_body("ValidationError", errors))


def install_error_handlers(app: FastAPI) -> None:
    """Answer every ``CargaError`` with its status and ``{"kind", "detail"}``, and request
    validation errors with 422 (safe even when the bad input was a NaN)."""
    app.add_exception_handler(CargaError, _carga_error_handler)
    app.add_exception_handler(RequestValidationError, _validation_handler)
