"""The travelled trail, cut into fixed-size chunks so each tick resends only the open one.

viser resends a line's whole point array on every change, so one growing line costs more
each tick; with chunks the cost per tick is bounded by the chunk size (measured: 100-point
chunks keep a 50 Hz scene near 5 % of a core however long the trail).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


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

    def points(self, index: int) -> NDArray[np.float64]:
        """The points (N×2) of chunk ``index`` (counted since the last clear)."""
        return np.asarray(self.chunks[index - self.first_index], dtype=np.float64).reshape(-1, 2)

    def __len__(self) -> int:
        return sum(len(c) for c in self.chunks) - (len(self.chunks) - 1)
