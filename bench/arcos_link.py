"""ARCOS link numbers: parser throughput on a fuzzed stream, and how fast a lost link is
reported (peer closed vs silent), against an in-process sim-server on 127.0.0.1.

Usage: .venv/bin/python bench/arcos_link.py [--trials 5] [--json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import statistics
import time

from server.arcos.client import ArcosClient, ClientOptions
from server.arcos.firmware import SimFirmware
from server.arcos.framing import HEADER, Packet, StreamParser
from server.arcos.sim_server import SimServer
from server.arcos.sim_world import build_simulated_robot


def parser_throughput(n_bytes: int = 2_000_000) -> dict[str, float]:
    """Valid packets with garbage (and stray headers) between them."""
    rng = random.Random(1)
    chunks: list[bytes] = []
    size = 0
    while size < n_bytes:
        junk = rng.randbytes(rng.randrange(0, 40)) + (HEADER if rng.random() < 0.2 else b"")
        pkt = Packet(0x32, rng.randbytes(rng.randrange(19, 80))).encode()
        chunks += [junk, pkt]
        size += len(junk) + len(pkt)
    stream = b"".join(chunks)
    parser = StreamParser()
    t0 = time.perf_counter()
    for i in range(0, len(stream), 4096):
        parser.feed(stream[i : i + 4096])
    parser.finish()
    wall = time.perf_counter() - t0
    return {"bytes": len(stream), "wall_s": wall, "mb_per_s": len(stream) / wall / 1e6}


async def loss_latency(trials: int, loss_timeout_s: float) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {"peer_closed_s": [], "silent_s": []}
    for how in ("peer_closed_s", "silent_s"):
        for _ in range(trials):
            server = SimServer(SimFirmware(*build_simulated_robot()))
            tcp = await server.serve_tcp("127.0.0.1", 0)
            port = tcp.sockets[0].getsockname()[1]
            client = ArcosClient(
                f"tcp://127.0.0.1:{port}", ClientOptions(loss_timeout_s=loss_timeout_s)
            )
            await client.connect()
            await client.enable_motors()
            await client.drive(0.3, 0.0)
            await client.next_state()
            events = client.events.subscribe()
            waiter = asyncio.ensure_future(anext(events))
            await asyncio.sleep(0.03)
            session = server._session
            assert session is not None
            if how == "peer_closed_s":
                cut = time.monotonic()
                await session.link.close()
            else:
                session.open = False  # the robot goes silent, the socket stays up
                cut = client.state.t_s if client.state else time.monotonic()
            event = await waiter
            out[how].append(event.t_s - cut)
            await client.close()
            tcp.close()
            await server.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--loss-timeout", type=float, default=1.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result: dict[str, object] = {"parser": parser_throughput()}
    lat = asyncio.run(loss_latency(args.trials, args.loss_timeout))
    result["loss_timeout_s"] = args.loss_timeout
    for k, v in lat.items():
        result[k] = {"median": statistics.median(v), "max": max(v)}
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
