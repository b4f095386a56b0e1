"""Bearer-token authentication with roles.

Roles and what they may do (every role may read what a viewer reads):

========  =========================================
viewer    read state, maps, runs, jobs
operator  + drive the robot, start and cancel missions
mes       + create and cancel transport jobs
admin     everything, including maps and settings
========  =========================================

Tokens are kept only as SHA-256 digests and compared in constant time.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from typing import Literal

Role = Literal["viewer", "operator", "mes", "admin"]
Permission = Literal["read", "drive", "jobs", "maps"]

ROLE_PERMISSIONS: dict[Role, frozenset[Permission]] = {
    "viewer": frozenset({"read"}),
    "operator": frozenset({"read", "drive"}),
    "mes": frozenset({"read", "jobs"}),
    "admin": frozenset({"read", "drive", "jobs", "maps"}),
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
