"""``carga sim-server``: serve a simulated P3-DX over TCP the way MobileSim does."""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path

from server.arcos.firmware import SimFirmware
from server.arcos.packets import Identity
from server.arcos.params import P3DX_PARAMS, P3DX_SH_PARAMS
from server.arcos.sim_server import SimServer, SimServerOptions
from server.arcos.sim_world import build_simulated_robot
from server.commands import summary
from server.commands._io import log


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sim-server`` sub-command."""
    p = sub.add_parser(
        "sim-server",
        help=summary("sim-server"),
        description=(
            "Serve the robot side of ARCOS like MobileSim: SYNC/OPEN/CLOSE, SIPs every 100 ms "
            "of simulated time, VEL/RVEL/VEL2/MOVE/HEAD, CONFIG, SIM_SET_POSE/SIM_RESET. "
            "Without --map: an empty 20 x 20 m room with the robot at its centre. ARIA programs "
            "connect with `-rh 127.0.0.1 -rrtp PORT -dncl` (no simulated laser)."
        ),
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8101, help="TCP port (default 8101; 0 = any free)")
    p.add_argument("--map", type=Path, default=None, help="map file (.yaml, .map, image)")
    p.add_argument("--world", type=Path, default=None, help="*.world.yaml with extra obstacles")
    p.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per real second (default 1)"
    )
    p.add_argument(
        "--subtype",
        choices=("p3dx", "p3dx-sh"),
        default="p3dx",
        help="robot subtype reported in SYNC2 (p3dx: x/y in 0.485 mm units; p3dx-sh: mm)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated noise")
    p.add_argument(
        "--allow-sim-exit",
        action="store_true",
        help="obey a client's SIM_EXIT (MobileSim does; off by default: any client could stop it)",
    )
    p.add_argument(
        "--client-timeout",
        type=float,
        default=SimServerOptions().client_timeout_s,
        help="drop a client that sends nothing for this many seconds (default %(default)s, ARIA's)",
    )
    p.set_defaults(run=run)


async def serve(args: argparse.Namespace) -> int:
    """Run the server until SIM_EXIT (or Ctrl-C); returns the exit code."""
    body, start = build_simulated_robot(args.map, args.world, seed=args.seed)
    params = P3DX_SH_PARAMS if args.subtype == "p3dx-sh" else P3DX_PARAMS
    options = SimServerOptions(
        identity=Identity("MobileSim", "Pioneer", args.subtype),
        params=params,
        speed=args.speed,
        allow_exit=args.allow_sim_exit,
        client_timeout_s=args.client_timeout,
    )
    server = SimServer(SimFirmware(body, start), options)
    tcp = await server.serve_tcp(args.host, args.port)
    host, port = tcp.sockets[0].getsockname()[:2]
    log.info(
        "sim-server listening on tcp://%s:%d (robot at %.2f, %.2f, speed x%g)",
        host,
        port,
        start.x,
        start.y,
        args.speed,
    )
    sys.stderr.flush()
    try:
        await server.exited.wait()
    finally:
        tcp.close()
        await server.close()
    return server.exit_code or 0


def run(args: argparse.Namespace) -> int:
    """Entry point of ``carga sim-server``."""
    if not args.speed > 0:
        raise SystemExit("carga sim-server: --speed must be > 0")
    if not args.client_timeout > 0:
        raise SystemExit("carga sim-server: --client-timeout must be > 0 seconds")
    try:
        return asyncio.run(serve(args))
    except KeyboardInterrupt:
        return 0
