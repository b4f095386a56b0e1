"""Edge actions (started when the edge is entered, ended when it is left, under their blocking
types) and an edge's ``maxSpeed``, through a real Mosquitto."""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import AsyncGenerator
from typing import Any, cast

from server.vda5050.master import NodeSpec, action, order_message
from tests.server.vda5050.conftest import Rig
from tests.server.vda5050.test_link import GOAL, HOME, MAP, MID, check_all_valid, order_done

State = dict[str, Any]


def status_of(s: State, action_id: str) -> str:
    return next(a["actionStatus"] for a in s["actionStates"] if a["actionId"] == action_id)


async def test_edge_actions_run_while_on_their_edge_under_their_blocking_type(rig: Rig) -> None:
    m = rig.master
    carry = action("pick", "NONE", loadId="crate")  # while driving home -> mid
    unload = action("drop", "SOFT", loadId="crate", duration=3.0)  # before driving mid -> goal
    bad = action("pick", "NONE", duration="soon")
    message = order_message(m.headers, "e1", [HOME, MID, GOAL], MAP)
    message["edges"][0]["actions"] = [carry]
    message["edges"][1]["actions"] = [unload, bad]
    cid, uid = carry["actionId"], unload["actionId"]
    board, runtime = rig.bridge.vehicle.board, rig.runtime
    seen: list[tuple[float, str, str, float]] = []  # per tick: speed, carry, unload, off mid

    async def watch() -> None:
        async for tick in runtime.subscribe():
            runs = board.runs
            if tick.get("type") == "tick" and cid in runs:
                pose = tick["pose"]
                off_m = math.hypot(pose["x"] - MID.x_m, pose["y"] - MID.y_m)
                seen.append((abs(tick["v_mps"]), runs[cid].status, runs[uid].status, off_m))

    watcher = asyncio.get_running_loop().create_task(watch())
    await m.send_order(message)
    final = await m.wait_for("state", order_done("e1"), 40.0)
    watcher.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await watcher
    assert max(v for v, c, _, _ in seen if c == "RUNNING") >= 0.3  # picked while driving
    assert {u for _, c, u, _ in seen if c == "RUNNING"} == {"WAITING"}
    unloading = [(v, off) for v, _, u, off in seen if u == "RUNNING"]
    assert len(unloading) >= 25  # 3 robot seconds at 10 Hz (less the first ticks' start-up)
    # the vehicle must not drive the SOFT drop's edge, so it stops at mid: mid counts as
    # traversed (and the drop starts) only once the robot stands there, at rest throughout
    assert max(v for v, _ in unloading) <= 0.02 and max(o for _, o in unloading) <= 0.15
    assert [status_of(final, a["actionId"]) for a in (carry, unload, bad)] == [
        "FINISHED", "FINISHED", "FAILED",
    ]  # fmt: skip
    entry = next(a for a in final["actionStates"] if a["actionId"] == bad["actionId"])
    assert entry["resultDescription"] == "pick: duration must be a number of seconds; got 'soon'"
    assert final["loads"] == [] and final["lastNodeId"] == "goal"
    at_mid = next(s for s in m.states if s["orderId"] == "e1" and s["lastNodeId"] == "mid")
    assert status_of(at_mid, cid) == "FINISHED" and at_mid["loads"] == [{"loadId": "crate"}]
    check_all_valid(m)


async def _peak_speed_mps(rig: Rig, order: dict[str, Any]) -> float:
    """The largest measured forward speed while the order runs."""
    ticks = cast(AsyncGenerator[dict[str, Any], None], rig.runtime.subscribe())
    peak = 0.0

    async def watch() -> None:
        nonlocal peak
        async for tick in ticks:
            if tick.get("type") == "tick":
                peak = max(peak, abs(float(tick["v_mps"])))

    watcher = asyncio.get_running_loop().create_task(watch())
    await rig.master.send_order(order)
    await rig.master.wait_for("state", order_done(order["orderId"]), 60.0)
    watcher.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await watcher
    await ticks.aclose()
    return peak


async def test_an_edges_max_speed_caps_the_robot_on_it(rig: Rig) -> None:
    m = rig.master
    slow = order_message(m.headers, "v1", [HOME, NodeSpec("goal", GOAL.x_m, GOAL.y_m)], MAP)
    slow["edges"][0]["maxSpeed"] = 0.25
    slow_peak = await _peak_speed_mps(rig, slow)
    here = m.states[-1]["agvPosition"]
    back = order_message(m.headers, "v2", [NodeSpec("here", here["x"], here["y"]), HOME], MAP)
    free_peak = await _peak_speed_mps(rig, back)
    assert slow_peak <= 0.25 + 1e-3, slow_peak  # a hard limit (measured: the command's cap)
    assert slow_peak >= 0.25 / 1.25 - 0.01, slow_peak  # not slower than it must be
    assert free_peak >= 0.4, free_peak  # the navigator's own cap is 0.5 m/s
    check_all_valid(m)
