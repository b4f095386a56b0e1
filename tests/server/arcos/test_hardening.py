"""ARCOS hardening: NaN never becomes a speed, SIM_EXIT needs the server's consent, a silent
client does not hold the only session, and commands are refused at once while the link is down."""

import asyncio
import logging
import math
import time

import pytest

from core.errors import RobotLinkError
from server.arcos.client import ArcosClient, ClientOptions
from server.arcos.commands import Cmd
from server.arcos.firmware import SimFirmware
from server.arcos.sim_server import SimServer, SimServerOptions
from server.arcos.sim_world import build_simulated_robot
from server.robots import ArcosRobot, SimRobot
from tests.server.arcos.conftest import Served
from tests.server.arcos.proxy import Proxy


def _last(proxy: Proxy, number: int) -> int | None:
    args = [c.int_arg for _, c in proxy.sent if c.number == number]
    return args[-1] if args else None


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
async def test_a_non_finite_drive_is_a_stop_and_is_logged(
    fast_sim: Served, bad: float, caplog: pytest.LogCaptureFixture
) -> None:
    proxy = await Proxy(fast_sim.port).start()
    client = ArcosClient(proxy.url)
    await client.connect()
    await client.enable_motors()
    await client.drive(0.3, 0.2)
    await asyncio.sleep(0.1)
    assert (_last(proxy, Cmd.VEL), _last(proxy, Cmd.RVEL)) == (300, 11)
    with caplog.at_level(logging.ERROR, logger="carga.arcos"):
        await client.drive(bad, 0.2)
        await client.drive(0.1, bad)
    await asyncio.sleep(0.1)
    assert (_last(proxy, Cmd.VEL), _last(proxy, Cmd.RVEL)) == (0, 0)
    assert [r.message for r in caplog.records].count(
        f"drive({bad}, 0.2): a speed is not finite; sending STOP instead"
    ) == 1
    for _ in range(20):  # the simulator brakes to a stop
        state = await client.next_state()
    assert abs(state.v_mps) < 0.01
    await client.close()
    await proxy.close()


async def test_non_finite_wheel_speeds_are_a_stop(fast_sim: Served) -> None:
    proxy = await Proxy(fast_sim.port).start()
    client = ArcosClient(proxy.url, ClientOptions(command_mode="vel2"))
    await client.connect()
    await client.drive(math.nan, 0.0)
    await client.set_wheels(0.2, math.nan)
    await asyncio.sleep(0.1)
    assert not any(c.number == Cmd.VEL2 for _, c in proxy.sent)
    assert (_last(proxy, Cmd.VEL), _last(proxy, Cmd.RVEL)) == (0, 0)
    await client.close()
    await proxy.close()


async def test_the_in_process_robot_stops_on_nan_too() -> None:
    robot = SimRobot(speed=20.0)
    await robot.connect()
    await robot.drive(0.3, 0.0)
    for _ in range(10):
        await robot.next_observation()
    await robot.drive(math.nan, 0.0)
    await robot.set_wheels(math.inf, 0.0)
    for _ in range(30):
        obs = await robot.next_observation()
    assert math.isfinite(obs.pose.x) and abs(obs.v_mps) < 0.01
    await robot.close()


async def _served(options: SimServerOptions) -> tuple[SimServer, asyncio.Server, int]:
    server = SimServer(SimFirmware(*build_simulated_robot()), options)
    tcp = await server.serve_tcp("127.0.0.1", 0)
    return server, tcp, tcp.sockets[0].getsockname()[1]


@pytest.mark.parametrize("allow_exit", [False, True])
async def test_sim_exit_is_obeyed_only_when_allowed(allow_exit: bool) -> None:
    server, tcp, port = await _served(SimServerOptions(speed=20.0, allow_exit=allow_exit))
    client = ArcosClient(f"tcp://127.0.0.1:{port}")
    await client.connect()
    await client.send(Cmd.SIM_EXIT, 3)
    for _ in range(5):
        await client.next_state()
    assert server.exited.is_set() is allow_exit
    assert server.exit_code == (3 if allow_exit else None)
    await client.close()
    tcp.close()
    await server.close()


async def test_a_silent_client_is_dropped_and_the_next_one_served() -> None:
    server, tcp, port = await _served(SimServerOptions(speed=20.0, client_timeout_s=0.6))
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    opened = time.monotonic()
    # It says nothing: the server hangs up on it after the client timeout.
    assert await asyncio.wait_for(reader.read(), 2.0) == b""
    assert 0.6 <= time.monotonic() - opened < 1.2
    writer.close()
    client = ArcosClient(f"tcp://127.0.0.1:{port}")
    await client.connect()  # the session was freed
    await asyncio.sleep(1.5)  # its keep-alive (every 0.4 s) keeps a talking client on
    assert client.connected and server.sessions_served == 2
    await client.close()
    tcp.close()
    await server.close()


async def test_a_client_that_only_sends_garbage_is_dropped_too() -> None:
    server, tcp, port = await _served(SimServerOptions(speed=20.0, client_timeout_s=0.3))
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    opened = time.monotonic()
    hung_up = False
    while not hung_up and time.monotonic() - opened < 2.0:
        try:
            writer.write(b"\x00garbage")  # never a whole packet: no command
            await writer.drain()
            hung_up = await asyncio.wait_for(reader.read(1), 0.05) == b""
        except TimeoutError:
            continue
        except ConnectionError:
            hung_up = True
    assert hung_up and time.monotonic() - opened < 1.0
    writer.close()
    tcp.close()
    await server.close()


async def test_while_the_link_is_down_commands_are_refused_at_once_with_the_reason() -> None:
    server, tcp, port = await _served(SimServerOptions(speed=20.0))
    robot = ArcosRobot(f"tcp://127.0.0.1:{port}")
    await robot.connect()
    assert robot.link_up
    tcp.close()
    await server.close()  # hangs up on the robot, nobody listens any more
    async with asyncio.timeout(1.0):
        while robot.link_up:
            await asyncio.sleep(0.01)
    started = time.monotonic()
    for call in (robot.drive(0.2, 0.0), robot.stop(), robot.next_observation(2.0)):
        with pytest.raises(RobotLinkError, match="the robot link is lost .*end of stream"):
            await call
    assert time.monotonic() - started < 0.1  # refused, not timed out
    with pytest.raises(RobotLinkError, match="lost .*; reconnecting by itself"):
        await robot.connect()
    await robot.close()
