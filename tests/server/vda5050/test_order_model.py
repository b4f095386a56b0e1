"""Orders, stitching, action blocking and message shapes, without a broker."""

from __future__ import annotations

import copy
import datetime as dt
import math
import re
from typing import Any

import pytest

from core.robot import P3DX
from server.vda5050.actions import ActionBoard, ActionRun
from server.vda5050.master import NodeSpec, action, order_message
from server.vda5050.messages import (
    ConnectionState,
    Headers,
    connection_message,
    factsheet_message,
    timestamp,
    visualization_message,
)
from server.vda5050.order import Action, MessageRejected, Order, parse_order, stitch
from server.vda5050.schemas import schema_errors, unknown_fields
from server.vda5050.settings import Vda5050Settings, broker_address

STATIONS = {"home": (0.35, 3.05, 0.0)}
NODES = [NodeSpec("a", 0.35, 3.05), NodeSpec("b", 3.0, 4.5), NodeSpec("c", 7.87, 2.98)]


def headers() -> Headers:
    return Headers("master", "test-1")


def order(**kwargs: Any) -> dict[str, Any]:
    return order_message(headers(), "o1", NODES, "courtyard", **kwargs)


def parse(message: dict[str, Any]) -> Order:
    return parse_order(message, "courtyard", STATIONS)


def rejected(message: dict[str, Any]) -> MessageRejected:
    with pytest.raises(MessageRejected) as info:
        parse(message)
    return info.value


def test_timestamps_are_utc_with_hundredths_and_z() -> None:
    when = dt.datetime(2024, 8, 19, 11, 40, 3, 129999, tzinfo=dt.UTC)
    assert timestamp(when) == "2024-08-19T11:40:03.12Z"
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d\dZ", timestamp())


def test_header_ids_count_per_topic() -> None:
    h = headers()
    ids = [h.header(t)["headerId"] for t in ("state", "state", "connection", "state")]
    assert ids == [0, 1, 0, 2]


def test_own_messages_match_the_official_schemas() -> None:
    h, settings = headers(), Vda5050Settings()
    states: tuple[ConnectionState, ...] = ("ONLINE", "OFFLINE", "CONNECTIONBROKEN")
    for state in states:
        assert schema_errors("connection", connection_message(h, state)) == []
    assert schema_errors("factsheet", factsheet_message(h, P3DX, settings)) == []
    vis = visualization_message(
        h,
        {"x": 1.0, "y": 2.0, "theta": 0.5, "mapId": "m", "positionInitialized": True},
        {"vx": 0.1, "omega": 0.0},
    )
    assert schema_errors("visualization", vis) == []
    assert schema_errors("order", order()) == []
    bad = connection_message(h, "ONLINE")
    bad["connectionState"] = "ON"
    assert len(schema_errors("connection", bad)) == 1


def test_factsheet_describes_the_p3dx() -> None:
    sheet = factsheet_message(headers(), P3DX, Vda5050Settings())
    assert sheet["typeSpecification"]["agvKinematic"] == "DIFF"
    assert sheet["typeSpecification"]["maxLoadMass"] == 17.0
    assert sheet["physicalParameters"]["speedMax"] == 1.2
    types = {a["actionType"] for a in sheet["protocolFeatures"]["agvActions"]}
    assert {"pick", "drop", "cancelOrder", "startPause", "stopPause", "initPosition"} <= types


def test_a_valid_order_parses_with_sequence_ids_and_base() -> None:
    o = parse(order(released=2))
    assert [n.sequence_id for n in o.nodes] == [0, 2, 4]
    assert [e.sequence_id for e in o.edges] == [1, 3]
    assert o.base_end == 1
    assert o.nodes[1].position is not None and o.nodes[1].position.x_m == 3.0


def test_a_20_header_order_is_read_and_a_30_one_is_not() -> None:
    m = order()
    m["version"] = "2.0.0"
    assert parse(m).order_id == "o1"
    m["version"] = "3.0.0"
    assert rejected(m).error_type == "validationError"


def test_rejections_carry_the_standard_error_types() -> None:
    m = order()
    m["nodes"][1]["nodePosition"]["mapId"] = "warehouse"
    err = rejected(m)
    assert err.error_type == "orderError" and ("mapId", "warehouse") in err.references

    m = order()
    m["nodes"][0]["colour"] = "red"
    assert rejected(m).error_type == "validationError"

    m = order()
    m["edges"][0]["trajectory"] = {"degree": 1, "knotVector": [0, 1], "controlPoints": []}
    assert rejected(m).error_type == "orderError"  # defined by the standard, not supported

    m = order()
    m["nodes"][2]["sequenceId"] = 6
    assert "without gaps" in rejected(m).description

    m = order()
    m["edges"][1]["startNodeId"] = "a"
    assert rejected(m).error_type == "validationError"

    m = order()
    m["nodes"][1]["released"] = False  # an unreleased node with a released one after it
    assert "prefix" in rejected(m).description

    m = order()
    m["nodes"][1]["actions"] = [action("dance")]
    assert rejected(m).error_type == "orderError"

    m = order()
    del m["edges"][1]
    assert rejected(m).error_type == "validationError"


def test_a_node_without_position_is_a_station_of_the_map() -> None:
    m = order()
    m["nodes"][0] = {"nodeId": "home", "sequenceId": 0, "released": True, "actions": []}
    m["edges"][0]["startNodeId"] = "home"
    p = parse(m).nodes[0].position
    assert p is not None and (p.x_m, p.y_m, p.map_id) == (0.35, 3.05, "courtyard")


def test_unknown_fields_are_found_at_any_depth() -> None:
    m = order()
    m["nodes"][1]["actions"] = [{**action("drop"), "speed": 1}]
    m["extra"] = 1
    assert unknown_fields("order", m) == ["nodes[1].actions[0].speed", "extra"]


def test_an_update_stitches_at_the_decision_point() -> None:
    base = parse(order(released=2))
    update = parse(
        order_message(headers(), "o1", NODES[1:], "courtyard", update_id=1, first_sequence_id=2)
    )
    merged = stitch(base, update)
    assert [n.node_id for n in merged.nodes] == ["a", "b", "c"]
    assert [n.released for n in merged.nodes] == [True, True, True]
    assert merged.update_id == 1 and len(merged.edges) == 2


def test_an_update_that_does_not_stitch_is_refused() -> None:
    base = parse(order(released=2))
    wrong_node = parse(
        order_message(headers(), "o1", NODES[2:], "courtyard", update_id=1, first_sequence_id=4)
    )
    with pytest.raises(MessageRejected) as info:
        stitch(base, wrong_node)
    assert info.value.error_type == "orderUpdateError"
    moved = copy.deepcopy(
        order_message(headers(), "o1", NODES[1:], "courtyard", update_id=1, first_sequence_id=2)
    )
    moved["nodes"][0]["nodePosition"]["x"] = 3.5
    with pytest.raises(MessageRejected, match="must not change"):
        stitch(base, parse(moved))


def _act(aid: str, blocking: str) -> Action:
    return Action(aid, "drop", blocking)  # type: ignore[arg-type]


def test_hard_actions_run_alone_and_soft_ones_hold_the_vehicle() -> None:
    board = ActionBoard()
    actions = [_act("n1", "NONE"), _act("h1", "HARD"), _act("s1", "SOFT"), _act("s2", "SOFT")]
    board.reset(actions, lambda a: "node")
    durations = {"n1": 3.0, "h1": 1.0, "s1": 1.0, "s2": 1.0}

    def start(run: ActionRun) -> float:
        return durations[run.action.action_id]

    board.trigger(actions)
    board.step(0.0, False, start)
    status = {k: r.status for k, r in board.runs.items()}
    assert status == {"n1": "INITIALIZING", "h1": "WAITING", "s1": "WAITING", "s2": "WAITING"}
    for _ in range(4):  # the HARD action waits for the NONE one (3 s)
        board.step(1.0, False, start)
    assert board.runs["n1"].status == "FINISHED" and board.runs["h1"].status == "INITIALIZING"
    board.step(1.0, False, start)
    board.step(1.0, False, start)  # h1 done; both SOFT actions start together
    assert [board.runs[k].status for k in ("h1", "s1", "s2")] == [
        "FINISHED",
        "INITIALIZING",
        "INITIALIZING",
    ]
    assert board.holds_vehicle()
    board.step(1.0, False, start)
    board.step(1.0, False, start)
    assert all(r.status == "FINISHED" for r in board.runs.values())
    assert not board.holds_vehicle()


def test_a_none_action_does_not_hold_and_a_pause_freezes_its_clock() -> None:
    board = ActionBoard()
    a = _act("n1", "NONE")
    board.reset([a], lambda _: "node")
    board.trigger([a])
    board.step(0.0, False, lambda r: 2.0)
    assert not board.holds_vehicle()
    for _ in range(5):
        board.step(1.0, True, lambda r: 2.0)
    assert board.runs["n1"].status == "RUNNING"
    board.step(1.0, False, lambda r: 2.0)
    board.step(1.0, False, lambda r: 2.0)
    assert board.runs["n1"].status == "FINISHED"


def test_settings_come_from_the_environment_with_clear_errors() -> None:
    env = {
        "CARGA_VDA5050_BROKER": "mqtt://broker.local:1884",
        "CARGA_VDA5050_SERIAL_NUMBER": "p3dx-7",
    }
    s = Vda5050Settings.from_env(env)
    assert (s.serial_number, s.enabled, s.tls) == ("p3dx-7", True, False)
    assert broker_address(s.broker) == ("broker.local", 1884)
    assert broker_address("mqtts://b") == ("b", 8883)
    with pytest.raises(ValueError, match="mqtt://host:port"):
        Vda5050Settings.from_env({"CARGA_VDA5050_BROKER": "http://b:1"})
    with pytest.raises(ValueError, match="serial_number"):
        Vda5050Settings.from_env({"CARGA_VDA5050_SERIAL_NUMBER": "a/b"})
    assert not Vda5050Settings.from_env({}).enabled
    assert math.isclose(Vda5050Settings().deviation_theta_rad, math.radians(10.0))
