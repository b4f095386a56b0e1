"""A simulator served on 127.0.0.1 (a free port) for the client and protocol tests."""

import asyncio
from collections.abc import AsyncIterator
from dataclasses import dataclass

import pytest

from server.arcos.firmware import SimFirmware
from server.arcos.sim_server import SimServer, SimServerOptions
from server.arcos.sim_world import build_simulated_robot


@dataclass
class Served:
    server: SimServer
    port: int

    @property
    def url(self) -> str:
        return f"tcp://127.0.0.1:{self.port}"


async def serve(speed: float = 1.0, watchdog_s: float = 2.0) -> tuple[Served, asyncio.Server]:
    body, start = build_simulated_robot()
    server = SimServer(
        SimFirmware(body, start), SimServerOptions(speed=speed, watchdog_s=watchdog_s)
    )
    tcp = await server.serve_tcp("127.0.0.1", 0)
    return Served(server, tcp.sockets[0].getsockname()[1]), tcp


@pytest.fixture
async def sim() -> AsyncIterator[Served]:
    served, tcp = await serve()
    yield served
    tcp.close()
    await served.server.close()


@pytest.fixture
async def fast_sim() -> AsyncIterator[Served]:
    """Twenty simulated seconds per real second."""
    served, tcp = await serve(speed=20.0)
    yield served
    tcp.close()
    await served.server.close()
