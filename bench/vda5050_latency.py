"""VDA 5050 order receipt → first motion command, over N orders through a real Mosquitto.

The console's runtime (planning in its worker process, as ``carga serve`` does) drives the
simulated P3-DX on the courtyard at real time (sim speed 1: a tick every 100 ms, as on a real
robot). Each order runs from where the robot stands to the courtyard's ``goal`` station (a
full-width plan); once the first motion command is out it is cancelled, and the next one
starts. "Receipt" is when the bridge takes the order message off MQTT; "first motion" is the
first runtime tick whose drive command is not zero.

    .venv/bin/python bench/vda5050_latency.py [--orders 20] [--planning process|thread]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import AsyncGenerator, Callable, Iterator
from pathlib import Path
from typing import Any, cast

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.maps import load_map  # noqa: E402
from core.sim.plant import PlantOptions  # noqa: E402
from server.arcos.firmware import SimFirmware  # noqa: E402
from server.arcos.sim_world import build_simulated_robot  # noqa: E402
from server.robots import SimRobot  # noqa: E402
from server.runtime import Runtime, RuntimeOptions  # noqa: E402
from server.vda5050 import Vda5050Bridge, Vda5050Settings  # noqa: E402
from server.vda5050.master import MasterControl, NodeSpec, action, order_message  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def mosquitto_broker(workdir: Path) -> Iterator[int]:
    """A Mosquitto on a free loopback port for the bench (its port); killed on exit."""
    mosquitto = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
    port = _free_port()
    conf = workdir / "mosquitto.conf"
    conf.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\npersistence false\n")
    broker = subprocess.Popen([mosquitto, "-c", str(conf)], stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.02)
        yield port
    finally:
        broker.kill()
        broker.wait()


async def _bench(orders: int, planning: str, workdir: Path, port: int) -> list[float]:
    maps = ROOT / "maps"
    body, start = build_simulated_robot(
        maps / "courtyard.yaml", maps / "courtyard.world.yaml", plant=PlantOptions(cycle_s=0.1)
    )
    runtime = Runtime(
        SimRobot(SimFirmware(body, start), speed=1.0),
        load_map(maps / "courtyard.yaml"),
        workdir,
        options=RuntimeOptions(loop_hz=10.0, planning=planning),  # type: ignore[arg-type]
        initial_pose=start,
    )
    await runtime.start()
    settings = Vda5050Settings(broker=f"mqtt://127.0.0.1:{port}", serial_number="bench-1")
    bridge = Vda5050Bridge(runtime, settings)
    received: list[float] = []
    take = bridge.vehicle.on_order

    def timed_on_order(payload: bytes) -> None:
        received.append(time.monotonic())
        take(payload)

    bridge.vehicle.on_order = timed_on_order  # type: ignore[method-assign]
    latencies: list[float] = []
    goal = runtime.grid.stations["goal"]
    async with MasterControl(settings, "bench-master") as master:
        await bridge.start()
        await master.position_state()
        for k in range(orders):
            here = master.states[-1]["agvPosition"]
            nodes = [NodeSpec(f"s{k}", here["x"], here["y"], None, (), 0.5),
                     NodeSpec("goal", goal[0], goal[1])]  # fmt: skip
            ticks = cast(AsyncGenerator[dict[str, Any], None], runtime.subscribe())
            await master.send_order(order_message(master.headers, f"bench-{k}", nodes, "courtyard"))
            async for tick in ticks:
                cmd = tick.get("cmd") if tick.get("type") == "tick" else None
                if cmd and (cmd["v_mps"] != 0.0 or cmd["omega_radps"] != 0.0):
                    latencies.append(float(tick["wall_s"]) - received[-1])
                    break
            await ticks.aclose()
            cancel = action("cancelOrder", "NONE")
            await master.instant(cancel)
            await master.wait_for("state", _finished(cancel["actionId"]), 30.0)
    await bridge.stop()
    await runtime.stop()
    return latencies


def _finished(action_id: str) -> Callable[[dict[str, Any]], bool]:
    def check(state: dict[str, Any]) -> bool:
        return any(
            a["actionId"] == action_id and a["actionStatus"] == "FINISHED"
            for a in state["actionStates"]
        )

    return check


def main() -> int:
    """Run the bench and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--orders", type=int, default=20)
    ap.add_argument("--planning", choices=("process", "thread"), default="process")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, mosquitto_broker(Path(tmp)) as port:
        lat = asyncio.run(_bench(args.orders, args.planning, Path(tmp), port))
    ms = sorted(x * 1000.0 for x in lat)
    print(f"VDA 5050 order receipt -> first motion command, courtyard, planning={args.planning}")
    print("| order | latency ms |\n|---:|---:|")
    for k, x in enumerate(x * 1000.0 for x in lat):
        print(f"| {k + 1} | {x:.1f} |")
    p95 = ms[min(len(ms) - 1, int(round(0.95 * (len(ms) - 1))))]
    print(f"\norders {len(ms)}: median {statistics.median(ms):.1f} ms, p95 {p95:.1f} ms, "
          f"max {ms[-1]:.1f} ms, min {ms[0]:.1f} ms")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
