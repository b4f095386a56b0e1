"""Bounded loopback load on a running console: WebSocket clients plus REST requests.

Starts ``carga serve`` (simulated robot, loop at ``--loop-hz``) as a child process on
127.0.0.1, connects ``--clients`` telemetry WebSockets and sends ``--rps`` REST requests per
second (a mix of reads and, one in ten, ``POST /plan``) for ``--seconds``, while the robot
drives a goal. Reports the loop's tick interval (from the ticks' server timestamps), telemetry
dropped per client (gaps in the tick sequence), whether every client received the same bytes
for a tick, and the REST latency of reads and plans apart (a plan's answer includes the
planning, made in a worker process). It also reports the CPU time that the server (with its
planning workers) and this generator spent over the load window and the load average, since
both share the machine's cores. Every request goes to loopback and the run ends by itself.

The generator is one process on one uvloop event loop: raw WebSocket clients (an asyncio
protocol each, no compression, callbacks only) that read a tick's sequence number and wall time
from the head of its text, and raw keep-alive HTTP/1.1 connections for the REST requests (an
asyncio protocol each, too: httpx, used before, added 2–3 ms of its own to every request); its
own CPU is reported so that the server's numbers are not its limits.

Usage: .venv/bin/python -m bench.console_load [--clients 20] [--rps 50] [--seconds 30]
       [--loop-hz 20] [--json]
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import os
import resource
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import uvloop

TOKEN = "bench-operator-token"
#: Clock ticks per second of /proc/<pid>/stat's CPU times.
_CLK_TCK = os.sysconf("SC_CLK_TCK")
#: How a tick's wire text begins (the runtime's dict puts seq and wall_s first).
_TICK_HEAD = b'{"seq":'
#: A REST answer slower than this is counted in the second of the window it was asked in.
SLOW_S = 0.05
#: A tick interval longer than this many loop periods is counted as late, by second.
LATE_TICK = 1.5
#: A REST request unanswered after this long counts as an error (status 0).
REQUEST_TIMEOUT_S = 10.0


def host_port(base: str) -> tuple[str, int]:
    """The host and port of a base URL such as ``http://127.0.0.1:8000``."""
    host, port = base.rsplit("/", 1)[1].split(":")
    return host, int(port)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def tree_cpu_s(pid: int) -> float:
    """CPU time (user + system, s) of process ``pid`` and its live children (the planning
    workers), plus what its finished children used."""
    total = 0.0
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        ppid, utime, stime, cutime, cstime = (int(fields[k]) for k in (1, 11, 12, 13, 14))
        if int(entry.name) == pid:
            total += utime + stime + cutime + cstime
        elif ppid == pid:
            total += utime + stime
    return total / _CLK_TCK


def own_cpu_s() -> float:
    """CPU time (user + system, s) of this generator."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def tick_head(payload: bytes) -> tuple[int, float] | None:
    """The sequence number and wall time of a tick's wire text; ``None`` for other messages."""
    if not payload.startswith(_TICK_HEAD):
        return None
    seq_text, rest = payload[len(_TICK_HEAD) :].split(b",", 1)
    wall_text = rest.split(b":", 1)[1].split(b",", 1)[0]
    return int(seq_text), float(wall_text)


class TelemetryClient(asyncio.Protocol):
    """A raw WebSocket client (RFC 6455, no extensions) that keeps each tick's sequence number,
    wall time and a digest of its bytes, and answers pings; callbacks only, no task per
    message, so a hundred of them cost the generator little."""

    def __init__(self, path: str, host: str) -> None:
        self.request = (
            f"GET {path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\n"
            "Connection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
            f"Sec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}\r\n\r\n"
        ).encode()
        self.buffer = bytearray()
        self.upgraded = asyncio.get_running_loop().create_future()
        self.transport: Any = None  # uvloop's transports are not asyncio.Transport subclasses
        self.seqs: list[int] = []
        self.walls: list[float] = []
        self.digests: dict[int, int] = {}

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport
        self.transport.write(self.request)

    def connection_lost(self, exc: Exception | None) -> None:
        if not self.upgraded.done():
            self.upgraded.set_exception(ConnectionError(f"telemetry closed: {exc}"))

    def data_received(self, data: bytes) -> None:
        self.buffer += data
        if not self.upgraded.done():
            head_end = self.buffer.find(b"\r\n\r\n")
            if head_end < 0:
                return
            status_line = bytes(self.buffer[: self.buffer.find(b"\r\n")])
            del self.buffer[: head_end + 4]
            if b" 101 " not in status_line:
                self.upgraded.set_exception(ConnectionError(status_line.decode()))
                return
            self.upgraded.set_result(None)
        self._frames()

    def _frames(self) -> None:
        buf, at = self.buffer, 0
        while len(buf) - at >= 2:
            opcode, size, start = buf[at] & 0x0F, buf[at + 1] & 0x7F, at + 2
            if size == 126:
                size, start = int.from_bytes(buf[start : start + 2], "big"), start + 2
            elif size == 127:
                size, start = int.from_bytes(buf[start : start + 8], "big"), start + 8
            if len(buf) < start + size:
                break
            payload = bytes(buf[start : start + size])
            at = start + size
            if opcode == 0x1:
                head = tick_head(payload)
                if head is not None:
                    self.seqs.append(head[0])
                    self.walls.append(head[1])
                    self.digests[head[0]] = hash(payload)
            elif opcode == 0x9:
                self._send(0xA, payload)
        del buf[:at]

    def _send(self, opcode: int, payload: bytes) -> None:
        """One masked frame (a client's frames are masked; the mask is zero, so the payload
        goes as it is)."""
        assert self.transport is not None and len(payload) < 126
        self.transport.write(bytes([0x80 | opcode, 0x80 | len(payload)]) + b"\0\0\0\0" + payload)

    def close(self) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self._send(0x8, (1000).to_bytes(2, "big"))
            self.transport.close()


class HttpConnection(asyncio.Protocol):
    """One keep-alive HTTP/1.1 connection that carries one request at a time and reads the
    answer by its Content-Length (what uvicorn sends for a JSON body); callbacks only, so the
    time measured is the server's and the loopback's, not a client library's. (One GET after
    another on an idle console, session 12: httpx 2.3–4.2 ms at the median, this 0.4–1.3 ms.)"""

    def __init__(self) -> None:
        self.transport: Any = None
        self.buffer = bytearray()
        self.answer: asyncio.Future[int] | None = None
        self.closed = False

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport
        sock = transport.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def connection_lost(self, exc: Exception | None) -> None:
        self.closed = True
        if self.answer is not None and not self.answer.done():
            self.answer.set_exception(ConnectionError(f"the console closed the connection: {exc}"))

    def request(self, head: bytes, body: bytes = b"") -> asyncio.Future[int]:
        """Send one request; the future gives the answer's status once its body has come."""
        self.answer = asyncio.get_running_loop().create_future()
        self.transport.write(head + body)
        return self.answer

    def data_received(self, data: bytes) -> None:
        self.buffer += data
        head_end = self.buffer.find(b"\r\n\r\n")
        if head_end < 0 or self.answer is None:
            return
        head = bytes(self.buffer[:head_end]).split(b"\r\n")
        fields = dict(line.split(b":", 1) for line in head[1:])
        fields = {k.strip().lower(): v.strip() for k, v in fields.items()}
        if b"content-length" not in fields:
            self.answer.set_exception(ValueError(f"an answer without Content-Length: {head[0]!r}"))
            return
        end = head_end + 4 + int(fields[b"content-length"])
        if len(self.buffer) < end:
            return
        del self.buffer[:end]
        self.answer.set_result(int(head[0].split(b" ", 2)[1]))


class HttpClient:
    """Keep-alive HTTP/1.1 connections to one console, as many as there are requests in
    flight, each reused once its answer has come."""

    def __init__(self, host: str, port: int, headers: dict[str, str]) -> None:
        self.host, self.port = host, port
        self.fields = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
        self.idle: list[HttpConnection] = []
        self.all: list[HttpConnection] = []

    async def call(
        self, method: str, path: str, body: Any = None, timeout_s: float = REQUEST_TIMEOUT_S
    ) -> int:
        """The status of ``method path`` (with ``body`` as JSON); OSError if none came."""
        data = b"" if body is None else json.dumps(body).encode()
        head = (
            f"{method} {path} HTTP/1.1\r\nHost: {self.host}:{self.port}\r\n{self.fields}"
            + (f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n" if data else "")
            + "\r\n"
        ).encode()
        conn = None
        while self.idle and conn is None:
            candidate = self.idle.pop()
            conn = None if candidate.closed else candidate
        if conn is None:
            loop = asyncio.get_running_loop()
            _, conn = await loop.create_connection(HttpConnection, self.host, self.port)
            self.all.append(conn)
        try:
            status = await asyncio.wait_for(conn.request(head, data), timeout_s)
        except TimeoutError:
            conn.transport.close()  # its answer may still come: the connection is not reused
            raise
        self.idle.append(conn)
        return status

    def close(self) -> None:
        for conn in self.all:
            if conn.transport is not None:
                conn.transport.close()


async def rest_load(
    base: str,
    rps: float,
    stop: asyncio.Event,
    lat: dict[str, list[float]],
    errs: list[int],
    slow: list[int],
) -> None:
    client = HttpClient(*host_port(base), {"Authorization": f"Bearer {TOKEN}"})
    paths = ["/api/v1/robot", "/api/v1/navigation", "/api/v1/maps", "/api/v1/runs"]
    plan = {"goal": {"x": 7.87, "y": 2.98}, "planner": "astar"}
    period, k, next_t = 1.0 / rps, 0, time.perf_counter()
    start = next_t

    async def one(i: int) -> None:
        t0 = time.perf_counter()
        path = "/api/v1/plan" if i % 10 == 9 else paths[i % len(paths)]
        try:
            if path == "/api/v1/plan":
                status = await client.call("POST", path, plan)
            else:
                status = await client.call("GET", path)
        except (OSError, ValueError):  # no answer (refused, closed, timed out): status 0
            status = 0
        t1 = time.perf_counter()
        lat.setdefault(path, []).append(t1 - t0)
        if t1 - t0 > SLOW_S:
            slow.append(int(t0 - start))
        if status >= 400 or status == 0:
            errs.append(status)

    tasks = []
    try:
        while not stop.is_set():
            tasks.append(asyncio.create_task(one(k)))
            k += 1
            next_t += period
            await asyncio.sleep(max(0.0, next_t - time.perf_counter()))
        await asyncio.gather(*tasks, return_exceptions=True)
    finally:
        client.close()


async def wait_healthy(base: str) -> None:
    client = HttpClient(*host_port(base), {})
    try:
        for _ in range(600):
            try:
                if await client.call("GET", "/api/v1/health") == 200:
                    return
            except OSError:  # not listening yet
                pass
            await asyncio.sleep(0.1)
    finally:
        client.close()
    raise RuntimeError("the console did not answer /api/v1/health within 60 s")


async def load(args: argparse.Namespace, base: str, pid: int) -> dict[str, Any]:
    """Drive a goal, then the load for ``args.seconds``; the raw observations."""
    goal = {"goal": {"x": 7.87, "y": 2.98}, "planner": "hybrid_astar"}
    host, port = host_port(base)
    if not args.idle_robot:
        api = HttpClient(host, port, {"Authorization": f"Bearer {TOKEN}"})
        try:
            await api.call("POST", "/api/v1/navigation/goal", goal, timeout_s=30.0)
        finally:
            api.close()
    stop = asyncio.Event()
    path = f"/api/v1/telemetry?token={TOKEN}&rate_hz={args.loop_hz}"
    loop = asyncio.get_running_loop()
    clients = []
    for _ in range(args.clients):
        _, client = await loop.create_connection(
            lambda: TelemetryClient(path, f"{host}:{port}"), host, port
        )
        await asyncio.wait_for(client.upgraded, 10.0)
        clients.append(client)
    lat: dict[str, list[float]] = {}
    errs: list[int] = []
    slow: list[int] = []
    print(f"load: {args.clients} WebSockets + {args.rps} req/s for {args.seconds} s",
          file=sys.stderr)  # fmt: skip
    await asyncio.sleep(1.0)  # every WebSocket connected before the window opens
    cpu0 = (tree_cpu_s(pid), own_cpu_s(), time.perf_counter(), os.getloadavg()[0])
    rest = asyncio.create_task(rest_load(base, args.rps, stop, lat, errs, slow))
    await asyncio.sleep(args.seconds)
    stop.set()
    cpu1 = (tree_cpu_s(pid), own_cpu_s(), time.perf_counter(), os.getloadavg()[0])
    await rest
    for client in clients:
        client.close()
    outs = [{"seqs": c.seqs, "walls": c.walls, "digests": c.digests} for c in clients]
    return {"outs": outs, "lat": lat, "errs": errs, "slow": slow, "cpu": (cpu0, cpu1)}


def percentiles_ms(samples_s: list[float]) -> dict[str, float | int]:
    if not samples_s:
        return {"requests": 0}
    ms = np.array(samples_s) * 1000.0
    return {
        "requests": len(samples_s),
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
    }


def byte_identical(outs: list[dict[str, Any]]) -> dict[str, int]:
    """Ticks every client received, and of those how many differed in their bytes."""
    seen: dict[int, set[int]] = {}
    for o in outs:
        for seq, digest in o.get("digests", {}).items():
            seen.setdefault(seq, set()).add(digest)
    differing = sum(1 for d in seen.values() if len(d) > 1)
    return {"ticks_compared": len(seen), "ticks_differing": differing}


def summarise(args: argparse.Namespace, raw: dict[str, Any]) -> dict[str, Any]:
    outs, lat, errs = raw["outs"], raw["lat"], raw["errs"]
    longest = max(outs, key=lambda o: len(o.get("walls", [])))
    walls = np.array(longest["walls"])
    intervals_ms = np.diff(walls) * 1000.0
    # the ticks' wall times and this generator's clock are both CLOCK_MONOTONIC (Linux)
    window_start = raw["cpu"][0][2]
    late = walls[1:][intervals_ms > LATE_TICK * 1000.0 / args.loop_hz] - window_start
    dropped = []
    for o in outs:
        seqs = o.get("seqs", [])
        if len(seqs) > 1:
            dropped.append((seqs[-1] - seqs[0] + 1) - len(seqs))
    (srv0, gen0, wall0, load0), (srv1, gen1, wall1, load1) = raw["cpu"]
    plans = lat.get("/api/v1/plan", [])
    reads = [s for path, samples in lat.items() if path != "/api/v1/plan" for s in samples]
    return {
        "clients": args.clients,
        "rps": args.rps,
        "seconds": args.seconds,
        "loop_hz": args.loop_hz,
        "ticks_seen": int(len(longest["walls"])),
        "tick_interval_ms": {
            "p50": float(np.percentile(intervals_ms, 50)),
            "p99": float(np.percentile(intervals_ms, 99)),
            "max": float(intervals_ms.max()),
        },  # fmt: skip
        "telemetry_dropped": {"total": int(sum(dropped)), "max_per_client": int(max(dropped))},
        "telemetry_bytes": byte_identical(outs),
        "rest": {
            **percentiles_ms(reads + plans),
            "errors": len(errs),
            "error_statuses": {str(c): n for c, n in sorted(Counter(errs).items())},
            "reads": percentiles_ms(reads),
            "plans": percentiles_ms(plans),
            "by_path_p99_ms": {
                path: round(float(np.percentile(np.array(s) * 1000.0, 99)), 1)
                for path, s in sorted(lat.items())
            },
            "slow_by_second": dict(sorted(Counter(raw["slow"]).items())),
            "late_ticks_by_second": dict(sorted(Counter(int(t) for t in late if t >= 0).items())),
        },  # fmt: skip
        "cpu_s": {
            "window_s": wall1 - wall0,
            "server": srv1 - srv0,
            "generator": gen1 - gen0,
            "loadavg_1min": [load0, load1],
        },
    }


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
        await wait_healthy(base)
        if args.pid_file:
            Path(args.pid_file).write_text(str(proc.pid))
        raw = await load(args, base, proc.pid)
    finally:
        proc.terminate()
        proc.wait(10)
    return summarise(args, raw)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--rps", type=float, default=50.0)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--loop-hz", type=float, default=20.0)
    parser.add_argument("--idle-robot", action="store_true", help="no goal: the robot stands")
    parser.add_argument("--data-dir", default="/tmp/carga-bench-load")
    parser.add_argument("--pid-file", default="", help="write the server's pid here (to profile)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
        result = runner.run(run(args))
    if args.json:
        print(json.dumps(result))
        return
    t, d, r, c = (
        result["tick_interval_ms"],
        result["telemetry_dropped"],
        result["rest"],
        result["cpu_s"],
    )
    print(
        f"tick interval p50 {t['p50']:.1f} ms, p99 {t['p99']:.1f} ms, max {t['max']:.1f} ms "
        f"(loop {args.loop_hz:g} Hz); telemetry dropped {d['total']} in all, "
        f"{d['max_per_client']} at most per client; REST {r['requests']} requests, "
        f"{r['errors']} errors, p50 {r['p50_ms']:.1f} ms, p99 {r['p99_ms']:.1f} ms "
        f"(reads p99 {r['reads']['p99_ms']:.1f} ms); CPU over {c['window_s']:.1f} s: server "
        f"{c['server']:.1f} s, generator {c['generator']:.1f} s"
    )


if __name__ == "__main__":
    main()
