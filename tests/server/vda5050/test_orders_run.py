"""Consecutive orders across the warehouse stations through a real Mosquitto (the short
version of ``bench/vda5050_orders.py``): all finished, each station reached, every message
schema-valid and headerIds strictly increasing per topic."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

from core.geometry import Pose, angle_diff
from server.vda5050 import Vda5050Bridge
from server.vda5050.master import MasterControl, check_stream, run_station_orders
from tests.server.vda5050.conftest import Broker, link_settings, start_runtime, true_pose

ROUTE = ["pickup_1", "dropoff_1", "pickup_2", "dropoff_2", "dock"]


async def test_five_consecutive_orders_all_finish_with_a_valid_stream(
    broker: Broker, tmp_path: Path
) -> None:
    # 10x real time, not the suite's 30x: five warehouse legs at 30x fell behind the simulated
    # robot on a busy machine (the loop then reacts late: replans, a missed station)
    runtime = await start_runtime(tmp_path, "warehouse", sim_speed=10.0)
    settings = link_settings(broker.url, serial_number="orders-1", pick_drop_s=1.0)
    bridge = Vda5050Bridge(runtime, settings)
    marked: list[tuple[str, Pose]] = []  # each node as it is marked, with the true pose then
    bridge.vehicle.on_traverse = lambda node: marked.append((node.node_id, true_pose(runtime)))
    try:
        async with MasterControl(settings, "orders-master") as master:
            await bridge.start()
            await master.position_state()
            stations = runtime.grid.stations
            outcomes = await run_station_orders(master, stations, ROUTE, "warehouse", 60.0)
            assert [(o.station, o.finished, o.errors) for o in outcomes] == [
                (name, True, ()) for name in ROUTE
            ]
            pose = runtime.state().pose
            assert pose is not None
            assert math.hypot(pose.x - stations["dock"][0], pose.y - stations["dock"][1]) <= 0.15
            # every station marked with the robot truly inside its deviation (0.15 m, 10 deg)
            truth = {name: pose for name, pose in marked if name in ROUTE}
            assert sorted(truth) == sorted(ROUTE)
            for name, true in truth.items():
                x, y, theta = stations[name]
                assert math.hypot(true.x - x, true.y - y) <= 0.15, (name, true)
                assert abs(angle_diff(true.theta, theta)) <= math.radians(10.0), (name, true)
            await asyncio.sleep(0.3)  # the last visualization messages arrive
            stream = check_stream(master.received)
            assert stream.schema_failures == ()
            assert dict(stream.header_breaks) == dict.fromkeys(stream.messages, 0)
            # one state per event at least: accepted, 2 nodes, 1 action start/finish per order
            assert stream.messages["state"] >= 4 * len(ROUTE)
            picks = [s["loads"] for s in master.states if s["orderId"] == "run-0"]
            assert picks[-1] == [{"loadId": "bin"}]  # picked at pickup_1, dropped at dropoff_1
            assert master.states[-1]["loads"] == []
    finally:
        async with asyncio.timeout(10.0):
            await bridge.stop()
        async with asyncio.timeout(10.0):
            await runtime.stop()


def test_an_order_is_not_judged_on_the_warnings_of_the_one_before() -> None:
    from server.vda5050.master import _ended

    def state(order_id: str, refers_to: str) -> dict[str, object]:
        ref = {"referenceKey": "orderId", "referenceValue": refers_to}
        error = {"errorType": "noRouteError", "errorLevel": "WARNING", "errorDescription": "x",
                 "errorReferences": [ref]}  # fmt: skip
        return {"orderId": order_id, "errors": [error], "nodeStates": [], "actionStates": []}

    ended = _ended("run-1")
    assert not ended(state("run-0", "run-0"))  # the last order's warning: not taken yet
    assert ended(state("run-0", "run-1"))  # run-1 refused
    assert ended(state("run-1", "run-1"))  # run-1 taken, then failed
