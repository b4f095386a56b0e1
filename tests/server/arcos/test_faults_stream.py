"""Faults in the byte stream: garbage injected, packets in pieces, a slow server."""

import itertools
import math
import time

import pytest

from core.errors import RobotLinkError
from server.arcos.client import ArcosClient, ClientOptions
from server.arcos.handshake import SyncOptions
from tests.server.arcos.conftest import Served
from tests.server.arcos.faults import driving_client
from tests.server.arcos.proxy import Proxy


async def test_garbage_in_the_stream_is_skipped_and_counted(fast_sim: Served) -> None:
    proxy = await Proxy(fast_sim.port, garbage_prob=0.3).start()
    client = await driving_client(proxy.url)
    states = [await client.next_state() for _ in range(60)]
    assert client.connected and client.parser.stats.garbage_bytes > 200
    seqs = [s.seq for s in states]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    # the pose still follows the server's odometry (no bogus jumps from corrupted bytes)
    steps = [
        math.dist((a.pose.x, a.pose.y), (b.pose.x, b.pose.y)) for a, b in itertools.pairwise(states)
    ]
    assert max(steps) < 0.15
    await client.close()
    await proxy.close()


async def test_packets_arriving_a_few_bytes_at_a_time_work(sim: Served) -> None:
    proxy = await Proxy(sim.port, dribble=True).start()
    client = await driving_client(proxy.url)
    for _ in range(5):
        s = await client.next_state()
    assert s.v_mps > 0.05 and client.parser.stats.bad_checksums == 0
    await client.close()
    await proxy.close()


async def test_a_slow_server_still_connects_and_streams(sim: Served) -> None:
    proxy = await Proxy(sim.port, delay_s=0.15).start()  # replies lag more than a cycle
    client = await driving_client(proxy.url, loss_timeout_s=1.0)
    got = [await client.next_state(1.0) for _ in range(3)]
    assert client.connected and got[-1].seq > got[0].seq
    await client.close()
    await proxy.close()


async def test_a_server_too_slow_for_the_handshake_fails_cleanly(sim: Served) -> None:
    proxy = await Proxy(sim.port, delay_s=0.6).start()
    fast = SyncOptions(reply_timeout_s=0.2, max_silent=3)
    client = ArcosClient(proxy.url, ClientOptions(sync=fast))
    t0 = time.monotonic()
    with pytest.raises(RobotLinkError, match="did not answer SYNC|no SYNC handshake"):
        await client.connect()
    assert time.monotonic() - t0 < 5.0
    await client.close()
    await proxy.close()
