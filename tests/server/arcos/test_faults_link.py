"""Faults on the link: a server that dies or goes silent mid-motion, a robot reset, and
reconnection with back-off."""

import asyncio
import math
import time

import pytest

from core.errors import RobotLinkError
from server.arcos.client import ArcosClient
from server.arcos.commands import Cmd
from tests.server.arcos.conftest import Served
from tests.server.arcos.faults import driving_client, moving, next_event
from tests.server.arcos.proxy import Proxy


async def test_a_server_killed_mid_motion_is_reported_at_once_and_the_next_connect_works(
    sim: Served,
) -> None:
    proxy = await Proxy(sim.port).start()
    client = await driving_client(proxy.url, loss_timeout_s=0.5)
    lost = asyncio.create_task(next_event(client, "lost", 1.0))
    await asyncio.sleep(0.01)
    killed_at = time.monotonic()
    proxy.kill()
    event = await lost
    assert event.t_s - killed_at < 0.2  # end of stream, not the SIP timeout
    assert "closed the link" in event.detail and "motion commands stopped" in event.detail
    with pytest.raises(RobotLinkError, match="link is lost"):
        await asyncio.wait_for(client.drive(0.3, 0.0), 0.5)  # fails at once, never hangs
    await client.close()
    again = ArcosClient(proxy.url)
    await again.connect()
    assert (await again.next_state()).seq >= 1
    await again.close()
    await proxy.close()


async def test_a_silent_link_is_declared_lost_after_the_timeout_and_motion_stops_at_once(
    sim: Served,
) -> None:
    proxy = await Proxy(sim.port).start()
    client = await driving_client(proxy.url, loss_timeout_s=0.5, keepalive_s=0.2)
    lost = asyncio.create_task(next_event(client, "lost", 2.0))
    await asyncio.sleep(0.01)
    proxy.frozen = True  # the cable is cut: nothing arrives, nothing is refused
    frozen_at = time.monotonic()
    event = await lost
    last_sip = client.state.t_s if client.state else frozen_at
    assert 0.5 <= event.t_s - last_sip <= 0.5 + 0.3  # loss_timeout plus a tick or two
    assert "no SIP for" in event.detail and "STOP sent" in event.detail
    await asyncio.sleep(0.5)  # more than two keep-alive periods
    after = [c for t, c in proxy.sent if t >= event.t_s - 0.001]
    assert after and after[0].number == Cmd.STOP  # told to stop first
    assert not [c for c in after if moving(c)]  # and no motion sent after the loss
    assert not [c for t, c in proxy.sent if t > event.t_s + 0.1]  # silent within a cycle
    await client.close()
    await proxy.close()


async def test_reconnection_with_back_off_keeps_the_pose_and_does_not_resume_motion(
    fast_sim: Served,
) -> None:
    proxy = await Proxy(fast_sim.port).start()
    client = await driving_client(proxy.url, loss_timeout_s=0.5, reconnect=True)
    await client.stop()
    for _ in range(30):
        before = await client.next_state()
    back = asyncio.create_task(next_event(client, "reconnected", 4.0))
    await asyncio.sleep(0.01)
    killed_at = time.monotonic()
    proxy.kill()
    event = await back
    assert "motion stays stopped" in event.detail
    after = await client.next_state()
    assert math.dist((after.pose.x, after.pose.y), (before.pose.x, before.pose.y)) < 0.02
    reconnect_cmds = [c for t, c in proxy.sent if t >= killed_at]
    assert not [c for c in reconnect_cmds if moving(c)]
    await client.drive(0.2, 0.0)  # usable again
    await client.close()
    await proxy.close()


async def test_a_robot_reset_packet_is_a_fault(sim: Served) -> None:
    client = await driving_client(sim.url)
    lost = asyncio.create_task(next_event(client, "lost", 1.0))
    await asyncio.sleep(0.01)
    session = sim.server._session
    assert session is not None
    session.send(bytes.fromhex("FAFB03FF00FF"))
    assert "reset" in (await lost).detail
    await client.close()
