"""A tiny VDA 5050 master control: builds orders and instant actions, sends them and watches
the vehicle's messages. For operators who want to try the link (``carga vda5050``), for the
tests and for the latency bench; not a fleet manager."""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, cast

import aiomqtt

from server.vda5050.messages import Headers, topic_name
from server.vda5050.schemas import Topic, schema_errors
from server.vda5050.settings import Vda5050Settings, broker_address

#: The vehicle's topics a master listens to.
VEHICLE_TOPICS: tuple[Topic, ...] = ("state", "connection", "factsheet", "visualization")


@dataclass(frozen=True)
class NodeSpec:
    """A node of an order to build: where it is, and the actions it carries."""

    node_id: str
    x_m: float
    y_m: float
    theta_rad: float | None = None
    actions: tuple[dict[str, Any], ...] = ()
    deviation_xy_m: float | None = None


def action(action_type: str, blocking: str = "HARD", **params: Any) -> dict[str, Any]:
    """An ``action`` object with a fresh UUID."""
    found: dict[str, Any] = {
        "actionId": str(uuid.uuid4()),
        "actionType": action_type,
        "blockingType": blocking,
    }
    if params:
        found["actionParameters"] = [{"key": k, "value": v} for k, v in params.items()]
    return found


def order_message(
    headers: Headers,
    order_id: str,
    nodes: Sequence[NodeSpec],
    map_id: str,
    update_id: int = 0,
    released: int | None = None,
    first_sequence_id: int = 0,
) -> dict[str, Any]:
    """An ``order`` (or order update) over ``nodes`` with continuous sequenceIds.

    Args:
        headers: the master's header counters.
        order_id: the order's id (an update keeps it).
        nodes: the nodes in traversal order (an update starts at the stitching node).
        map_id: the map the node positions are on.
        update_id: ``orderUpdateId``.
        released: how many nodes form the base (default: all); the edges between them too.
        first_sequence_id: the first node's sequenceId (an update's stitching node keeps its).
    """
    base = len(nodes) if released is None else released
    node_objs, edge_objs = [], []
    for i, n in enumerate(nodes):
        position: dict[str, Any] = {"x": n.x_m, "y": n.y_m, "mapId": map_id}
        if n.theta_rad is not None:
            position["theta"] = n.theta_rad
        if n.deviation_xy_m is not None:
            position["allowedDeviationXY"] = n.deviation_xy_m
        node_objs.append({
            "nodeId": n.node_id, "sequenceId": first_sequence_id + 2 * i,
            "released": i < base, "nodePosition": position, "actions": list(n.actions),
        })  # fmt: skip
        if i + 1 < len(nodes):
            edge_objs.append({
                "edgeId": f"{n.node_id}->{nodes[i + 1].node_id}",
                "sequenceId": first_sequence_id + 2 * i + 1, "released": i + 1 < base,
                "startNodeId": n.node_id, "endNodeId": nodes[i + 1].node_id, "actions": [],
            })  # fmt: skip
    return {
        **headers.header("order"),
        "orderId": order_id,
        "orderUpdateId": update_id,
        "nodes": node_objs,
        "edges": edge_objs,
    }


@dataclass
class Received:
    """Everything the master has heard from the vehicle, per topic, in arrival order."""

    messages: dict[str, list[dict[str, Any]]] = field(
        default_factory=lambda: {t: [] for t in VEHICLE_TOPICS}
    )
    arrived_s: dict[str, list[float]] = field(
        default_factory=lambda: {t: [] for t in VEHICLE_TOPICS}
    )


class MasterControl:
    """An MQTT client on the master's side of one vehicle's topics.

    Args:
        settings: broker and the vehicle's topic levels (the vehicle's own settings do).
        client_id: this master's MQTT client id.
    """

    def __init__(self, settings: Vda5050Settings, client_id: str = "carga-master") -> None:
        self.settings = settings
        self.headers = Headers("carga-master", settings.serial_number)
        self.received = Received()
        self._client_id = client_id
        self._client: aiomqtt.Client | None = None
        self._reader: asyncio.Task[None] | None = None
        self._changed = asyncio.Event()

    async def __aenter__(self) -> MasterControl:
        host, port = broker_address(self.settings.broker)
        self._client = aiomqtt.Client(host, port, identifier=self._client_id, timeout=10.0)
        await self._client.__aenter__()
        for topic in VEHICLE_TOPICS:
            await self._client.subscribe(topic_name(self.settings, topic), 1)
        self._reader = asyncio.get_running_loop().create_task(self._read())
        return self

    async def __aexit__(
        self, kind: type[BaseException] | None, err: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._reader is not None:
            self._reader.cancel()
            with contextlib.suppress(asyncio.CancelledError, aiomqtt.MqttError):
                await self._reader
        if self._client is not None:
            with contextlib.suppress(aiomqtt.MqttError):
                await self._client.__aexit__(kind, err, tb)

    async def _read(self) -> None:
        assert self._client is not None
        names = {topic_name(self.settings, t): t for t in VEHICLE_TOPICS}
        async for message in self._client.messages:
            topic = names.get(message.topic.value)
            if topic is None or not isinstance(message.payload, bytes | bytearray):
                continue
            self.received.messages[topic].append(json.loads(message.payload))
            self.received.arrived_s[topic].append(time.monotonic())
            self._changed.set()

    async def send(self, topic: Topic, message: dict[str, Any]) -> None:
        """Publish ``message`` on one of the vehicle's input topics (QoS 0)."""
        assert self._client is not None
        await self._client.publish(topic_name(self.settings, topic), json.dumps(message), 0)

    async def send_order(self, message: dict[str, Any]) -> None:
        """Send an order (or an order update)."""
        await self.send("order", message)

    async def instant(self, *actions: dict[str, Any]) -> None:
        """Send instant actions."""
        await self.send(
            "instantActions", {**self.headers.header("instantActions"), "actions": list(actions)}
        )

    @property
    def states(self) -> list[dict[str, Any]]:
        """Every state received."""
        return self.received.messages["state"]

    async def wait_for(
        self, topic: Topic, check: Callable[[dict[str, Any]], bool], timeout_s: float
    ) -> dict[str, Any]:
        """The first message on ``topic`` from now on (or the latest one) that passes ``check``.

        Raises:
            TimeoutError: none came within ``timeout_s`` wall seconds (the message says the
                last one seen).
        """
        seen = self.received.messages[topic]
        start = max(0, len(seen) - 1)
        deadline = time.monotonic() + timeout_s
        while True:
            for message in seen[start:]:
                if check(message):
                    return message
            start = len(seen)
            left = deadline - time.monotonic()
            if left <= 0:
                last = _brief(seen[-1]) if seen else "none"
                raise TimeoutError(f"no matching {topic} within {timeout_s} s; last: {last}")
            self._changed.clear()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(left):
                    await self._changed.wait()

    async def position_state(self, timeout_s: float = 10.0) -> dict[str, Any]:
        """A state that carries the vehicle's ``agvPosition``, asking for one every half second
        (the first states may go out before the robot's first report, and an idle vehicle
        reports only every 30 s).

        Raises:
            TimeoutError: none came within ``timeout_s`` wall seconds.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            await self.instant(action("stateRequest", "NONE"))
            left = deadline - time.monotonic()
            try:
                return await self.wait_for("state", _has_position, min(0.5, max(left, 0.0)))
            except TimeoutError:
                if time.monotonic() >= deadline:
                    raise


@dataclass(frozen=True)
class OrderOutcome:
    """How one order of :func:`run_station_orders` ended.

    Args:
        order_id: the order's id.
        station: the station it drove to.
        finished: every node traversed and every action FINISHED, with no error.
        errors: ``errorType: errorDescription`` of the errors it ended with.
        wall_s: wall seconds from sending it to its end.
    """

    order_id: str
    station: str
    finished: bool
    errors: tuple[str, ...]
    wall_s: float


def load_action(station: str) -> tuple[dict[str, Any], ...]:
    """A ``pick`` at a ``pickup…`` station, a ``drop`` at a ``dropoff…`` one, else nothing."""
    if station.startswith("pickup"):
        return (action("pick", "HARD", loadId="bin"),)
    if station.startswith("dropoff"):
        return (action("drop", "HARD", loadId="bin"),)
    return ()


async def run_station_orders(
    master: MasterControl,
    stations: Mapping[str, tuple[float, float, float]],
    route: Sequence[str],
    map_id: str,
    timeout_s: float,
    prefix: str = "run",
) -> list[OrderOutcome]:
    """Send one order per station of ``route``, each after the last ended: from where the
    vehicle stands to the station (a pick or drop there, see :func:`load_action`).

    An order that ends with an error (or runs past ``timeout_s`` wall seconds) is cancelled
    and counted as not finished; the run goes on with the next.
    """
    outcomes: list[OrderOutcome] = []
    for k, name in enumerate(route):
        state = await master.position_state()
        here = state["agvPosition"]
        x, y, theta = stations[name]
        nodes = [NodeSpec(f"{prefix}-{k}-start", here["x"], here["y"], None, (), 0.5),
                 NodeSpec(name, x, y, theta, load_action(name))]  # fmt: skip
        order_id = f"{prefix}-{k}"
        sent_s = time.monotonic()
        await master.send_order(order_message(master.headers, order_id, nodes, map_id))
        try:
            final = await master.wait_for("state", _ended(order_id), timeout_s)
            errors = tuple(f"{e['errorType']}: {e['errorDescription']}" for e in final["errors"])
        except TimeoutError as err:
            final, errors = None, (f"timeout: {err}",)
        finished = final is not None and not errors and _all_finished(final)
        outcomes.append(OrderOutcome(order_id, name, finished, errors, time.monotonic() - sent_s))
        if not finished:
            cancel = action("cancelOrder", "NONE")
            await master.instant(cancel)
            with contextlib.suppress(TimeoutError):
                cancelled = _action_is_done(cancel["actionId"])
                await master.wait_for("state", cancelled, 30.0)
    return outcomes


def _has_position(state: dict[str, Any]) -> bool:
    return "agvPosition" in state


def _ended(order_id: str) -> Callable[[dict[str, Any]], bool]:
    def ended(s: dict[str, Any]) -> bool:
        if s["orderId"] != order_id:  # refused (the state names the previous order), or not
            return any(_refers_to(e, order_id) for e in s["errors"])  # yet taken: warnings
        return bool(s["errors"]) or (not s["nodeStates"] and _all_done(s))  # of the last one

    return ended


def _refers_to(error: dict[str, Any], order_id: str) -> bool:
    refs = error.get("errorReferences", ())
    return any(r["referenceKey"] == "orderId" and r["referenceValue"] == order_id for r in refs)


def _all_done(s: dict[str, Any]) -> bool:
    return all(a["actionStatus"] in ("FINISHED", "FAILED") for a in s["actionStates"])


def _all_finished(s: dict[str, Any]) -> bool:
    return all(a["actionStatus"] == "FINISHED" for a in s["actionStates"])


def _action_is_done(action_id: str) -> Callable[[dict[str, Any]], bool]:
    def done(s: dict[str, Any]) -> bool:
        return any(
            a["actionId"] == action_id and a["actionStatus"] in ("FINISHED", "FAILED")
            for a in s["actionStates"]
        )

    return done


@dataclass(frozen=True)
class StreamCheck:
    """What the master heard, checked: messages per topic, schema failures, headerId breaks.

    Args:
        messages: messages received per topic.
        schema_failures: ``topic #headerId: problem`` of every message its schema rejects.
        header_breaks: per topic, how many messages did not have a larger headerId than the
            one before.
    """

    messages: Mapping[str, int]
    schema_failures: tuple[str, ...]
    header_breaks: Mapping[str, int]

    @property
    def ok(self) -> bool:
        """Every message valid and every topic's headerIds strictly increasing."""
        return not self.schema_failures and not any(self.header_breaks.values())


def check_stream(received: Received) -> StreamCheck:
    """Validate everything received against the official schemas and check that headerIds
    rise strictly per topic (VDA 5050 2.1 §6.1)."""
    failures: list[str] = []
    breaks: dict[str, int] = {}
    for topic, messages in received.messages.items():
        for m in messages:
            failures += [f"{topic} #{m.get('headerId')}: {p}"
                         for p in schema_errors(cast(Topic, topic), m)]  # fmt: skip
        ids = [m.get("headerId", -1) for m in messages]
        breaks[topic] = sum(1 for a, b in zip(ids, ids[1:], strict=False) if not b > a)
    counts = {t: len(m) for t, m in received.messages.items()}
    return StreamCheck(counts, tuple(failures), breaks)


def _brief(message: dict[str, Any], max_chars: int = 1200) -> str:
    """``message`` as JSON for an error, its errors and information first (the fields that
    say why an order waits), cut at ``max_chars``."""
    first = {k: message[k] for k in ("errors", "information") if k in message}
    return json.dumps({**first, **message})[:max_chars]
