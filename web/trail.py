"""The travelled trail, cut into fixed-size chunks so each tick resends only the open one,
and drawn in each client's own scene, so one client's "Clear trail" never changes another's.

viser resends a line's whole point array on every change, so one growing line costs more
each tick; with chunks the cost per tick is bounded by the chunk size (measured: 100-point
chunks keep a 50 Hz scene near 5 % of a core however long the trail).
"""

from __future__ import annotations

import math
import threading

import numpy as np
import viser
from numpy.typing import NDArray

from web.draw import segments

#: Height (m) the trail is drawn at, and its colour and width.
Z_TRAIL_M = 0.02
TRAIL_RGB = (47, 158, 68)
TRAIL_THICKNESS = 0.025


class ChunkedTrail:
    """Points of a path in chunks of at most ``chunk`` points; the oldest chunks drop off.

    Consecutive chunks share their border point so the drawn line has no gaps.

    Args:
        chunk: points per chunk.
        max_chunks: chunks kept; older ones are forgotten (their drawing removed).
        min_step_m: a new point is kept only this far from the last one.
    """

    def __init__(self, chunk: int = 100, max_chunks: int = 60, min_step_m: float = 0.02) -> None:
        if chunk < 2 or max_chunks < 1:
            raise ValueError("a trail chunk needs ≥ 2 points and at least 1 chunk kept")
        self.chunk = chunk
        self.max_chunks = max_chunks
        self.min_step_m = min_step_m
        self.chunks: list[list[tuple[float, float]]] = [[]]
        self.first_index = 0  # index of chunks[0] since the trail was cleared

    def clear(self) -> None:
        """Forget every point."""
        self.chunks = [[]]
        self.first_index = 0

    @property
    def open_index(self) -> int:
        """The index (counted since the last clear) of the chunk new points go to."""
        return self.first_index + len(self.chunks) - 1

    def append(self, x_m: float, y_m: float) -> bool:
        """Add a point; False if it was too close to the last one to keep."""
        open_chunk = self.chunks[-1]
        if open_chunk:
            lx, ly = open_chunk[-1]
            if math.hypot(x_m - lx, y_m - ly) < self.min_step_m:
                return False
        if len(open_chunk) >= self.chunk:
            self.chunks.append([open_chunk[-1]])
            if len(self.chunks) > self.max_chunks:
                del self.chunks[0]
                self.first_index += 1
        self.chunks[-1].append((x_m, y_m))
        return True

    def copy(self) -> ChunkedTrail:
        """Another trail with the same points (appending to one leaves the other as it was)."""
        twin = ChunkedTrail(self.chunk, self.max_chunks, self.min_step_m)
        twin.chunks = [list(c) for c in self.chunks]
        twin.first_index = self.first_index
        return twin

    def points(self, index: int) -> NDArray[np.float64]:
        """The points (N×2) of chunk ``index`` (counted since the last clear)."""
        return np.asarray(self.chunks[index - self.first_index], dtype=np.float64).reshape(-1, 2)

    def __len__(self) -> int:
        return sum(len(c) for c in self.chunks) - (len(self.chunks) - 1)


class TrailView:
    """One client's trail, drawn in its own scene (``client.scene``).

    It starts as a copy of ``since`` (what was travelled before the client came; drawn by
    :meth:`draw`) and grows with each pose; :meth:`clear` forgets this client's points only.
    Methods may be called from any thread (ticks and viser callbacks alike).

    Args:
        scene: the client's scene.
        since: the trail so far, copied.
    """

    def __init__(self, scene: viser.SceneApi, since: ChunkedTrail) -> None:
        self._scene = scene
        self._lock = threading.Lock()
        self.trail = since.copy()
        self._handles: dict[int, viser.LineSegmentsHandle] = {}

    def draw(self) -> None:
        """Draw every chunk (once, after it was made: a new client's trail so far)."""
        with self._lock:
            for index in range(self.trail.first_index, self.trail.open_index + 1):
                self._draw(index)

    def append(self, x_m: float, y_m: float) -> None:
        """Add the robot's position (m) and redraw the open chunk if it was kept."""
        with self._lock:
            if self.trail.append(x_m, y_m):
                self._draw(self.trail.open_index)
                for old in [i for i in self._handles if i < self.trail.first_index]:
                    self._handles.pop(old).remove()

    def clear(self) -> None:
        """Forget every point and take the drawing down."""
        with self._lock:
            self._remove_drawing()
            self.trail.clear()

    def remove(self) -> None:
        """Take the drawing down for good (the client left or the scene stops)."""
        with self._lock:
            self._remove_drawing()

    def _remove_drawing(self) -> None:
        for handle in self._handles.values():
            handle.remove()
        self._handles = {}

    def _draw(self, index: int) -> None:
        pts = self.trail.points(index)
        if len(pts) < 2:
            return
        segs = segments(pts, Z_TRAIL_M)
        handle = self._handles.get(index)
        if handle is None:
            self._handles[index] = self._scene.add_line_segments(
                f"/trail/{index}", segs, TRAIL_RGB, thickness=TRAIL_THICKNESS
            )
        else:
            handle.points = segs
