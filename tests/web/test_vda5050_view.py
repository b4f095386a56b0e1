"""The VDA 5050 order on the scene: the bridge's snapshot read into a picture (traversed grey,
base solid, the driven edge orange, the horizon dashed), drawn on a real viser scene, and the
link's state for the panel."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import viser

from server.vda5050.master import NodeSpec, order_message
from server.vda5050.messages import Headers
from server.vda5050.order import parse_order
from server.vda5050.snapshot import order_snapshot
from web.vda5050_view import (
    DASH_M,
    GAP_M,
    OrderLayer,
    OrderPicture,
    dashed,
    edge_segments,
    status_markdown,
)

NODES = [NodeSpec("a", 0.0, 0.0), NodeSpec("b", 2.0, 0.0), NodeSpec("c", 2.0, 1.0),
         NodeSpec("d", 0.0, 1.0)]  # fmt: skip


def snapshot(traversed: int, cancelled: bool = False, connection: str = "ONLINE") -> Any:
    """What the bridge gives: a 4-node order, 3 nodes released, ``traversed`` of them done."""
    message = order_message(Headers("m", "s"), "o-7", NODES, "courtyard", released=3)
    order = parse_order(message, "courtyard", {})
    vehicle = SimpleNamespace(
        order=order, next_index=traversed, cancelled=cancelled, work_source="vda5050",
        last_node_id=NODES[traversed - 1].node_id, errors=[],
    )  # fmt: skip
    return order_snapshot(vehicle, connection)  # type: ignore[arg-type]


def test_the_picture_greys_what_was_traversed_and_marks_the_edge_driven() -> None:
    picture = OrderPicture.of(snapshot(traversed=2))
    assert [(n.node_id, n.kind) for n in picture.nodes] == [
        ("a", "traversed"), ("b", "traversed"), ("c", "base"), ("d", "horizon"),
    ]  # fmt: skip
    assert [e[0] for e in picture.edges] == ["traversed", "active", "horizon"]
    assert picture.edges[1][1:] == (2.0, 0.0, 2.0, 1.0)  # b -> c, the one being driven
    cancelled = OrderPicture.of(snapshot(traversed=2, cancelled=True))
    assert {n.kind for n in cancelled.nodes} == {"traversed"}
    assert {e[0] for e in cancelled.edges} == {"traversed"}


def test_a_horizon_edge_is_dashed_along_its_line() -> None:
    dashes = dashed(0.0, 1.0, 1.0, 1.0, 0.03)
    assert dashes.shape == (3, 2, 3)  # 1 m at 0.25 m on, 0.15 m off
    assert np.allclose(dashes[:, 0, 0], [0.0, DASH_M + GAP_M, 2 * (DASH_M + GAP_M)])
    assert np.allclose(dashes[:, 1, 0], [DASH_M, DASH_M + (DASH_M + GAP_M), 1.0])  # cut at 1 m
    assert np.allclose(dashes[:, :, 1], 1.0) and np.allclose(dashes[:, :, 2], 0.03)
    picture = OrderPicture.of(snapshot(traversed=1))
    horizon = edge_segments(picture, "horizon")  # c -> d: 2 m, 5 dashes
    assert horizon.shape == (5, 2, 3)
    assert edge_segments(picture, "base").shape == (1, 2, 3)  # b -> c (a -> b is being driven)


def test_the_panel_names_the_link_the_source_and_the_order() -> None:
    assert status_markdown(None) == "**VDA 5050**: off (no CARGA_VDA5050_BROKER)"
    text = status_markdown(OrderPicture.of(snapshot(traversed=2, connection="OFFLINE")))
    assert text.split("  \n") == [
        "**VDA 5050**: OFFLINE · work from **vda5050**",
        "order `o-7` (update 0), last node `b`",
    ]


@pytest.fixture
def scene() -> Iterator[viser.ViserServer]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    yield server
    server.stop()


def test_the_layer_draws_the_order_and_hides_it_when_gone(scene: viser.ViserServer) -> None:
    layer = OrderLayer(scene.scene)
    layer.show(snapshot(traversed=2))
    lines, dots = layer._lines, layer._dots
    assert {k for k, h in lines.items() if h.visible} == {"traversed", "active", "horizon"}
    assert np.allclose(lines["active"].points, [[[2.0, 0.0, 0.03], [2.0, 1.0, 0.03]]])
    assert len(lines["horizon"].points) == 5  # c -> d dashed
    assert np.allclose(dots["base"].points, [[2.0, 1.0, 0.03]])  # c, the next node
    assert dots["traversed"].points.shape == (2, 3) and dots["horizon"].visible
    layer.show(snapshot(traversed=3))  # c reached: b -> c greyed, nothing driven
    assert not lines["active"].visible and len(lines["traversed"].points) == 2
    layer.show(None)
    assert not any(h.visible for h in [*lines.values(), *dots.values()])
