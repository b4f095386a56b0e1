"""N consecutive VDA 5050 orders across the warehouse stations through a real Mosquitto.

The console's runtime as ``carga serve`` builds it (the simulated P3-DX with the drifting
``uncalibrated`` plant, Monte Carlo localization, planning in a worker process) drives the
warehouse; a master control sends one order at a time from where the robot stands to the next
station of the route (pickup_1, dropoff_1, pickup_2, dropoff_2, …), with a ``pick`` at a
pickup and a ``drop`` at a dropoff. The target (issue 15): every order finished, every state
message schema-valid, headerId strictly increasing per topic. Each station reached is also
judged on the simulator's true pose (``StationTolerance``: 0.15 m, 10°) once its order ended,
and every node at the moment the vehicle marks it traversed: the true position and heading
against the node's own ``allowedDeviationXY`` / ``allowedDeviationTheta`` (a node is traversed
on the localized pose, as the standard says; the robot must really be there).

    .venv/bin/python bench/vda5050_orders.py [--orders 100] [--sim-speed 20] [--json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.geometry import Pose, angle_diff  # noqa: E402
from core.localization.registry import make_localizer  # noqa: E402
from core.maps import load_map  # noqa: E402
from core.robot import P3DX  # noqa: E402
from core.scenarios.judge import judge  # noqa: E402
from core.sim.plant import PlantOptions, with_profile  # noqa: E402
from server.arcos.firmware import SimFirmware  # noqa: E402
from server.arcos.sim_world import build_simulated_robot  # noqa: E402
from server.robots import SimRobot  # noqa: E402
from server.runtime import Runtime, RuntimeOptions  # noqa: E402
from server.vda5050 import Vda5050Bridge, Vda5050Settings  # noqa: E402
from server.vda5050.master import (  # noqa: E402
    MasterControl,
    OrderOutcome,
    check_stream,
    run_station_orders,
)
from server.vda5050.order import Node  # noqa: E402
from server.vda5050.traversal import inside  # noqa: E402

sys.path.insert(0, str(ROOT / "bench"))
from vda5050_latency import mosquitto_broker  # noqa: E402

MAP = "warehouse"


def station_route(stations: dict[str, Any], orders: int) -> list[str]:
    """pickup_1, dropoff_1, pickup_2, dropoff_2, … cycling through both kinds."""
    pickups = sorted(n for n in stations if n.startswith("pickup"))
    drops = sorted(n for n in stations if n.startswith("dropoff"))
    return [pickups[(k // 2) % len(pickups)] if k % 2 == 0 else drops[(k // 2) % len(drops)]
            for k in range(orders)]  # fmt: skip


def node_truth(
    node: Node, settings: Vda5050Settings, true: Pose, est: Pose | None
) -> dict[str, Any]:
    """One traversed node judged on the true pose: its errors (m, deg) and whether the truth
    is outside the node's deviation (the settings' defaults where the order gives none)."""
    p = node.position
    assert p is not None
    err_xy_m = math.hypot(true.x - p.x_m, true.y - p.y_m)
    err_th = abs(angle_diff(true.theta, p.theta_rad)) if p.theta_rad is not None else 0.0
    record: dict[str, Any] = {
        "node": node.node_id,
        "true_xy_error_m": round(err_xy_m, 3),
        "true_theta_error_deg": round(math.degrees(err_th), 1) if p.theta_rad is not None else None,
        "outside": not inside(true, node, settings),
        "true": [round(true.x, 3), round(true.y, 3), round(math.degrees(true.theta), 1)],
    }
    if est is not None:  # how far the localized pose the node was judged on was from the truth
        record["estimate_error_m"] = round(math.hypot(est.x - true.x, est.y - true.y), 3)
        record["estimate_theta_error_deg"] = round(
            math.degrees(angle_diff(est.theta, true.theta)), 1
        )
    return record


def _robot_s(runtime: Runtime) -> float:
    obs = runtime.observation
    return obs.t_s if obs is not None else 0.0


async def _bench(args: argparse.Namespace, workdir: Path, port: int) -> dict[str, Any]:
    maps = ROOT / "maps"
    plant = replace(with_profile(PlantOptions(), args.plant), cycle_s=0.1)
    body, start = build_simulated_robot(
        maps / f"{MAP}.yaml", maps / f"{MAP}.world.yaml", plant=plant, seed=args.seed
    )
    robot = SimRobot(SimFirmware(body, start), speed=args.sim_speed)
    grid = load_map(maps / f"{MAP}.yaml")
    localizer = make_localizer(args.localization, grid, P3DX, start)
    runtime = Runtime(
        robot,
        grid,
        workdir,
        options=RuntimeOptions(loop_hz=10.0, planning=args.planning),
        initial_pose=start,
        localizer=localizer,
    )
    await runtime.start()
    settings = Vda5050Settings(
        broker=f"mqtt://127.0.0.1:{port}", serial_number="bench-orders", pick_drop_s=2.0
    )
    bridge = Vda5050Bridge(runtime, settings)
    route = station_route(grid.stations, args.orders)
    truth_off: list[dict[str, Any]] = []
    nodes: list[dict[str, Any]] = []

    def on_traverse(node: Node) -> None:
        record = node_truth(node, settings, robot.true_pose, runtime.state().pose)
        obs, mean = runtime.observation, getattr(localizer, "mean_pose", None)
        if obs is not None:  # how it moved then, and where the filter's own mean was
            record["v_mps"], record["omega_radps"] = round(obs.v_mps, 3), round(obs.omega_radps, 3)
        if mean is not None:
            true = robot.true_pose
            record["mean_error_m"] = round(math.hypot(mean.x - true.x, mean.y - true.y), 3)
            record["mean_theta_error_deg"] = round(
                math.degrees(angle_diff(mean.theta, true.theta)), 1
            )
        record["std_xy_m"] = round(runtime.localization().std_xy_m, 3)  # the filter's own doubt
        record["nav"] = runtime.state().status
        record["driver_turning"] = bridge.vehicle.driver.turning(obs.t_s if obs else 0.0)
        nodes.append(record)

    bridge.vehicle.on_traverse = on_traverse
    async with MasterControl(settings, "bench-orders-master") as master:
        await bridge.start()
        await master.position_state()
        wall0, cpu0, robot0 = time.monotonic(), time.process_time(), _robot_s(runtime)
        outcomes: list[OrderOutcome] = []
        for k, name in enumerate(route):  # one at a time, to judge each on the truth
            [outcome] = await run_station_orders(
                master, grid.stations, [name], MAP, args.timeout, prefix=f"o{k}"
            )
            outcomes.append(outcome)
            verdict = judge(Pose(*grid.stations[name]), robot.true_pose, outcome.finished,
                            "; ".join(outcome.errors))  # fmt: skip
            if not verdict.reached:
                nav, true, obs = runtime.state(), robot.true_pose, runtime.observation
                truth_off.append({"order": outcome.order_id, "station": name,
                                  "why": verdict.reason, "nav": f"{nav.status}: {nav.reason}",
                                  "zone": nav.zone, "true_xy": [round(true.x, 2), round(true.y, 2)],
                                  "stalled": bool(obs and obs.stalled)})  # fmt: skip
            log = f"{outcome.order_id} -> {name}: finished={outcome.finished}, "
            log += f"{outcome.wall_s:.1f} s wall, truth {verdict.error_xy_m:.3f} m off"
            log += f"; at traversal {nodes[-1] if nodes else None}"
            print(log, file=sys.stderr)
        wall_s, cpu_s = time.monotonic() - wall0, time.process_time() - cpu0
        robot_s = _robot_s(runtime) - robot0
        await asyncio.sleep(0.5)  # the last state messages arrive
        stream = check_stream(master.received)
    await bridge.stop()
    await runtime.stop()
    return {
        "orders": len(outcomes),
        "finished": sum(o.finished for o in outcomes),
        "not_finished": [asdict(o) for o in outcomes if not o.finished],
        "messages": dict(stream.messages),
        "schema_failures": len(stream.schema_failures),
        "schema_failure_examples": list(stream.schema_failures[:5]),
        "header_breaks": dict(stream.header_breaks),
        "stations_off_on_truth": truth_off,
        "nodes_traversed": len(nodes),
        "nodes_outside_on_truth": sum(n["outside"] for n in nodes),
        "node_truth_max": _worst(nodes),
        "nodes_outside_examples": [n for n in nodes if n["outside"]][:20],
        "wall_s": round(wall_s, 1),
        "cpu_s": round(cpu_s, 1),
        "robot_s": round(robot_s, 1),
        "sim_speed": args.sim_speed,
        "plant": args.plant,
        "localization": args.localization,
        "loadavg": Path("/proc/loadavg").read_text().split()[:3],
    }


def _worst(nodes: list[dict[str, Any]]) -> dict[str, float]:
    """The largest true position and heading errors over the traversed nodes."""
    headings = [n["true_theta_error_deg"] for n in nodes if n["true_theta_error_deg"] is not None]
    return {
        "xy_m": max((n["true_xy_error_m"] for n in nodes), default=0.0),
        "theta_deg": max(headings, default=0.0),
    }


def main() -> int:
    """Run the orders and print the result (a table, or JSON with ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--orders", type=int, default=100)
    ap.add_argument("--sim-speed", type=float, default=20.0, help="sim seconds per wall second")
    ap.add_argument("--planning", choices=("process", "thread"), default="process")
    ap.add_argument("--plant", default="uncalibrated", help="plant profile (uncalibrated)")
    ap.add_argument("--localization", choices=("mcl", "odometry"), default="mcl")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=120.0, help="wall seconds per order")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, mosquitto_broker(Path(tmp)) as port:
        result = asyncio.run(_bench(args, Path(tmp), port))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"VDA 5050: {result['orders']} consecutive orders on the {MAP} through Mosquitto")
        print(
            "| finished | schema failures | headerId breaks | stations off on truth "
            "| nodes outside on truth | wall s | CPU s |"
        )
        print("|---:|---:|---:|---:|---:|---:|---:|")
        print(f"| {result['finished']}/{result['orders']} | {result['schema_failures']} | "
              f"{sum(result['header_breaks'].values())} | {len(result['stations_off_on_truth'])} | "
              f"{result['nodes_outside_on_truth']}/{result['nodes_traversed']} | "
              f"{result['wall_s']} | {result['cpu_s']} |")  # fmt: skip
    ok = result["finished"] == result["orders"] and not result["schema_failures"]
    return 0 if ok and not any(result["header_breaks"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
