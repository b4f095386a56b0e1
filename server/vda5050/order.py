"""VDA 5050 orders as values: parsing with the schema and the standard's semantic rules, and
order updates stitched onto the base (2.1 §6.6). Pure: no clock, no I/O."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from core.errors import CargaError
from server.vda5050.messages import PROTOCOL_MAJOR, SUPPORTED_ACTIONS
from server.vda5050.schemas import Topic, schema_errors, unknown_fields

BlockingType = Literal["NONE", "SOFT", "HARD"]

#: Optional fields a node, its position and an edge may carry that carga uses or may ignore
#: (descriptions); any other optional field is one carga cannot honour (an ``orderError``).
_NODE_FIELDS = frozenset({"nodeId", "sequenceId", "released", "actions", "nodePosition",
                          "nodeDescription"})  # fmt: skip
_POSITION_FIELDS = frozenset({"x", "y", "theta", "mapId", "allowedDeviationXY",
                              "allowedDeviationTheta", "mapDescription"})  # fmt: skip
_EDGE_FIELDS = frozenset({"edgeId", "sequenceId", "released", "startNodeId", "endNodeId",
                          "actions", "maxSpeed", "edgeDescription"})  # fmt: skip
_ORDER_FIELDS = frozenset({"headerId", "timestamp", "version", "manufacturer", "serialNumber",
                           "orderId", "orderUpdateId", "nodes", "edges"})  # fmt: skip


class MessageRejected(CargaError, ValueError):
    """An order or instant action carga will not take; reported in ``state.errors``.

    Args:
        error_type: the standard's error type (``validationError``, ``orderError``,
            ``orderUpdateError``, ``noRouteError``, …).
        description: what is wrong and how to fix it.
        references: ``(referenceKey, referenceValue)`` pairs that point at the culprit.
    """

    def __init__(
        self, error_type: str, description: str, references: Sequence[tuple[str, str]] = ()
    ) -> None:
        super().__init__(description)
        self.error_type = error_type
        self.description = description
        self.references = tuple(references)


@dataclass(frozen=True)
class Action:
    """One action of an order or an instant-actions message."""

    action_id: str
    action_type: str
    blocking_type: BlockingType
    parameters: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def from_message(cls, raw: Mapping[str, Any]) -> Action:
        """From a schema-valid ``action`` object."""
        params = {p["key"]: p["value"] for p in raw.get("actionParameters", [])}
        return cls(raw["actionId"], raw["actionType"], raw["blockingType"], params)


@dataclass(frozen=True)
class NodePosition:
    """Where a node is, in the map frame (m, rad); deviations ``None`` when the order gives none."""

    x_m: float
    y_m: float
    theta_rad: float | None
    map_id: str
    deviation_xy_m: float | None = None
    deviation_theta_rad: float | None = None


@dataclass(frozen=True)
class Node:
    """An order node; ``raw`` is its message object (stitching compares content)."""

    node_id: str
    sequence_id: int
    released: bool
    position: NodePosition | None
    actions: tuple[Action, ...]
    raw: Mapping[str, Any] = field(compare=False, repr=False, default_factory=dict)


@dataclass(frozen=True)
class Edge:
    """An order edge from ``start_node_id`` to ``end_node_id``."""

    edge_id: str
    sequence_id: int
    released: bool
    start_node_id: str
    end_node_id: str
    max_speed_mps: float | None
    actions: tuple[Action, ...]


@dataclass(frozen=True)
class Order:
    """An order: nodes and edges in traversal order (edge ``i`` joins nodes ``i`` and ``i+1``)."""

    order_id: str
    update_id: int
    nodes: tuple[Node, ...]
    edges: tuple[Edge, ...]

    @property
    def base_end(self) -> int:
        """Index of the last released node (the decision point)."""
        return max(i for i, n in enumerate(self.nodes) if n.released)

    def actions(self) -> tuple[Action, ...]:
        """Every node and edge action, in sequence order."""
        found: list[Action] = []
        for i, node in enumerate(self.nodes):
            found.extend(node.actions)
            if i < len(self.edges):
                found.extend(self.edges[i].actions)
        return tuple(found)


def check_header(topic: Topic, message: Any) -> None:
    """Schema, major version and field names of an incoming message.

    Raises:
        MessageRejected: ``validationError`` with every problem found.
    """
    problems = schema_errors(topic, message)
    if problems:
        raise MessageRejected(
            "validationError", f"{topic} does not match the VDA 5050 2.1.0 schema: "
            + "; ".join(problems[:5]), [("topic", topic)],
        )  # fmt: skip
    version = str(message["version"])
    if version.split(".")[0] != str(PROTOCOL_MAJOR):
        raise MessageRejected(
            "validationError",
            f"{topic} has version {version!r}; this vehicle speaks {PROTOCOL_MAJOR}.x "
            f"(send it on the v{PROTOCOL_MAJOR} topics with a {PROTOCOL_MAJOR}.x header)",
            [("topic", topic), ("headerId", str(message["headerId"]))],
        )
    unknown = unknown_fields(topic, message)
    if unknown:
        raise MessageRejected(
            "validationError",
            f"{topic} has fields VDA 5050 2.1.0 does not define: {', '.join(unknown[:5])}; "
            "remove them",
            [("topic", topic), ("headerId", str(message["headerId"]))],
        )


def parse_order(message: Any, map_id: str, stations: Mapping[str, Any]) -> Order:
    """A validated order from its message.

    Args:
        message: the decoded JSON of an ``order`` message.
        map_id: the active map (``nodePosition.mapId`` must name it).
        stations: named poses ``(x_m, y_m, theta_rad)`` of the active map: a node without a
            ``nodePosition`` must be named after one of them.

    Raises:
        MessageRejected: ``validationError`` (malformed) or ``orderError`` (something this
            vehicle cannot do).
    """
    check_header("order", message)
    ref = [("orderId", message["orderId"]), ("orderUpdateId", str(message["orderUpdateId"]))]
    _check_supported_fields(message, ref)
    nodes = tuple(_node(raw, map_id, stations, ref) for raw in message["nodes"])
    edges = tuple(_edge(raw, ref) for raw in message["edges"])
    order = Order(message["orderId"], message["orderUpdateId"], nodes, edges)
    _check_graph(order, ref)
    return order


def _check_supported_fields(message: Mapping[str, Any], ref: list[tuple[str, str]]) -> None:
    unsupported = [k for k in message if k not in _ORDER_FIELDS]
    for i, node in enumerate(message["nodes"]):
        unsupported += [f"nodes[{i}].{k}" for k in node if k not in _NODE_FIELDS]
        position = node.get("nodePosition", {})
        unsupported += [f"nodes[{i}].nodePosition.{k}" for k in position
                        if k not in _POSITION_FIELDS]  # fmt: skip
    for i, edge in enumerate(message["edges"]):
        unsupported += [f"edges[{i}].{k}" for k in edge if k not in _EDGE_FIELDS]
    if unsupported:
        raise MessageRejected(
            "orderError",
            f"this vehicle does not support {', '.join(unsupported[:5])} (its factsheet lists "
            "what it does); send the order without them",
            ref,
        )


def _node(raw: Mapping[str, Any], map_id: str, stations: Mapping[str, Any],
          ref: list[tuple[str, str]]) -> Node:  # fmt: skip
    node_ref = [*ref, ("nodeId", raw["nodeId"])]
    pos = raw.get("nodePosition")
    position: NodePosition | None = None
    if pos is not None:
        if pos["mapId"] != map_id:
            raise MessageRejected(
                "orderError",
                f"node {raw['nodeId']!r} is on map {pos['mapId']!r}; this vehicle drives on "
                f"map {map_id!r}",
                [*node_ref, ("mapId", pos["mapId"])],
            )
        position = NodePosition(
            float(pos["x"]), float(pos["y"]), _opt(pos.get("theta")), pos["mapId"],
            _opt(pos.get("allowedDeviationXY")), _opt(pos.get("allowedDeviationTheta")),
        )  # fmt: skip
    elif raw["nodeId"] in stations:
        x, y, theta = stations[raw["nodeId"]]
        position = NodePosition(float(x), float(y), float(theta), map_id)
    elif raw["released"]:
        raise MessageRejected(
            "orderError",
            f"node {raw['nodeId']!r} has no nodePosition and is no station of the active map; "
            "give its nodePosition (x, y, mapId)",
            node_ref,
        )
    actions = tuple(_action(a, "NODE", node_ref) for a in raw["actions"])
    return Node(raw["nodeId"], raw["sequenceId"], raw["released"], position, actions, raw)


def _edge(raw: Mapping[str, Any], ref: list[tuple[str, str]]) -> Edge:
    edge_ref = [*ref, ("edgeId", raw["edgeId"])]
    actions = tuple(_action(a, "EDGE", edge_ref) for a in raw["actions"])
    speed = _opt(raw.get("maxSpeed"))
    if speed is not None and speed <= 0:
        raise MessageRejected(
            "validationError", f"edge {raw['edgeId']!r}: maxSpeed must be > 0 m/s; got {speed}",
            edge_ref,
        )  # fmt: skip
    return Edge(raw["edgeId"], raw["sequenceId"], raw["released"], raw["startNodeId"],
                raw["endNodeId"], speed, actions)  # fmt: skip


def _action(raw: Mapping[str, Any], scope: str, ref: list[tuple[str, str]]) -> Action:
    action = Action.from_message(raw)
    if scope not in SUPPORTED_ACTIONS.get(action.action_type, ()):
        raise MessageRejected(
            "orderError",
            f"action {action.action_type!r} is not supported as a {scope.lower()} action "
            "by this vehicle (see its factsheet's agvActions)",
            [*ref, ("actionId", action.action_id), ("actionType", action.action_type)],
        )
    return action


def _check_graph(order: Order, ref: list[tuple[str, str]]) -> None:
    """Edge count, continuous sequenceIds, edges joining neighbours, a released prefix."""
    nodes, edges = order.nodes, order.edges
    if not nodes:
        raise MessageRejected("validationError", "an order needs at least one node", ref)
    if len(edges) != len(nodes) - 1:
        raise MessageRejected(
            "validationError",
            f"an order with {len(nodes)} nodes needs {len(nodes) - 1} edges; got {len(edges)}",
            ref,
        )
    elements: list[Node | Edge] = []
    for i, node in enumerate(nodes):
        elements.append(node)
        if i < len(edges):
            elements.append(edges[i])
    first = nodes[0].sequence_id
    for k, element in enumerate(elements):
        if element.sequence_id != first + k:
            name = element.node_id if isinstance(element, Node) else element.edge_id
            raise MessageRejected(
                "validationError",
                f"sequenceIds must run on without gaps over nodes and edges: {name!r} has "
                f"{element.sequence_id}, expected {first + k}",
                ref,
            )
    for i, edge in enumerate(edges):
        if (edge.start_node_id, edge.end_node_id) != (nodes[i].node_id, nodes[i + 1].node_id):
            raise MessageRejected(
                "validationError",
                f"edge {edge.edge_id!r} must join {nodes[i].node_id!r} to "
                f"{nodes[i + 1].node_id!r}; it joins {edge.start_node_id!r} to "
                f"{edge.end_node_id!r}",
                [*ref, ("edgeId", edge.edge_id)],
            )
    released = [e.released for e in elements]
    if not released[0] or any(released[k] and not released[k - 1] for k in range(1, len(released))):
        raise MessageRejected(
            "validationError",
            "the released elements (the base) must be a prefix starting at the first node: "
            "nothing may be released after an unreleased node or edge",
            ref,
        )
    ids = [a.action_id for a in order.actions()]
    if len(set(ids)) != len(ids):
        raise MessageRejected("validationError", "actionIds must be unique in an order", ref)


def stitch(current: Order, update: Order) -> Order:
    """``current`` with ``update`` appended at the decision point (its last base node).

    Raises:
        MessageRejected: ``orderUpdateError`` when the update's first node is not the decision
            point (same nodeId, sequenceId and content), or when it re-sends base elements.
    """
    decision = current.nodes[current.base_end]
    first = update.nodes[0]
    ref = [("orderId", update.order_id), ("orderUpdateId", str(update.update_id))]
    if (first.node_id, first.sequence_id) != (decision.node_id, decision.sequence_id):
        raise MessageRejected(
            "orderUpdateError",
            f"an update must start at the last base node {decision.node_id!r} (sequenceId "
            f"{decision.sequence_id}); it starts at {first.node_id!r} ({first.sequence_id})",
            [*ref, ("nodeId", first.node_id)],
        )
    if dict(first.raw, released=True) != dict(decision.raw, released=True):
        raise MessageRejected(
            "orderUpdateError",
            f"the stitching node {first.node_id!r} must not change; send it as before",
            [*ref, ("nodeId", first.node_id)],
        )
    base = current.base_end
    return Order(
        current.order_id,
        update.update_id,
        current.nodes[: base + 1] + update.nodes[1:],
        current.edges[:base] + update.edges,
    )


def _opt(value: Any) -> float | None:
    return None if value is None else float(value)
