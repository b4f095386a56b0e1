"""The serial path through a pseudo-terminal pair, the simulator on the other end."""

import asyncio
import logging
import math
import os
import tty
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass

import pytest

from core.errors import RobotLinkError
from server.arcos.client import ArcosClient, ClientOptions
from server.arcos.commands import Cmd, decode_command, encode_command
from server.arcos.firmware import SimFirmware
from server.arcos.framing import StreamParser
from server.arcos.handshake import CLOSE_BAUDS, SyncOptions
from server.arcos.link import FdLink
from server.arcos.sim_server import SimServer, SimServerOptions
from server.arcos.sim_world import build_simulated_robot


@dataclass
class Pty:
    master: int
    slave: int

    @property
    def url(self) -> str:
        return f"serial://{os.ttyname(self.slave)}?baud=9600"


@pytest.fixture
def pty() -> Iterator[Pty]:
    master, slave = os.openpty()
    tty.setraw(slave)  # no echo, no line discipline: a raw serial line
    yield Pty(master, slave)
    for fd in (master, slave):
        try:
            os.close(fd)
        except OSError:
            pass


@pytest.fixture
async def served_pty(pty: Pty) -> AsyncIterator[tuple[Pty, SimServer]]:
    body, start = build_simulated_robot()
    server = SimServer(SimFirmware(body, start), SimServerOptions(speed=5.0))
    link = FdLink(pty.master)
    task = asyncio.create_task(server.serve_link(link))
    yield pty, server
    task.cancel()
    await server.close()


async def test_drive_over_a_serial_line(served_pty: tuple[Pty, SimServer]) -> None:
    pty, server = served_pty
    client = ArcosClient(pty.url)
    ident = await client.connect()
    assert ident.subtype == "p3dx" and client.url.kind == "serial"
    await client.enable_motors()
    start = server.firmware.body.true_pose
    await client.drive(0.3, 0.0)
    for _ in range(20):
        await client.next_state()
    await client.stop()
    for _ in range(25):
        s = await client.next_state()
    moved = server.firmware.body.true_pose.relative_to(start)
    assert moved.x > 0.3
    assert math.hypot(s.pose.x - moved.x, s.pose.y - moved.y) < 0.003
    await client.close()


async def test_a_robot_left_open_by_a_crashed_program_is_closed_and_resynced(
    served_pty: tuple[Pty, SimServer], caplog: pytest.LogCaptureFixture
) -> None:
    pty, server = served_pty
    os.write(pty.slave, encode_command(Cmd.OPEN, 1))  # a program opened it, then died
    await asyncio.sleep(0.3)  # the robot streams SIPs to nobody
    caplog.set_level(logging.INFO, "carga.sim")
    client = ArcosClient(pty.url)
    await client.connect()  # SYNC0 gets a SIP: ARIA's rule sends CLOSE, then syncs again
    assert "client closed the session" in caplog.text
    assert (await client.next_state()).seq >= 1
    await client.close()


async def test_a_silent_serial_robot_gets_arias_retry_bytes(pty: Pty) -> None:
    opts = SyncOptions(reply_timeout_s=0.1)  # ARIA's rules, shorter waits
    client = ArcosClient(pty.url, ClientOptions(sync=opts))
    with pytest.raises(RobotLinkError, match="did not answer SYNC0"):
        await client.connect()
    await client.close()
    os.set_blocking(pty.master, False)
    data = os.read(pty.master, 4096)
    assert data.startswith(b"WMS2\r")  # the radio-modem preamble, serial only
    sent = [decode_command(p) for p in StreamParser().feed(data)]
    numbers = [(c.number, c.arg) for c in sent]
    # 6 SYNC0s; CLOSE 1 at each baud ARIA tries after the 2nd; OPEN 1 after the 4th and 5th
    sync0, close, open_ = (0, None), (2, 1), (1, 1)
    closes = [close] * len(CLOSE_BAUDS)
    assert numbers == [sync0] * 2 + closes + [sync0] * 2 + [open_, sync0, open_, sync0]
