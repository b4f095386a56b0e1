"""A read-only picture of the current order for the dashboard, as plain data.

The web layer may not import ``server`` (the layer rule), so the picture is JSON-like: the
composition root hands the scene a callable returning it, and ``web.vda5050_view`` reads it.

Keys:
    ``connection``: ``ONLINE``, ``OFFLINE`` or ``DISABLED``; ``work_source``: ``jobs`` or
    ``vda5050``; ``order_id``, ``order_update_id``, ``last_node_id``; ``cancelled``;
    ``nodes``: ``node_id``, ``sequence_id``, ``x_m``, ``y_m`` (``None`` for a horizon node
    without a position), ``released``, ``traversed``; ``edges``: ``edge_id``,
    ``sequence_id``, ``start_node_id``, ``end_node_id``, ``released``, ``traversed``,
    ``active`` (being driven); ``errors``: the ``errorType: errorDescription`` lines of the
    last state.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from server.vda5050.vehicle import Vehicle


def order_snapshot(vehicle: Vehicle, connection: str) -> dict[str, Any]:
    """The current order of ``vehicle`` and the link's ``connection`` state."""
    order, done = vehicle.order, vehicle.next_index
    nodes: list[dict[str, Any]] = []
    edges: list[dict[str, Any]] = []
    if order is not None:
        for i, node in enumerate(order.nodes):
            p = node.position
            nodes.append({
                "node_id": node.node_id, "sequence_id": node.sequence_id,
                "x_m": p.x_m if p else None, "y_m": p.y_m if p else None,
                "released": node.released, "traversed": i < done,
            })  # fmt: skip
        for i, edge in enumerate(order.edges):
            edges.append({
                "edge_id": edge.edge_id, "sequence_id": edge.sequence_id,
                "start_node_id": edge.start_node_id, "end_node_id": edge.end_node_id,
                "released": edge.released, "traversed": i + 1 < done,
                "active": i + 1 == done and not vehicle.cancelled and edge.released,
            })  # fmt: skip
    return {
        "connection": connection,
        "work_source": vehicle.work_source,
        "order_id": order.order_id if order else "",
        "order_update_id": order.update_id if order else 0,
        "last_node_id": vehicle.last_node_id,
        "cancelled": vehicle.cancelled,
        "nodes": nodes,
        "edges": edges,
        "errors": [f"{e['errorType']}: {e['errorDescription']}" for e in vehicle.errors],
    }
