"""``carga serve``: the operator console (API, telemetry and scene) with a robot."""

from __future__ import annotations

import argparse
import errno
import os
import socket
import sys
from pathlib import Path

from core.errors import CargaError
from server.commands import summary
from server.commands._io import log


class PortBusy(CargaError, OSError):
    """A port the console needs is taken."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``serve`` sub-command."""
    p = sub.add_parser(
        "serve",
        help=summary("serve"),
        description=(
            "Serve the console on HOST:PORT with a robot: the in-process simulated P3-DX "
            "(default), an ARCOS simulator (tcp://host:port) or a real robot "
            "(serial:///dev/ttyUSB0). Settings also come from CARGA_* environment variables."
        ),
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    p.add_argument("--robot", default=None, help="sim | tcp://HOST:PORT | serial:///dev/…")
    p.add_argument("--map", type=Path, default=None, help="map to start on (default: courtyard)")
    p.add_argument("--world", type=Path, default=None, help="obstacles the map lacks (sim only)")
    p.add_argument("--sim-speed", type=float, default=None, help="simulated s per wall s")
    p.add_argument("--loop-hz", type=float, default=None, help="navigation loop rate (10)")
    p.add_argument("--no-scene", action="store_true", help="do not serve the viser 3-D scene")
    p.set_defaults(run=run)


def check_port_free(host: str, port: int, what: str) -> None:
    """Fail with a clear message when ``port`` is taken (before anything starts)."""
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as err:
            if err.errno in (errno.EADDRINUSE, errno.EACCES):
                raise PortBusy(
                    f"the {what} port {host}:{port} is in use; stop what holds it or choose "
                    "another port"
                ) from None
            raise


def run(args: argparse.Namespace) -> int:
    """Build the settings, print how to log in, and serve until Ctrl-C."""
    import uvicorn

    from server.app import create_app
    from server.settings import Settings

    overrides: dict[str, object] = {}
    for field, value in (
        ("robot", args.robot),
        ("map_path", args.map),
        ("world_path", args.world),
        ("sim_speed", args.sim_speed),
        ("loop_hz", args.loop_hz),
    ):
        if value is not None:
            overrides[field] = value
    if args.map is not None and args.world is None:
        overrides["world_path"] = None  # a chosen map comes without the courtyard's obstacles
    if args.no_scene:
        overrides["scene"] = False
    try:
        settings = Settings.from_env(None, **overrides)
        if "CARGA_VISER_HOST" not in os.environ and settings.scene_embed == "direct":
            # the browser opens the scene's own port: it listens wherever the API does (in
            # relay mode it stays on loopback, reached only through the signed-in relay)
            settings = Settings.from_env(None, **overrides, viser_host=args.host)
        check_port_free(args.host, args.port, "HTTP")
        if settings.scene:
            check_port_free(settings.viser_host, settings.viser_port, "scene (CARGA_VISER_PORT)")
        app = create_app(settings, api_host=args.host)
    except ValueError as err:
        print(f"carga serve: bad settings: {err}", file=sys.stderr)
        return 2
    url = f"http://{args.host}:{args.port}/"
    if settings.auth == "tokens" and not settings.tokens:
        token = app.state.tokens.add_generated("operator")
        print(
            f"carga: no CARGA_TOKENS set; operator token for this run: {token}\n"
            f"carga: open the console, signed in: {url}#token={token}\n"
            f"carga: or call the API: curl -H 'Authorization: Bearer {token}' {url}api/v1/robot",
            file=sys.stderr,
        )
    log.info("console on %s (API docs at /docs)", url)
    # no permessage-deflate: a browser offers it, and the server would then compress every
    # telemetry message once per client (the same bytes are sent to all; see routes/telemetry)
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning",
                ws_per_message_deflate=False)  # fmt: skip
    return 0
