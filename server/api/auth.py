"""Bearer-token authentication with roles.

Roles and their rights (:data:`ROLE_PERMISSIONS`; the README's "Security and safety" table
says the same):

========  =======================  ===================================================
role      rights                   what they may do
========  =======================  ===================================================
viewer    read                     read state, maps, runs, jobs
operator  read, drive, plan        + drive the robot, start and cancel missions, plan
                                   dry runs (``POST /plan``)
mes       read, jobs               + create and cancel transport jobs
admin     read, drive, plan,       everything, including maps and settings
          jobs, maps
========  =======================  ===================================================

Tokens are kept only as SHA-256 digests and compared in constant time, and masked in logs.
The edge guard (``EdgeGuard``) refuses untrusted hosts, foreign origins, oversized bodies and
unauthenticated uploads before any route reads a byte.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import json
import logging
import re
import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from dataclasses import dataclass
from typing import Any, Literal
from urllib.parse import urlsplit

from server.api.problems import PROBLEM_MEDIA_TYPE, problem_body

Role = Literal["viewer", "operator", "mes", "admin"]
Permission = Literal["read", "drive", "plan", "jobs", "maps"]

#: Each role's rights (``plan``: dry-run plans, which take a worker's core and memory for up
#: to the planner's time limit, so not for every viewer).
ROLE_PERMISSIONS: dict[Role, frozenset[Permission]] = {
    "viewer": frozenset({"read"}),
    "operator": frozenset({"read", "drive", "plan"}),
    "mes": frozenset({"read", "jobs"}),
    "admin": frozenset({"read", "drive", "plan", "jobs", "maps"}),
}


def digest(token: str) -> str:
    """The stored form of a token."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def parse_tokens(spec: str) -> list[tuple[Role, str]]:
    """Parse ``role:secret,role:secret`` into (role, secret) pairs, with a clear error."""
    pairs: list[tuple[Role, str]] = []
    for item in filter(None, (p.strip() for p in spec.split(","))):
        role, sep, secret = item.partition(":")
        if not sep or not secret:
            raise ValueError(f"CARGA_TOKENS entry {item!r} must look like role:secret")
        if role not in ROLE_PERMISSIONS:
            raise ValueError(
                f"CARGA_TOKENS role {role!r} is unknown; use one of {', '.join(ROLE_PERMISSIONS)}"
            )
        if len(secret) < 8:
            raise ValueError(f"CARGA_TOKENS secret for {role!r} is shorter than 8 characters")
        pairs.append((role, secret))
    return pairs


@dataclass(frozen=True)
class Principal:
    """Who made a request."""

    role: Role

    def may(self, permission: Permission) -> bool:
        """Whether this role holds ``permission``."""
        return permission in ROLE_PERMISSIONS[self.role]


class TokenStore:
    """Hashed tokens and their roles."""

    def __init__(self, pairs: list[tuple[Role, str]]) -> None:
        self._by_digest: dict[str, Role] = {digest(secret): role for role, secret in pairs}

    @classmethod
    def from_spec(cls, spec: str) -> TokenStore:
        """Build from a ``CARGA_TOKENS`` string."""
        return cls(parse_tokens(spec))

    def add_generated(self, role: Role) -> str:
        """Create a random token for ``role`` and return it (shown once, stored hashed)."""
        token = secrets.token_urlsafe(24)
        self._by_digest[digest(token)] = role
        return token

    def authenticate(self, token: str) -> Principal | None:
        """The principal of a presented token, or None."""
        presented = digest(token)
        for stored, role in self._by_digest.items():
            if hmac.compare_digest(stored, presented):
                return Principal(role)
        return None

    def __len__(self) -> int:
        return len(self._by_digest)


# -- the edge: what is refused before any route runs -------------------------------------

STATE_CHANGING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
_TOKEN_IN_TEXT = re.compile(r"(?i)(token=|bearer\s+)[^\s&#\"']+")


def mask_tokens(text: str) -> str:
    """``…?token=abcdef…`` and ``Bearer abcdef…`` with the secret cut to its first 4 characters,
    so a log line still tells tokens apart without giving one away."""
    return _TOKEN_IN_TEXT.sub(lambda m: m.group(1) + m.group(0)[len(m.group(1)) :][:4] + "…", text)


class TokenMaskFilter(logging.Filter):
    """A logging filter that masks tokens in a record's message and arguments."""

    def filter(self, record: logging.LogRecord) -> bool:
        """Format the message, mask it and keep it so (the arguments are used up); never drops."""
        message = record.getMessage()
        masked = mask_tokens(message)
        if masked != message:
            record.msg, record.args = masked, ()
        return True


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine's loopback only."""
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def host_name(host_header: str) -> str:
    """The name of a ``Host`` header value, without its port (``[::1]:8000`` → ``::1``)."""
    value = host_header.strip().lower()
    if value.startswith("["):
        return value[1 : value.find("]")] if "]" in value else value
    return value.rsplit(":", 1)[0] if value.count(":") == 1 else value


def origin_netloc(origin: str) -> tuple[str, str]:
    """(scheme, host[:port]) of an origin, the default port left out."""
    parts = urlsplit(origin.strip().lower())
    default = {"http": 80, "https": 443}.get(parts.scheme)
    try:
        port = parts.port
    except ValueError:
        return parts.scheme, "<bad port>"
    host = parts.hostname or ""
    host = f"[{host}]" if ":" in host else host
    return parts.scheme, host if port in (None, default) else f"{host}:{port}"


@dataclass(frozen=True)
class EdgePolicy:
    """What the edge admits.

    Args:
        trusted_hosts: names the console answers to in ``Host`` (``*`` admits any).
        allowed_origins: other browser origins that may change state (the CORS origins).
        max_body_bytes: the largest request body.
        open_auth: ``CARGA_AUTH=open``: only loopback callers are served.
        tokens: the token store, to refuse an unauthenticated body before it is read.
    """

    trusted_hosts: frozenset[str]
    allowed_origins: frozenset[tuple[str, str]]
    max_body_bytes: int
    open_auth: bool
    tokens: TokenStore


Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
AsgiApp = Callable[[Scope, Receive, Send], Awaitable[None]]


class EdgeGuard:
    """Pure ASGI middleware in front of the whole app (API, dashboard, scene relay).

    In this order it refuses: a ``Host`` not in the trusted names (400; DNS rebinding), a
    caller off this machine when auth is open (403), a state-changing request whose
    ``Origin`` is neither the console's own nor a configured CORS origin (403; a web page the
    operator visits cannot drive the robot), a declared body over the cap (413), an API body
    without a valid token (401) — all before a byte of the body is read — and a streamed body
    that grows past the cap (413, reading stops there).
    """

    def __init__(self, app: AsgiApp, policy: EdgePolicy) -> None:
        self.app, self.policy = app, policy

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        refusal = self._refusal(scope, headers)
        if refusal is not None:
            await _refuse(scope, send, *refusal)
            return
        if scope["type"] == "http" and scope["method"] in STATE_CHANGING:
            await self._limited(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _refusal(
        self, scope: Scope, headers: dict[str, str]
    ) -> tuple[int, str, str, dict[str, str]] | None:
        """(status, kind, detail, extra headers) of a request refused on its headers alone."""
        p = self.policy
        host = headers.get("host", "")
        if "*" not in p.trusted_hosts and host_name(host) not in p.trusted_hosts:
            return 400, "UntrustedHost", (
                f"Host {host!r} is not one of the names this console answers to; add it to "
                "CARGA_TRUSTED_HOSTS if it is really this console"
            ), {}  # fmt: skip
        client = scope.get("client")
        if p.open_auth and client and not is_loopback(str(client[0])):
            return 403, "OpenAuthRemote", (
                "this console runs with CARGA_AUTH=open and serves callers on this machine "
                "only; use tokens (CARGA_TOKENS) to serve the network"
            ), {}  # fmt: skip
        method = scope.get("method", "GET")
        origin = headers.get("origin")
        changes_state = method in STATE_CHANGING or scope["type"] == "websocket"
        if changes_state and origin is not None and not self._own_or_allowed(origin, host):
            return 403, "ForeignOrigin", (
                f"requests from the web page at {origin!r} may not change this console's state; "
                "add that origin to CARGA_CORS_ORIGINS if it is a trusted front end"
            ), {}  # fmt: skip
        if scope["type"] != "http" or method not in STATE_CHANGING:
            return None
        length = headers.get("content-length", "")
        if length.strip().isdigit() and int(length) > p.max_body_bytes:
            return 413, "BodyTooLarge", _too_large(int(length), p.max_body_bytes), {}
        has_body = (length.strip().isdigit() and int(length) > 0) or "transfer-encoding" in headers
        if has_body and not p.open_auth and str(scope.get("path", "")).startswith("/api/"):
            auth = headers.get("authorization", "")
            token = auth[7:].strip() if auth.lower().startswith("bearer ") else ""
            if not token or p.tokens.authenticate(token) is None:
                return 401, "Unauthorized", (
                    "missing or invalid bearer token: send 'Authorization: Bearer <token>'"
                ), {"www-authenticate": "Bearer"}  # fmt: skip
        return None

    def _own_or_allowed(self, origin: str, host_header: str) -> bool:
        scheme, netloc = origin_netloc(origin)
        if (scheme, netloc) in self.policy.allowed_origins:
            return True
        _, own = origin_netloc(f"{scheme}://{host_header}")
        return scheme in ("http", "https") and netloc == own

    async def _limited(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Run the app with a receive that counts the body and stops it past the cap."""
        limit = self.policy.max_body_bytes
        received, started, refused = 0, False, False

        async def limited_receive() -> Message:
            nonlocal received, refused
            message = await receive()
            if message["type"] == "http.request" and not refused:
                received += len(message.get("body", b""))
                if received > limit:
                    refused = True
                    if not started:
                        await _refuse(scope, send, 413, "BodyTooLarge", _too_large(received, limit))
                    return {"type": "http.disconnect"}
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if refused:
                return  # the 413 was the answer; the app's own reply is dropped
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, limited_receive, guarded_send)
        except Exception:
            if not refused:
                raise  # the app failing on the cut-off body is expected; anything else is not


def _too_large(size_bytes: int, limit_bytes: int) -> str:
    return (
        f"the request body has {'more than ' if size_bytes > limit_bytes else ''}"
        f"{size_bytes:,} bytes; the limit is {limit_bytes:,} (CARGA_MAX_BODY_BYTES)"
    )


async def _refuse(
    scope: Scope,
    send: Send,
    status: int,
    kind: str,
    detail: str,
    extra: dict[str, str] | None = None,
) -> None:
    """Answer with the API's problem body (or close a WebSocket with a policy violation)."""
    if scope["type"] == "websocket":
        await send({"type": "websocket.close", "code": 1008, "reason": detail[:120]})
        return
    problem = problem_body(status, kind, detail, str(scope.get("path", "/")))
    body = json.dumps(problem).encode("utf-8")
    headers = [
        (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
        (b"content-length", str(len(body)).encode()),
    ]
    headers += [(k.encode(), v.encode()) for k, v in (extra or {}).items()]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
