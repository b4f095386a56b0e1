"""carga's exceptions mapped to HTTP statuses, in one place, each answered as a problem.

Every error answer is a :class:`server.api.problems.Problem` (RFC 9457): route errors
(``CargaError`` and ``HTTPException``), request validation, timeouts and anything unexpected
(500, without a traceback); the edge guard sends the same body.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from core.errors import (
    CargaError,
    GoalOccupied,
    InvalidOption,
    InvalidParameter,
    MapFormatError,
    NoPath,
    OutOfMap,
    PlanningError,
    PlanningTimeout,
    RobotLinkError,
    StartOccupied,
)
from server.api.openapi_doc import declare_problems
from server.api.problems import (
    PROBLEM_MEDIA_TYPE,
    FieldProblem,
    kind_for_status,
    problem_body,
)
from server.jobs.errors import InvalidJob, JobConflict, JobNotFound, JobStoreUnavailable
from server.vda5050.work_source import WorkSourceBusy

log = logging.getLogger("carga.api")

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
    (PlanningError, 500),  # a planner failed in a way it has no name for (a bug, memory)
    (RobotLinkError, 503),
    (InvalidJob, 422),
    (JobNotFound, 404),
    (JobConflict, 409),
    (JobStoreUnavailable, 503),
    (WorkSourceBusy, 409),  # a VDA 5050 master owns the robot
)

#: The bound a validation error broke, from the validator's context: key → how it reads.
_LIMIT_TEXT: dict[str, str] = {
    "ge": ">= {}",
    "gt": "> {}",
    "le": "<= {}",
    "lt": "< {}",
    "min_length": "length >= {}",
    "max_length": "length <= {}",
    "multiple_of": "multiple of {}",
    "pattern": "matches {}",
    "expected": "one of {}",
}


def status_for(err: CargaError) -> int:
    """The HTTP status that reports ``err``."""
    for cls, status in STATUS_BY_ERROR:
        if isinstance(err, cls):
            return status
    return 400


def problem_response(
    request: Request,
    status: int,
    kind: str,
    detail: str,
    errors: list[FieldProblem] | None = None,
    headers: dict[str, str] | None = None,
) -> JSONResponse:
    """A problem answer to ``request``."""
    return JSONResponse(
        problem_body(status, kind, detail, request.url.path, errors),
        status_code=status,
        headers=headers,
        media_type=PROBLEM_MEDIA_TYPE,
    )


def field_problems(raw: list[Any]) -> list[FieldProblem]:
    """Pydantic's validation errors as :class:`FieldProblem` (field path, message, limit)."""
    out: list[FieldProblem] = []
    for e in raw:
        ctx = e.get("ctx") or {}
        limit = next(
            (text.format(ctx[key]) for key, text in _LIMIT_TEXT.items() if key in ctx), None
        )
        if limit is None and e.get("type") == "finite_number":
            limit = "finite"
        out.append(
            FieldProblem(
                field=".".join(str(part) for part in e.get("loc", ())),
                message=str(e.get("msg", "invalid")),
                type=str(e.get("type", "value_error")),
                limit=limit,
            )
        )
    return out


async def _carga_error_handler(request: Request, err: Exception) -> JSONResponse:
    assert isinstance(err, CargaError)
    return problem_response(request, status_for(err), err.kind, str(err))


async def _validation_handler(request: Request, err: Exception) -> JSONResponse:
    assert isinstance(err, RequestValidationError)
    errors = field_problems(list(err.errors()))
    shown = "; ".join(
        f"{e.field}: {e.message}" + (f" ({e.limit})" if e.limit else "") for e in errors[:5]
    )
    more = f"; and {len(errors) - 5} more" if len(errors) > 5 else ""
    detail = f"the request is invalid: {shown}{more}" if errors else "the request is invalid"
    return problem_response(request, 422, "ValidationError", detail, errors)


async def _http_error_handler(request: Request, err: Exception) -> JSONResponse:
    assert isinstance(err, StarletteHTTPException)
    detail = err.detail if isinstance(err.detail, str) else str(err.detail)
    headers = dict(err.headers) if err.headers else None
    return problem_response(
        request, err.status_code, kind_for_status(err.status_code), detail, headers=headers
    )


async def _timeout_handler(request: Request, err: Exception) -> JSONResponse:
    log.warning("%s %s timed out: %r", request.method, request.url.path, err)
    return problem_response(
        request,
        503,
        "Timeout",
        "the console did not answer this request in time (its navigation loop may be busy "
        "or stalled); it may still be carried out: check its state (e.g. GET /navigation) "
        "before retrying",
    )


async def _internal_error_handler(request: Request, err: Exception) -> JSONResponse:
    log.error("%s %s failed", request.method, request.url.path, exc_info=err)
    return problem_response(
        request,
        500,
        "InternalError",
        f"the console failed on this request ({type(err).__name__}); the error is logged "
        "on the console: report it with the request",
    )


def install_error_handlers(app: FastAPI) -> None:
    """Answer every error with a problem (``application/problem+json``) and declare the
    problems in the app's OpenAPI document (every route, every status it can return)."""
    app.add_exception_handler(CargaError, _carga_error_handler)
    app.add_exception_handler(RequestValidationError, _validation_handler)
    app.add_exception_handler(StarletteHTTPException, _http_error_handler)
    app.add_exception_handler(TimeoutError, _timeout_handler)
    app.add_exception_handler(Exception, _internal_error_handler)
    declare_problems(app)
