"""Bounded loopback load on a running console: WebSocket clients plus REST requests.

Starts ``carga serve`` (simulated robot, loop at ``--loop-hz``) as a child process on
127.0.0.1, connects ``--clients`` telemetry WebSockets and sends ``--rps`` REST requests per
second (a mix of reads and plans) for ``--seconds``, while the robot drives a goal.
Reports the loop's tick interval (from the ticks' server timestamps), telemetry dropped per
client (gaps in the tick sequence), and the REST latency. Every request goes to loopback and
the run ends by itself.

Usage: .venv/bin/python -m bench.console_load [--clients 20] [--rps 50] [--seconds 30]
       [--loop-hz 20] [--json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import websockets

TOKEN = "bench-operator-token"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def telemetry_client(url: str, stop: asyncio.Event, out: dict[str, Any]) -> None:
    seqs: list[int] = []
    walls: list[float] = []
    async with websockets.connect(url, max_size=2**22) as ws:
        while not stop.is_set():
            try:
                raw = await asyncio.wait_for(ws.recv(), 1.0)
            except TimeoutError:
                continue
            msg = json.loads(raw)
            if msg["type"] == "tick":
                seqs.append(msg["seq"])
                walls.append(msg["wall_s"])
    out["seqs"], out["walls"] = seqs, walls


async def rest_load(
    base: str, rps: float, stop: asyncio.Event, lat: list[float], errs: list[int]
) -> None:
    headers = {"Authorization": f"Bearer {TOKEN}"}
    paths = ["/api/v1/robot", "/api/v1/navigation", "/api/v1/maps", "/api/v1/runs"]
    async with httpx.AsyncClient(base_url=base, headers=headers, timeout=10) as client:
        period, k, next_t = 1.0 / rps, 0, time.perf_counter()

        async def one(i: int) -> None:
            t0 = time.perf_counter()
            if i % 10 == 9:
                r = await client.post("/api/v1/plan", json={"goal": {"x": 7.87, "y": 2.98},
                                                           "planner": "astar"})  # fmt: skip
            else:
                r = await client.get(paths[i % len(paths)])
            lat.append(time.perf_counter() - t0)
            if r.status_code >= 400:
                errs.append(r.status_code)

        tasks = []
        while not stop.is_set():
            tasks.append(asyncio.create_task(one(k)))
            k += 1
            next_t += period
            await asyncio.sleep(max(0.0, next_t - time.perf_counter()))
        await asyncio.gather(*tasks, return_exceptions=True)


async def run(args: argparse.Namespace) -> dict[str, Any]:
    port = free_port()
    env = {**os.environ, "CARGA_TOKENS": f"operator:{TOKEN}", "CARGA_LOOP_HZ": str(args.loop_hz),
           "CARGA_DATA_DIR": str(Path(args.data_dir)), "CARGA_SCENE": "false"}  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--port", str(port), "--no-scene"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    try:
        async with httpx.AsyncClient(base_url=base) as c:
            for _ in range(300):
                try:
                    if (await c.get("/api/v1/health")).status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                await asyncio.sleep(0.1)
            headers = {"Authorization": f"Bearer {TOKEN}"}
            goal = {"goal": {"x": 7.87, "y": 2.98}, "planner": "hybrid_astar"}
            await c.post("/api/v1/navigation/goal", headers=headers, timeout=30, json=goal)
        stop = asyncio.Event()
        outs: list[dict[str, Any]] = [{} for _ in range(args.clients)]
        ws_url = f"ws://127.0.0.1:{port}/api/v1/telemetry?token={TOKEN}&rate_hz={args.loop_hz}"
        lat: list[float] = []
        errs: list[int] = []
        tasks = [asyncio.create_task(telemetry_client(ws_url, stop, o)) for o in outs]
        tasks.append(asyncio.create_task(rest_load(base, args.rps, stop, lat, errs)))
        print(f"load: {args.clients} WebSockets + {args.rps} req/s for {args.seconds} s",
              file=sys.stderr)  # fmt: skip
        await asyncio.sleep(args.seconds)
        stop.set()
        await asyncio.gather(*tasks)
    finally:
        proc.terminate()
        proc.wait(10)
    longest = max(outs, key=lambda o: len(o.get("walls", [])))
    walls = np.array(longest["walls"])
    intervals_ms = np.diff(walls) * 1000.0
    dropped = []
    for o in outs:
        seqs = o.get("seqs", [])
        if len(seqs) > 1:
            dropped.append((seqs[-1] - seqs[0] + 1) - len(seqs))
    lat_ms = np.array(lat) * 1000.0
    return {
        "clients": args.clients,
        "rps": args.rps,
        "seconds": args.seconds,
        "loop_hz": args.loop_hz,
        "ticks_seen": int(len(walls)),
        "tick_interval_ms": {
            "p50": float(np.percentile(intervals_ms, 50)),
            "p99": float(np.percentile(intervals_ms, 99)),
            "max": float(intervals_ms.max()),
        },  # fmt: skip
        "telemetry_dropped": {"total": int(sum(dropped)), "max_per_client": int(max(dropped))},
        "rest": {
            "requests": int(len(lat)),
            "errors": len(errs),
            "error_statuses": {str(c): errs.count(c) for c in sorted(set(errs))},
            "p50_ms": float(np.percentile(lat_ms, 50)),
            "p99_ms": float(np.percentile(lat_ms, 99)),
        },  # fmt: skip
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--rps", type=float, default=50.0)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--loop-hz", type=float, default=20.0)
    parser.add_argument("--data-dir", default="/tmp/carga-bench-load")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = asyncio.run(run(args))
    if args.json:
        print(json.dumps(result))
    else:
        t, d, r = result["tick_interval_ms"], result["telemetry_dropped"], result["rest"]
        print(
            f"tick interval p50 {t['p50']:.1f} ms, p99 {t['p99']:.1f} ms, max {t['max']:.1f} ms "
            f"(loop {args.loop_hz:g} Hz); telemetry dropped {d['total']} in all, "
            f"{d['max_per_client']} at most per client; REST {r['requests']} requests, "
            f"{r['errors']} errors, p50 {r['p50_ms']:.1f} ms, p99 {r['p99_ms']:.1f} ms"
        )


if __name__ == "__main__":
    main()
