"""Typed FastAPI dependencies: who is calling and what they may do.

Every dependency is a coroutine function although none waits: FastAPI runs a plain function
dependency in its thread pool, and two such hops per request (each a thread wake-up and a
fight for the interpreter lock with the loop) were much of a REST answer's cost and tail.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, HTTPException, Request, WebSocket, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.api.auth import Permission, Principal, TokenStore
from server.runtime import Runtime
from server.settings import Settings

_bearer = HTTPBearer(auto_error=False)


async def get_settings(request: Request) -> Settings:
    """The app's settings."""
    settings: Settings = request.app.state.settings
    return settings


async def get_runtime(request: Request) -> Runtime:
    """The navigation runtime."""
    runtime: Runtime = request.app.state.runtime
    return runtime


def _principal_for(token: str | None, settings: Settings, tokens: TokenStore) -> Principal | None:
    if settings.auth == "open":
        return Principal("admin")
    if not token:
        return None
    return tokens.authenticate(token)


async def get_principal(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> Principal:
    """The caller, from its bearer token; 401 without a valid one."""
    principal = _principal_for(
        credentials.credentials if credentials else None,
        request.app.state.settings,
        request.app.state.tokens,
    )
    if principal is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail="missing or invalid bearer token: send 'Authorization: Bearer <token>'",
            headers={"WWW-Authenticate": "Bearer"},
        )
    return principal


def require(permission: Permission) -> Callable[..., Awaitable[Principal]]:
    """A dependency that admits only roles holding ``permission`` (403 otherwise)."""

    async def check(principal: Annotated[Principal, Depends(get_principal)]) -> Principal:
        if not principal.may(permission):
            raise HTTPException(
                status.HTTP_403_FORBIDDEN,
                detail=f"role {principal.role!r} may not {permission}; use a token with that right",
            )
        return principal

    return check


def websocket_principal(websocket: WebSocket) -> Principal | None:
    """The caller of a WebSocket, from ``?token=`` or the Authorization header."""
    token = websocket.query_params.get("token")
    header = websocket.headers.get("authorization", "")
    if not token and header.lower().startswith("bearer "):
        token = header[7:].strip()
    return _principal_for(token, websocket.app.state.settings, websocket.app.state.tokens)


SettingsDep = Annotated[Settings, Depends(get_settings)]
RuntimeDep = Annotated[Runtime, Depends(get_runtime)]
Reader = Annotated[Principal, Depends(require("read"))]
Driver = Annotated[Principal, Depends(require("drive"))]
PlanUser = Annotated[Principal, Depends(require("plan"))]
JobsWriter = Annotated[Principal, Depends(require("jobs"))]
MapsAdmin = Annotated[Principal, Depends(require("maps"))]
