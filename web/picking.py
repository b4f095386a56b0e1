"""Picking a pose on the ground with two clicks, in one client's own scene.

The first click places the position, the second sets the heading toward it (like RViz's
"2D pose estimate"); a marker with an arrow shows the pose while it is picked. The markers
live in the client's scene (``client.scene``), so what one operator picks is seen by that
operator only. One implementation serves the goal, the start and the "Set pose" tool.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import numpy as np
import viser

from core.geometry import Pose
from web.draw import RGB, heading_to, ray_to_ground, yaw_wxyz

Which = Literal["goal", "start", "pose"]
MARKER_RGB: dict[Which, RGB] = {
    "goal": (250, 176, 5),
    "start": (21, 170, 191),
    "pose": (174, 62, 201),
}
#: The arrow of a marker: shaft length and head half-width (m), height above the map (m).
ARROW_LENGTH_M, ARROW_HEAD_M, Z_MARKER_M = 0.45, 0.1, 0.05


def arrow_segments(length_m: float, head_m: float, z_m: float) -> np.ndarray:
    """An arrow along +x from the origin (shaft and two head strokes) as 3×2×3 segments."""
    tip = (length_m, 0.0, z_m)
    return np.array(
        [
            [(0.0, 0.0, z_m), tip],
            [tip, (length_m - head_m, head_m, z_m)],
            [tip, (length_m - head_m, -head_m, z_m)],
        ],
        dtype=np.float32,
    )


class ClientMarkers:
    """One client's picked goal, start and set-pose markers, drawn in its scene only."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self._frames: dict[Which, viser.FrameHandle] = {}
        arrow = arrow_segments(ARROW_LENGTH_M, ARROW_HEAD_M, Z_MARKER_M)
        for which, rgb in MARKER_RGB.items():
            frame = scene.add_frame(f"/marker/{which}", show_axes=False, visible=False)
            scene.add_icosphere(
                f"/marker/{which}/dot", radius=0.09, color=rgb, position=(0, 0, Z_MARKER_M)
            )
            scene.add_line_segments(f"/marker/{which}/heading", arrow, rgb, thickness=0.04)
            self._frames[which] = frame

    def show(self, which: Which, pose: Pose | None) -> None:
        """Show ``which`` at ``pose`` (None hides it)."""
        frame = self._frames[which]
        if pose is None:
            frame.visible = False
            return
        frame.position = (pose.x, pose.y, 0.0)
        frame.wxyz = yaw_wxyz(pose.theta)
        frame.visible = True

    def remove(self) -> None:
        """Take the markers out of the client's scene."""
        for frame in self._frames.values():
            frame.remove()
        self._frames = {}


def pick_pose(
    client: viser.ClientHandle,
    markers: ClientMarkers,
    which: Which,
    what: str,
    on_position: Callable[[float, float], None],
    on_pose: Callable[[Pose], None],
    keep_rad: float = 0.0,
) -> None:
    """Let ``client`` pick a pose: its next click on the ground is the position, the one
    after the point to face. A pick under way for this client is replaced.

    Args:
        client: who picks (only its clicks are taken).
        markers: its markers; ``which`` shows the pose while it is picked.
        which: the marker to move.
        what: named in the instructions ("the goal").
        on_position: told the position (m) after the first click.
        on_pose: told the pose after the second click.
        keep_rad: the heading shown after the first click, and kept if the second click
            lands on the first.
    """
    client.scene.remove_click_callback("all")
    note = client.add_notification(
        f"Pick {what}",
        "Click its position on the map, then click the point it should face.",
        with_close_button=True,
    )
    first: list[tuple[float, float]] = []

    @client.scene.on_click()
    def on_click(event: viser.SceneClickEvent) -> None:
        xy = ray_to_ground(event.ray_origin, event.ray_direction)
        if xy is None or not all(math.isfinite(v) for v in xy):
            return
        if not first:
            first.append(xy)
            markers.show(which, Pose(xy[0], xy[1], keep_rad))
            on_position(*xy)
            return
        x, y = first[0]
        pose = Pose(x, y, heading_to(x, y, xy, keep_rad))
        client.scene.remove_click_callback(on_click)
        note.remove()
        markers.show(which, pose)
        on_pose(pose)
