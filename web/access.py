"""Who may do what in the scene: rights per viser client, from a bearer token.

A client gets its rights from the token in its websocket URL (the dashboard embeds the scene
as ``…/?websocket=ws://host:port/?token=…``) or from the sign-in box the scene shows it.
Until then it sees the scene and that box only. Each change of a client's rights (connect,
sign-in, sign-out) is reported to ``on_change``, which builds that client's own GUI.
Without an ``authorize`` callable (the console's open mode) every client is admin.
"""

from __future__ import annotations

import logging
import threading
import urllib.parse
from collections.abc import Callable

import viser

log = logging.getLogger("carga.web")

#: token → (role, rights) or None for an unknown token.
Authorize = Callable[[str], "tuple[str, frozenset[str]] | None"]
#: Called (from a viser worker thread) when a client's rights changed.
OnChange = Callable[[viser.ClientHandle], None]

#: Every right of the console's roles (what open mode grants).
ALL_RIGHTS = frozenset({"read", "drive", "plan", "maps", "jobs"})
_WHAT = {"read": "watch", "drive": "drive the robot", "plan": "plan paths", "maps": "change maps",
         "jobs": "edit jobs"}  # fmt: skip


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
    """Rights per connected client; :meth:`may` checks one and tells the client if not.

    Args:
        server: the viser server whose clients sign in.
        authorize: token → (role, rights); None makes every client admin.
        on_change: told each time a client's rights change (and once when it connects).
    """

    def __init__(
        self, server: viser.ViserServer, authorize: Authorize | None, on_change: OnChange
    ) -> None:
        self._server = server
        self._authorize = authorize
        self._on_change = on_change
        self._lock = threading.Lock()
        self._grants: dict[int, tuple[str, frozenset[str]]] = {}
        self._boxes: dict[int, viser.GuiFolderHandle] = {}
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

    def rights(self, client_id: int) -> frozenset[str]:
        """What a client may do (nothing before it signed in)."""
        if self._authorize is None:
            return ALL_RIGHTS
        grant = self._grants.get(client_id)
        return grant[1] if grant else frozenset()

    def may(self, client: viser.ClientHandle | None, right: str) -> bool:
        """Whether ``client`` holds ``right`` (``"signed-in"``: any role); if not, it is told
        how to get it."""
        if client is None:
            return self._authorize is None
        held = self.rights(client.client_id)
        if held and (right == "signed-in" or right in held):
            return True
        role = self.role(client.client_id)
        who = f"role {role!r}" if role else "this session (not signed in)"
        what = "do this" if right == "signed-in" else _WHAT.get(right, right)
        client.add_notification(
            "Not allowed",
            f"{who} may not {what}; sign in with a token that may "
            "(the dashboard's login, or the scene's Sign in box).",
            color="yellow",
            auto_close_seconds=6.0,
        )
        return False

    # -- signing in -----------------------------------------------------------------------

    def _sign_in(self, client: viser.ClientHandle, token: str) -> bool:
        grant = self._authorize(token) if self._authorize is not None and token else None
        with self._lock:
            if grant is None:
                self._grants.pop(client.client_id, None)
                return False
            self._grants[client.client_id] = grant
        return True

    def _connected(self, client: viser.ClientHandle) -> None:
        token = handshake_token(self._server, client.client_id)
        if self._authorize is not None and token:
            self._sign_in(client, token)
        self._show_box(client)
        self._on_change(client)

    def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._grants.pop(client.client_id, None)
            self._boxes.pop(client.client_id, None)
        self._on_change(client)

    def _show_box(self, client: viser.ClientHandle) -> None:
        """The client's own sign-in box (or who it is, with a sign-out button)."""
        if self._authorize is None:
            return
        with self._lock:
            old = self._boxes.pop(client.client_id, None)
        if old is not None:
            old.remove()
        gui = client.gui
        role = self.role(client.client_id)
        if role is None:
            with gui.add_folder("Access", order=-100) as box:
                gui.add_markdown("Sign in with a token to see the controls; until then you watch.")
                token = gui.add_text("Token", "", hint="a bearer token from CARGA_TOKENS")
                button = gui.add_button("Sign in", icon=viser.Icon.LOGIN)
            button.on_click(lambda _: self._on_sign_in(client, token))
        else:
            with gui.add_folder("Access", order=-100, expand_by_default=False) as box:
                gui.add_markdown(f"Signed in as **{role}**.")
                out = gui.add_button("Sign out", icon=viser.Icon.LOGOUT)
            out.on_click(lambda _: self._on_sign_out(client))
        with self._lock:
            if client.client_id in self._server.get_clients():
                self._boxes[client.client_id] = box
                return
        box.remove()  # the client left while its box was being built

    def _on_sign_in(self, client: viser.ClientHandle, box: viser.GuiTextHandle) -> None:
        ok = self._sign_in(client, box.value.strip())
        box.value = ""  # type: ignore[misc]
        if not ok:
            client.add_notification(
                "Sign-in failed", "unknown token; ask the admin for one", color="red",
                auto_close_seconds=4.0,
            )  # fmt: skip
            return
        client.add_notification(
            "Signed in", f"as {self.role(client.client_id)}", color="green", auto_close_seconds=4.0
        )
        self._show_box(client)
        self._on_change(client)

    def _on_sign_out(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._grants.pop(client.client_id, None)
        self._show_box(client)
        self._on_change(client)
