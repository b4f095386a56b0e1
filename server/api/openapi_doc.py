"""The error answers in the OpenAPI document: every operation, every status it can return.

A route declares the errors it raises itself (``responses=problems({...})``); the ones that
every route shares are added here, by the rule that produces them:

* 400 and 403 from the edge guard (untrusted ``Host``; open auth off loopback, and for
  state-changing requests a foreign ``Origin``), on every operation;
* 401 on every operation that takes a bearer token; 403 also when the role lacks the right;
* 413 on every state-changing operation (bodies over ``CARGA_MAX_BODY_BYTES``);
* 422 on every operation with parameters or a body (request validation).

Every 4xx/5xx answer is then declared as ``application/problem+json`` with the ``Problem``
schema, replacing FastAPI's ``HTTPValidationError`` (which no answer of the console has).
"""

from __future__ import annotations

import json
from typing import Any

from fastapi import FastAPI

from server.api.problems import PROBLEM_MEDIA_TYPE, Problem

_REF = "#/components/schemas/Problem"
_STATE_CHANGING = ("post", "put", "patch", "delete")

#: What the shared statuses mean, for the document.
SHARED: dict[int, str] = {
    400: "the Host header is not one of this console's names (CARGA_TRUSTED_HOSTS)",
    401: "missing or invalid bearer token (send 'Authorization: Bearer <token>')",
    403: "refused: the token's role lacks the right, a state-changing request came from a "
    "foreign Origin, or the console runs with CARGA_AUTH=open and the caller is off loopback",
    413: "the request body is larger than CARGA_MAX_BODY_BYTES",
    422: "the request is invalid: 'errors' names each bad field and the limit it broke",
}


def shared_statuses(method: str, operation: dict[str, Any]) -> list[int]:
    """The statuses every operation like this one can return, whatever its route does."""
    statuses = [400, 403]
    if operation.get("security"):
        statuses.append(401)
    if method in _STATE_CHANGING:
        statuses.append(413)
    if operation.get("parameters") or operation.get("requestBody"):
        statuses.append(422)
    return statuses


def _merge_description(own: str | None, shared: str | None) -> str:
    own = None if own in (None, "", "Validation Error", "Successful Response") else own
    parts = [p for p in (own, shared) if p]
    return "; or ".join(parts) if parts else "error"


def document_operation(method: str, operation: dict[str, Any]) -> None:
    """Declare every error status of one operation as a problem (in place)."""
    responses: dict[str, Any] = operation.setdefault("responses", {})
    for status in shared_statuses(method, operation):
        responses.setdefault(str(status), {})
    for code, response in responses.items():
        if not code.isdigit() or int(code) < 400:
            continue
        status = int(code)
        response["description"] = _merge_description(
            response.get("description"), SHARED.get(status)
        )
        response["content"] = {PROBLEM_MEDIA_TYPE: {"schema": {"$ref": _REF}}}
    operation["responses"] = dict(sorted(responses.items()))


def _problem_components() -> dict[str, Any]:
    schema = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    defs: dict[str, Any] = schema.pop("$defs", {})
    return {**defs, "Problem": schema}


def _drop_unused(doc: dict[str, Any], names: tuple[str, ...]) -> None:
    """Remove component schemas no longer referenced (FastAPI's validation error models)."""
    schemas = doc.get("components", {}).get("schemas", {})
    for name in names:
        schema = schemas.pop(name, None)
        if schema is not None and f'"#/components/schemas/{name}"' in json.dumps(doc):
            schemas[name] = schema


def document(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` (an OpenAPI document) with every error answer declared as a problem."""
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    schemas.update(_problem_components())
    for path_item in doc.get("paths", {}).values():
        for method, operation in path_item.items():
            if isinstance(operation, dict) and "responses" in operation:
                document_operation(method, operation)
    _drop_unused(doc, ("HTTPValidationError", "ValidationError"))
    return doc


def declare_problems(app: FastAPI) -> None:
    """Make ``app.openapi()`` return the document with the problems declared (built once,
    after every router is included, so it sees all of them)."""
    base = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = document(base())
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
