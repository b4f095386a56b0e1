"""The one error body of the console: RFC 9457 problem details (``application/problem+json``).

Every non-2xx answer, whether a route raised it, request validation refused the input, or
the edge guard (``server.api.auth.EdgeGuard``) stopped the request before any route ran, is a
:class:`Problem`. Its ``kind`` is carga's error class (``NoPath``, ``ValidationError``,
``Unauthorized``…), so a client can branch on it without parsing ``detail``.
"""

from __future__ import annotations

from http import HTTPStatus
from typing import Any

from pydantic import BaseModel, Field

#: RFC 9457 §3: the media type of a problem details object in JSON.
PROBLEM_MEDIA_TYPE = "application/problem+json"

#: Problem type URIs: one per kind (RFC 9457 §3.1.1 allows any URI; these are not fetched).
PROBLEM_TYPE_PREFIX = "urn:carga:problem:"


class FieldProblem(BaseModel):
    """One bad field of a request: where it is, what is wrong, and the limit it broke."""

    field: str = Field(description="dotted path of the field, e.g. 'body.goal.x' or 'query.limit'")
    message: str = Field(description="what is wrong with it")
    type: str = Field(description="the validator's error code, e.g. 'less_than_equal'")
    limit: str | None = Field(
        default=None, description="the bound it broke, e.g. '<= 1.2', 'length <= 64', 'finite'"
    )


class Problem(BaseModel):
    """An error answer (RFC 9457 problem details, with carga's ``kind``)."""

    type: str = Field(description="URI of the problem type: urn:carga:problem:<kind>")
    title: str = Field(description="the HTTP status phrase, the same for every problem of a kind")
    status: int = Field(ge=400, le=599, description="the HTTP status of the answer")
    detail: str = Field(description="what went wrong and how to fix it")
    instance: str = Field(description="the path of the request that got this answer")
    kind: str = Field(description="carga's error class, e.g. NoPath, ValidationError, NotFound")
    errors: list[FieldProblem] | None = Field(
        default=None, description="validation errors only: each bad field and its limit"
    )


#: The kind of an error that carries only an HTTP status (a route's HTTPException, a 404 of an
#: unknown path, a 405 of a wrong method).
KIND_BY_STATUS: dict[int, str] = {
    400: "BadRequest",
    401: "Unauthorized",
    403: "Forbidden",
    404: "NotFound",
    405: "MethodNotAllowed",
    409: "Conflict",
    413: "BodyTooLarge",
    422: "ValidationError",
    500: "InternalError",
    503: "Unavailable",
}


def kind_for_status(status: int) -> str:
    """The kind reported for an error known only by its HTTP status."""
    if status in KIND_BY_STATUS:
        return KIND_BY_STATUS[status]
    try:
        return HTTPStatus(status).phrase.title().replace(" ", "").replace("-", "")
    except ValueError:
        return "Error"


def problem_body(
    status: int,
    kind: str,
    detail: str,
    instance: str,
    errors: list[FieldProblem] | None = None,
) -> dict[str, Any]:
    """The JSON object of a problem answer.

    Args:
        status: the HTTP status (4xx or 5xx).
        kind: carga's error class, or a kind of :data:`KIND_BY_STATUS`.
        detail: what went wrong and how to fix it.
        instance: the request's path.
        errors: for validation errors, each bad field.
    """
    try:
        title = HTTPStatus(status).phrase
    except ValueError:
        title = "Error"
    problem = Problem(
        type=PROBLEM_TYPE_PREFIX + kind,
        title=title,
        status=status,
        detail=detail,
        instance=instance,
        kind=kind,
        errors=errors,
    )
    return problem.model_dump(mode="json", exclude_none=True)


def problems(described: dict[int, str]) -> dict[int | str, dict[str, Any]]:
    """A route's ``responses=``: the problem model under each of its own error statuses.

    The statuses every route shares (400 and 403 from the edge, 401 from the token check, 413
    for bodies, 422 for validation) are added to the schema by
    ``server.api.openapi_doc.declare_problems``; a route names only the ones it raises itself.

    Args:
        described: status → when the route answers with it.
    """
    return {status: {"model": Problem, "description": text} for status, text in described.items()}


#: Why a route that hands a request to the navigation loop answers 503.
ROBOT_UNAVAILABLE = (
    "the robot link is down, the robot is emergency-stopped, or the navigation loop is not "
    "running or did not answer in time"
)
