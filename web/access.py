"""Who may do what in the scene: rights per viser client, from a bearer token.

A client gets its rights from the token in its websocket URL (the dashboard embeds the scene
as ``…/?websocket=ws://host:port/?token=…``) or from the sign-in box the scene shows it.
Without an ``authorize`` callable (the console's open mode) every client may do everything.
"""

from __future__ import annotations

import logging
import urllib.parse
from collections.abc import Callable

import viser

log = logging.getLogger("carga.web")

#: token → (role, rights) or None for an unknown token.
Authorize = Callable[[str], "tuple[str, frozenset[str]] | None"]

_WHAT = {"read": "watch", "drive": "drive the robot", "maps": "change maps", "jobs": "edit jobs"}


def handshake_token(server: viser.ViserServer, client_id: int) -> str | None:
    """The ``token`` query parameter of a client's websocket handshake, if any.

    viser 1.1.1 keeps no public record of the handshake; this reads its connection table
    (viser is pinned exactly for this and the wire-level tests). Returns None when that
    table is not where it was.
    """
    try:
        request = server._websock_server._live_connections[client_id].request
    except (AttributeError, KeyError):
        return None
    if request is None:
        return None
    path = request.path
    values = urllib.parse.parse_qs(urllib.parse.urlsplit(path).query).get("token")
    return values[0] if values else None


class Access:
    """Rights per connected client; :meth:`may` checks one and tells the client if not."""

    def __init__(self, server: viser.ViserServer, authorize: Authorize | None) -> None:
        self._server = server
        self._authorize = authorize
        self._grants: dict[int, tuple[str, frozenset[str]]] = {}
        if authorize is not None:
            server.on_client_connect(self._connected)
            server.on_client_disconnect(self._disconnected)

    @property
    def open(self) -> bool:
        """Whether every client may do everything."""
        return self._authorize is None

    def role(self, client_id: int) -> str | None:
        """The role a client signed in with (``admin`` in open mode, None if not signed in)."""
        if self._authorize is None:
            return "admin"
        grant = self._grants.get(client_id)
        return grant[0] if grant else None

    def may(self, client: viser.ClientHandle | None, right: str) -> bool:
        """Whether ``client`` holds ``right``; if not, it is told how to get it."""
        if self._authorize is None:
            return True
        if client is None:
            return False
        grant = self._grants.get(client.client_id)
        if grant is not None and right in grant[1]:
            return True
        who = f"role {grant[0]!r}" if grant else "this session (not signed in)"
        client.add_notification(
            "Not allowed",
            f"{who} may not {_WHAT.get(right, right)}; sign in with a token that may "
            "(the dashboard's login, or Access → Sign in here).",
            color="yellow",
            auto_close_seconds=6.0,
        )
        return False

    def _sign_in(self, client: viser.ClientHandle, token: str) -> bool:
        assert self._authorize is not None
        grant = self._authorize(token) if token else None
        if grant is None:
            self._grants.pop(client.client_id, None)
            return False
        self._grants[client.client_id] = grant
        return True

    def _disconnected(self, client: viser.ClientHandle) -> None:
        self._grants.pop(client.client_id, None)

    def _connected(self, client: viser.ClientHandle) -> None:
        token = handshake_token(self._server, client.client_id)
        signed = self._sign_in(client, token) if token else False
        # a per-client box: what one client types never reaches another
        with client.gui.add_folder("Access", order=-100, expand_by_default=not signed):
            who = client.gui.add_markdown(self._who(client.client_id))
            box = client.gui.add_text("Token", "", hint="a bearer token from CARGA_TOKENS")
            button = client.gui.add_button("Sign in")

        @button.on_click
        def _(_: viser.GuiEvent) -> None:
            ok = self._sign_in(client, box.value.strip())
            box.value = ""  # type: ignore[misc]
            who.content = self._who(client.client_id)
            client.add_notification(
                "Signed in" if ok else "Sign-in failed",
                who.content if ok else "unknown token; ask the admin for one",
                color="green" if ok else "red",
                auto_close_seconds=4.0,
            )

    def _who(self, client_id: int) -> str:
        role = self.role(client_id)
        return f"Signed in as **{role}**." if role else "Not signed in: you can watch only."
