"""carga driven by a master control through a real Mosquitto: orders, updates, rejections,
instant actions, reconnects; every message carga sends checked against the official schema."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from typing import Any

import pytest

from core.geometry import Pose
from server.runtime import EStop, Reset
from server.vda5050 import Vda5050Bridge
from server.vda5050.master import MasterControl, NodeSpec, action, order_message
from server.vda5050.schemas import schema_errors
from tests.server.vda5050.conftest import Broker, Rig, link_settings

HOME = NodeSpec("home", 0.35, 3.05)
MID = NodeSpec("mid", 3.0, 4.5)
GOAL = NodeSpec("goal", 7.87, 2.98)
MAP = "courtyard"
State = dict[str, Any]


def check_all_valid(master: MasterControl) -> None:
    """Every message received validates, and headerIds rise strictly per topic."""
    for topic, messages in master.received.messages.items():
        for m in messages:
            assert schema_errors(topic, m) == [], (topic, m)  # type: ignore[arg-type]
        ids = [m["headerId"] for m in messages if topic != "connection"]
        assert all(b > a for a, b in zip(ids, ids[1:], strict=False)), (topic, ids)


def order_done(order_id: str) -> Callable[[State], bool]:
    def done(s: State) -> bool:
        return (
            s["orderId"] == order_id
            and not s["nodeStates"]
            and all(a["actionStatus"] in ("FINISHED", "FAILED") for a in s["actionStates"])
        )

    return done


def distance_m(s: State, node: NodeSpec) -> float:
    p = s["agvPosition"]
    return math.hypot(p["x"] - node.x_m, p["y"] - node.y_m)


def error_types(s: State) -> list[str]:
    return [e["errorType"] for e in s["errors"]]


async def test_a_three_node_order_is_driven_to_completion(rig: Rig) -> None:
    m = rig.master
    goal = NodeSpec("goal", GOAL.x_m, GOAL.y_m, 1.5708, (action("drop", "HARD", loadId="bin-1"),))
    pick = NodeSpec("mid", MID.x_m, MID.y_m, None, (action("pick", "HARD", loadId="bin-1"),))
    await m.send_order(order_message(m.headers, "o1", [HOME, pick, goal], MAP))
    first = await m.wait_for("state", lambda s: s["orderId"] == "o1", 5.0)
    assert [n["nodeId"] for n in first["nodeStates"]] == ["mid", "goal"]  # not the first node
    assert first["lastNodeId"] == "home" and first["errors"] == []
    loaded = await m.wait_for("state", lambda s: s["loads"] != [], 30.0)
    assert loaded["loads"] == [{"loadId": "bin-1"}] and loaded["lastNodeId"] == "mid"
    final = await m.wait_for("state", order_done("o1"), 40.0)
    assert (final["lastNodeId"], final["lastNodeSequenceId"]) == ("goal", 4)
    assert final["edgeStates"] == [] and final["loads"] == []
    assert [a["actionStatus"] for a in final["actionStates"]] == ["FINISHED", "FINISHED"]
    assert distance_m(final, GOAL) <= 0.15
    assert rig.runtime.state().pose is not None
    assert any(s["driving"] for s in m.states) and not final["driving"]
    await m.wait_for("visualization", lambda v: "agvPosition" in v, 2.0)
    assert len(m.received.messages["factsheet"]) >= 1
    check_all_valid(m)


async def test_an_order_update_extends_the_base_at_the_decision_point(rig: Rig) -> None:
    m = rig.master
    await m.send_order(order_message(m.headers, "o2", [HOME, MID, GOAL], MAP, released=2))
    waiting = await m.wait_for(
        "state", lambda s: s["lastNodeId"] == "mid" and not s["driving"], 30.0
    )
    assert [(n["nodeId"], n["released"]) for n in waiting["nodeStates"]] == [("goal", False)]
    assert waiting["newBaseRequest"] is True
    await asyncio.sleep(0.5)  # 15 robot seconds: it must wait at the decision point
    # where the robot is now (the last state message may predate its stop by a few cycles)
    here = rig.runtime.state().pose
    assert here is not None and math.hypot(here.x - MID.x_m, here.y - MID.y_m) <= 0.15
    update = order_message(m.headers, "o2", [MID, GOAL], MAP, update_id=1, first_sequence_id=2)
    await m.send_order(update)
    await m.send_order(update)  # a re-sent update is ignored, not an error
    final = await m.wait_for("state", order_done("o2"), 40.0)
    assert (final["orderUpdateId"], final["lastNodeSequenceId"]) == (1, 4)
    assert final["errors"] == []
    older = order_message(m.headers, "o2", [MID, GOAL], MAP, update_id=0, first_sequence_id=2)
    await m.send_order(older)
    refused = await m.wait_for("state", lambda s: s["errors"] != [], 5.0)
    assert error_types(refused) == ["orderUpdateError"] and refused["orderUpdateId"] == 1
    check_all_valid(m)


async def test_bad_orders_are_rejected_in_errors_and_the_current_order_kept(rig: Rig) -> None:
    m = rig.master
    v20 = order_message(m.headers, "o3", [HOME], MAP)
    v20["version"] = "2.0.0"
    await m.send_order(v20)  # a one-node order at the vehicle: accepted and done at once
    await m.wait_for("state", lambda s: s["orderId"] == "o3" and s["lastNodeId"] == "home", 5.0)

    bad_map = order_message(m.headers, "o4", [HOME, MID], "warehouse")
    unknown_field = {**order_message(m.headers, "o5", [HOME, MID], MAP), "priority": 1}
    no_stitch = order_message(m.headers, "o3", [MID, GOAL], MAP, update_id=1, first_sequence_id=2)
    far_start = order_message(m.headers, "o6", [GOAL, MID], MAP)
    for message in (bad_map, unknown_field, no_stitch, far_start):
        await m.send_order(message)
    await m.send("order", {"orderId": "o7"})  # no header, no nodes: malformed
    s = await m.wait_for("state", lambda s: len(s["errors"]) == 5, 5.0)
    assert error_types(s) == [
        "orderError",
        "validationError",
        "orderUpdateError",
        "noRouteError",
        "validationError",
    ]
    assert (s["orderId"], s["orderUpdateId"], s["nodeStates"]) == ("o3", 0, [])
    assert {"referenceKey": "mapId", "referenceValue": "warehouse"} in s["errors"][0][
        "errorReferences"
    ]
    # an accepted order clears the warnings
    await m.send_order(order_message(m.headers, "o8", [HOME], MAP))
    cleared = await m.wait_for("state", lambda s: s["orderId"] == "o8", 5.0)
    assert cleared["errors"] == []
    check_all_valid(m)


async def test_a_new_order_is_refused_while_one_runs(rig: Rig) -> None:
    m = rig.master
    await m.send_order(order_message(m.headers, "o9", [HOME, GOAL], MAP))
    await m.wait_for("state", lambda s: s["driving"], 10.0)
    await m.send_order(order_message(m.headers, "o10", [HOME, MID], MAP))
    s = await m.wait_for("state", lambda s: s["errors"] != [], 5.0)
    assert error_types(s) == ["orderError"] and s["orderId"] == "o9"
    await m.wait_for("state", order_done("o9"), 40.0)


async def test_cancel_order_mid_edge_stops_the_robot(rig: Rig) -> None:
    m = rig.master
    await m.send_order(order_message(m.headers, "c1", [HOME, GOAL], MAP))
    await m.wait_for("state", lambda s: s["driving"] and s["agvPosition"]["x"] > 2.0, 20.0)
    cancel = action("cancelOrder", "NONE")
    await m.instant(cancel)
    done = await m.wait_for(
        "state",
        lambda s: any(
            a["actionId"] == cancel["actionId"] and a["actionStatus"] == "FINISHED"
            for a in s["actionStates"]
        ),
        10.0,
    )
    assert not done["driving"] and done["nodeStates"] == [] and done["edgeStates"] == []
    assert done["orderId"] == "c1" and done["lastNodeId"] == "home"
    assert distance_m(done, GOAL) > 1.0
    await asyncio.sleep(0.3)  # 9 robot seconds: it stays where it stopped
    assert (
        math.hypot(
            m.states[-1]["agvPosition"]["x"] - done["agvPosition"]["x"],
            m.states[-1]["agvPosition"]["y"] - done["agvPosition"]["y"],
        )
        < 0.1
    )
    again = action("cancelOrder", "NONE")
    await m.instant(again)
    s = await m.wait_for("state", lambda s: "noOrderToCancel" in error_types(s), 5.0)
    assert {
        "actionId": again["actionId"],
        "actionType": "cancelOrder",
        "actionStatus": "FAILED",
        "resultDescription": "no order to cancel",
    } in s["actionStates"]
    here = done["agvPosition"]
    restart = NodeSpec("here", here["x"], here["y"])
    await m.send_order(order_message(m.headers, "c2", [restart, GOAL], MAP))
    final = await m.wait_for("state", order_done("c2"), 40.0)
    assert distance_m(final, GOAL) <= 0.15
    check_all_valid(m)


async def test_pause_holds_the_robot_and_resume_finishes_the_order(rig: Rig) -> None:
    m = rig.master
    await m.send_order(order_message(m.headers, "p1", [HOME, GOAL], MAP))
    await m.wait_for("state", lambda s: s["driving"] and s["agvPosition"]["x"] > 1.5, 20.0)
    await m.instant(action("startPause", "HARD"))
    paused = await m.wait_for("state", lambda s: s["paused"] and not s["driving"], 5.0)
    await asyncio.sleep(0.5)
    still = m.states[-1]
    assert still["paused"] and len(still["nodeStates"]) == 1
    moved = math.hypot(
        still["agvPosition"]["x"] - paused["agvPosition"]["x"],
        still["agvPosition"]["y"] - paused["agvPosition"]["y"],
    )
    assert moved < 0.1
    await m.instant(action("stopPause", "HARD"))
    final = await m.wait_for("state", order_done("p1"), 40.0)
    assert not final["paused"] and distance_m(final, GOAL) <= 0.15
    check_all_valid(m)


async def test_instant_actions_are_answered(rig: Rig, monkeypatch: pytest.MonkeyPatch) -> None:
    m = rig.master
    sheets = len(m.received.messages["factsheet"])
    await m.instant(action("factsheetRequest", "NONE"))
    await m.wait_for("factsheet", lambda f: len(m.received.messages["factsheet"]) > sheets, 5.0)
    before = len(m.states)
    await m.instant(action("stateRequest", "NONE"))
    await m.wait_for("state", lambda s: len(m.states) > before, 5.0)

    monkeypatch.delattr(type(rig.runtime), "set_pose", raising=False)
    no_setter = action("initPosition", "HARD", x=0.4, y=3.0, theta=0.1, mapId=MAP)
    await m.instant(no_setter)
    s = await m.wait_for(
        "state",
        lambda s: any(a["actionId"] == no_setter["actionId"] for a in s["actionStates"]),
        5.0,
    )
    entry = next(a for a in s["actionStates"] if a["actionId"] == no_setter["actionId"])
    assert entry["actionStatus"] == "FAILED" and "set_pose" in entry["resultDescription"]

    poses: list[Pose] = []
    monkeypatch.setattr(
        type(rig.runtime), "set_pose", lambda self, p: poses.append(p), raising=False
    )
    with_setter = action("initPosition", "HARD", x=0.4, y=3.0, theta=0.1, mapId=MAP)
    await m.instant(with_setter, action("dance", "NONE"))
    s = await m.wait_for("state", lambda s: "actionError" in error_types(s), 5.0)
    entry = next(a for a in s["actionStates"] if a["actionId"] == with_setter["actionId"])
    assert entry["actionStatus"] == "FINISHED" and poses == [Pose(0.4, 3.0, 0.1)]
    assert [a["actionStatus"] for a in s["actionStates"] if a["actionType"] == "dance"] == [
        "FAILED"
    ]
    check_all_valid(m)


async def test_an_init_position_off_the_map_fails_saying_where_the_map_is(rig: Rig) -> None:
    m = rig.master
    before = rig.runtime.localization().pose
    off = action("initPosition", "HARD", x=500.0, y=3.0, theta=0.0, mapId=MAP)
    await m.instant(off)
    s = await m.wait_for(
        "state",
        lambda s: any(
            a["actionId"] == off["actionId"] and a["actionStatus"] == "FAILED"
            for a in s["actionStates"]
        ),
        5.0,
    )
    entry = next(a for a in s["actionStates"] if a["actionId"] == off["actionId"])
    assert "lies outside the map, which spans" in entry["resultDescription"]
    after = rig.runtime.localization().pose
    assert math.hypot(after.x - before.x, after.y - before.y) < 0.05  # the belief is kept
    check_all_valid(m)


async def test_an_emergency_stop_is_reported_in_the_safety_state(rig: Rig) -> None:
    m = rig.master
    await rig.runtime.submit(EStop())
    await m.instant(action("stateRequest", "NONE"))
    s = await m.wait_for("state", lambda s: s["safetyState"]["eStop"] == "MANUAL", 5.0)
    assert s["operatingMode"] == "AUTOMATIC"
    await rig.runtime.submit(Reset())
    await m.instant(action("stateRequest", "NONE"))
    await m.wait_for("state", lambda s: s["safetyState"]["eStop"] == "NONE", 5.0)


async def test_the_order_survives_a_broker_restart(rig: Rig) -> None:
    m, broker = rig.master, rig.broker
    await m.send_order(order_message(m.headers, "r1", [HOME, MID, GOAL], MAP))
    await m.wait_for("state", lambda s: s["driving"], 10.0)
    connects = rig.bridge.link.connects
    broker.kill()
    await asyncio.sleep(0.3)
    broker.start()
    async with MasterControl(rig.bridge.settings, "carga-master-2") as m2:
        await m2.wait_for("connection", lambda c: c["connectionState"] == "ONLINE", 10.0)
        final = await m2.wait_for("state", order_done("r1"), 40.0)
        assert (final["lastNodeId"], final["lastNodeSequenceId"]) == ("goal", 4)
        assert rig.bridge.link.connects == connects + 1
        check_all_valid(m2)


class _Cut:
    """A TCP relay between the vehicle and the broker that the test can cut."""

    def __init__(self, broker_port: int) -> None:
        self.broker_port = broker_port
        self.writers: list[asyncio.StreamWriter] = []
        self.server: asyncio.Server | None = None

    async def start(self) -> int:
        self.server = await asyncio.start_server(self._relay, "127.0.0.1", 0)
        return int(self.server.sockets[0].getsockname()[1])

    async def _relay(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self.broker_port)
        self.writers += [writer, up_writer]

        async def pipe(src: asyncio.StreamReader, dst: asyncio.StreamWriter) -> None:
            try:
                while data := await src.read(65536):
                    dst.write(data)
                    await dst.drain()
            except (ConnectionError, OSError):
                pass
            finally:
                dst.close()

        await asyncio.gather(pipe(reader, up_writer), pipe(up_reader, writer))

    def cut(self) -> None:
        for w in self.writers:
            w.transport.abort()
        self.writers.clear()

    async def close(self) -> None:
        self.cut()
        if self.server is not None:
            self.server.close()


async def test_a_lost_link_leaves_connectionbroken_and_a_clean_stop_offline(
    broker: Broker, rig: Rig
) -> None:
    relay = _Cut(broker.port)
    port = await relay.start()
    settings = link_settings(f"mqtt://127.0.0.1:{port}", serial_number="test-2")
    vehicle = Vda5050Bridge(rig.runtime, settings)
    direct = link_settings(broker.url, serial_number="test-2")  # the master skips the relay
    async with MasterControl(direct, "carga-master-3") as m:
        await vehicle.start()
        await m.wait_for("connection", lambda c: c["connectionState"] == "ONLINE", 10.0)
        await m.wait_for("state", lambda s: True, 5.0)
        relay.cut()
        await m.wait_for("connection", lambda c: c["connectionState"] == "CONNECTIONBROKEN", 5.0)
        before = len(m.states)
        await m.wait_for("connection", lambda c: c["connectionState"] == "ONLINE", 10.0)
        await m.wait_for("state", lambda s: len(m.states) > before, 5.0)
        await vehicle.stop()
        await m.wait_for("connection", lambda c: c["connectionState"] == "OFFLINE", 5.0)
    async with MasterControl(direct, "carga-master-4") as late:  # the retained message
        last = await late.wait_for("connection", lambda c: True, 5.0)
        assert last["connectionState"] == "OFFLINE"
    await relay.close()


async def test_a_lost_robot_is_reported_as_a_localization_error(
    rig: Rig, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dataclasses import replace

    state = rig.runtime.state
    est = state().localization
    assert est is not None

    def lost() -> Any:
        s = state()
        return replace(s, localization=replace(s.localization or est, status="lost"))

    monkeypatch.setattr(rig.runtime, "state", lost)
    await rig.master.instant(action("stateRequest", "NONE"))
    s = await rig.master.wait_for("state", lambda s: s["errors"] != [], 5.0)
    assert error_types(s) == ["localizationError"]
    assert s["agvPosition"]["positionInitialized"] is False
    check_all_valid(rig.master)
