"""The current VDA 5050 order on the scene, and the link's state for the panel.

Nodes are dots; the base (released) solid blue, the horizon dashed and faded, what the robot
has traversed grey, and the edge it drives now orange. The composition root feeds
:meth:`OrderLayer.show` with the bridge's snapshot (``Vda5050Bridge.snapshot()``, plain data:
``web`` imports no ``server`` module), read here into :class:`OrderPicture`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import viser
from numpy.typing import NDArray

from web.draw import RGB

#: Height of the order's lines and dots above the map (under the robot, over the trail).
Z_ORDER_M = 0.03
#: Dash and gap lengths of a horizon edge (m).
DASH_M, GAP_M = 0.25, 0.15
EdgeKind = Literal["traversed", "base", "active", "horizon"]
RGB_OF: dict[EdgeKind, RGB] = {
    "traversed": (134, 142, 150),
    "base": (34, 139, 230),
    "active": (253, 126, 20),
    "horizon": (165, 216, 255),
}
_KINDS: tuple[EdgeKind, ...] = ("traversed", "base", "active", "horizon")


@dataclass(frozen=True)
class NodeMark:
    """A node of the order that has a position (m, map frame)."""

    node_id: str
    x_m: float
    y_m: float
    kind: EdgeKind


@dataclass(frozen=True)
class OrderPicture:
    """What the scene shows of the order: nodes and edges by kind, and the link's state."""

    connection: str
    work_source: str
    order_id: str
    order_update_id: int
    last_node_id: str
    nodes: tuple[NodeMark, ...]
    edges: tuple[tuple[EdgeKind, float, float, float, float], ...]  # kind, x0, y0, x1, y1
    errors: tuple[str, ...]

    @classmethod
    def of(cls, snapshot: Mapping[str, Any]) -> OrderPicture:
        """From the bridge's snapshot (see ``server/vda5050/snapshot.py`` for its keys)."""
        where: dict[str, NodeMark] = {}
        marks: list[NodeMark] = []
        cancelled = bool(snapshot.get("cancelled", False))
        for n in snapshot.get("nodes", ()):
            if n.get("x_m") is None or n.get("y_m") is None:
                continue  # a horizon node the master has not placed yet
            kind = _kind(bool(n["traversed"]), bool(n["released"]), False, cancelled)
            mark = NodeMark(str(n["node_id"]), float(n["x_m"]), float(n["y_m"]), kind)
            marks.append(mark)
            where.setdefault(mark.node_id, mark)
        edges = []
        for e in snapshot.get("edges", ()):
            a, b = where.get(str(e["start_node_id"])), where.get(str(e["end_node_id"]))
            if a is None or b is None:
                continue
            kind = _kind(bool(e["traversed"]), bool(e["released"]), bool(e["active"]), cancelled)
            edges.append((kind, a.x_m, a.y_m, b.x_m, b.y_m))
        return cls(
            connection=str(snapshot.get("connection", "DISABLED")),
            work_source=str(snapshot.get("work_source", "")),
            order_id=str(snapshot.get("order_id", "")),
            order_update_id=int(snapshot.get("order_update_id", 0)),
            last_node_id=str(snapshot.get("last_node_id", "")),
            nodes=tuple(marks),
            edges=tuple(edges),
            errors=tuple(str(x) for x in snapshot.get("errors", ())),
        )


def _kind(traversed: bool, released: bool, active: bool, cancelled: bool) -> EdgeKind:
    if traversed or cancelled:
        return "traversed"  # a cancelled order's rest will not be driven: greyed too
    if active:
        return "active"
    return "base" if released else "horizon"


def dashed(x0: float, y0: float, x1: float, y1: float, z_m: float) -> NDArray[np.float32]:
    """The dashes of a line from (x0, y0) to (x1, y1) as K×2×3 segments (``DASH_M`` on,
    ``GAP_M`` off, the last dash cut at the end)."""
    length = math.hypot(x1 - x0, y1 - y0)
    starts = np.arange(0.0, length, DASH_M + GAP_M) if length > 0 else np.zeros(1)
    ends = np.minimum(starts + DASH_M, length)
    ux, uy = ((x1 - x0) / length, (y1 - y0) / length) if length > 0 else (0.0, 0.0)
    out = np.empty((len(starts), 2, 3), dtype=np.float32)
    for k, t in enumerate((starts, ends)):
        out[:, k, 0] = x0 + ux * t
        out[:, k, 1] = y0 + uy * t
        out[:, k, 2] = z_m
    return out


def edge_segments(picture: OrderPicture, kind: EdgeKind) -> NDArray[np.float32]:
    """The K×2×3 segments of ``picture``'s edges of ``kind`` (horizon edges dashed)."""
    parts: list[NDArray[np.float32]] = []
    for k, x0, y0, x1, y1 in picture.edges:
        if k != kind:
            continue
        if kind == "horizon":
            parts.append(dashed(x0, y0, x1, y1, Z_ORDER_M))
        else:
            parts.append(np.array([[[x0, y0, Z_ORDER_M], [x1, y1, Z_ORDER_M]]], np.float32))
    return np.concatenate(parts) if parts else np.zeros((0, 2, 3), np.float32)


def status_markdown(picture: OrderPicture | None) -> str:
    """The panel's lines on the link and the order (``None``: no VDA 5050 link)."""
    if picture is None or picture.connection == "DISABLED":
        return "**VDA 5050**: off (no CARGA_VDA5050_BROKER)"
    lines = [f"**VDA 5050**: {picture.connection} · work from **{picture.work_source}**"]
    if picture.order_id:
        lines.append(
            f"order `{picture.order_id}` (update {picture.order_update_id}), last node "
            f"`{picture.last_node_id or '-'}`"
        )
    else:
        lines.append("no order")
    lines += [f"⚠ {e}" for e in picture.errors[:3]]
    return "  \n".join(lines)


class OrderLayer:
    """The scene nodes that show the current order (one set for every client).

    Args:
        scene: the viser scene (``server.scene``).
    """

    def __init__(self, scene: viser.SceneApi) -> None:
        self._scene = scene
        empty = np.zeros((1, 2, 3), np.float32)
        self._lines = {
            kind: scene.add_line_segments(
                f"/vda5050/edges/{kind}",
                empty,
                RGB_OF[kind],
                thickness=0.05 if kind == "active" else 0.035,
                visible=False,
            )  # fmt: skip
            for kind in _KINDS
        }
        self._dots = {
            kind: scene.add_point_cloud(
                f"/vda5050/nodes/{kind}",
                np.zeros((1, 3), np.float32),
                RGB_OF[kind],
                point_size=0.18,
                point_shape="circle",
                precision="float32",
                visible=False,
            )  # fmt: skip
            for kind in _KINDS
        }
        self.picture: OrderPicture | None = None

    def show(self, snapshot: Mapping[str, Any] | None) -> OrderPicture | None:
        """Draw the order of ``snapshot`` (``None`` hides it); redraws only what changed.

        Returns:
            the picture drawn, for :func:`status_markdown`.
        """
        picture = OrderPicture.of(snapshot) if snapshot is not None else None
        if picture == self.picture:
            return picture
        old, self.picture = self.picture, picture
        for kind in _KINDS:
            segs = edge_segments(picture, kind) if picture else np.zeros((0, 2, 3), np.float32)
            if old is None or edge_segments(old, kind).tobytes() != segs.tobytes():
                self._set_lines(kind, segs)
            dots = _node_points(picture.nodes if picture else (), kind)
            self._set_dots(kind, dots)
        return picture

    def _set_lines(self, kind: EdgeKind, segs: NDArray[np.float32]) -> None:
        handle = self._lines[kind]
        if len(segs):
            handle.points = segs
            rgb = np.array(RGB_OF[kind], dtype=np.uint8)
            handle.colors = np.ascontiguousarray(np.broadcast_to(rgb, segs.shape))
        handle.visible = bool(len(segs))

    def _set_dots(self, kind: EdgeKind, points: NDArray[np.float32]) -> None:
        handle = self._dots[kind]
        if len(points):
            handle.points = points
            rgb = np.array(RGB_OF[kind], dtype=np.uint8)
            handle.colors = np.ascontiguousarray(np.broadcast_to(rgb, points.shape))
        handle.visible = bool(len(points))


def _node_points(nodes: Sequence[NodeMark], kind: EdgeKind) -> NDArray[np.float32]:
    pts = [(n.x_m, n.y_m, Z_ORDER_M) for n in nodes if n.kind == kind]
    return np.array(pts, np.float32).reshape(-1, 3)
