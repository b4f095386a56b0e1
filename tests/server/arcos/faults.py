"""Helpers shared by the link and stream fault tests."""

import asyncio

from server.arcos.client import ArcosClient, ClientOptions
from server.arcos.commands import Cmd, Command
from server.arcos.state import LinkEvent

MOTION = (Cmd.VEL, Cmd.RVEL, Cmd.VEL2, Cmd.MOVE, Cmd.HEAD, Cmd.DHEAD, Cmd.ROTATE)


def moving(cmd: Command) -> bool:
    return cmd.number in MOTION and cmd.int_arg != 0


async def next_event(client: ArcosClient, kind: str, timeout_s: float) -> LinkEvent:
    async with asyncio.timeout(timeout_s):
        async for event in client.events.subscribe():
            if event.kind == kind:
                return event
    raise AssertionError(f"no {kind!r} event")


async def driving_client(url: str, **options: object) -> ArcosClient:
    client = ArcosClient(url, ClientOptions(**options))  # type: ignore[arg-type]
    await client.connect()
    await client.enable_motors()
    await client.drive(0.3, 0.2)
    for _ in range(3):
        await client.next_state()
    return client
