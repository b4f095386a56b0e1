"""Rolling time series for the live plots: the last ``window_s`` of robot time."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray


class RollingSeries:
    """Samples ``(t_s, y1, y2, ...)`` of the last ``window_s`` seconds, as uPlot columns.

    A sample older than the newest (the robot's clock restarted) clears the series.

    Args:
        columns: values per sample after the time.
        window_s: how much robot time to keep.
    """

    def __init__(self, columns: int, window_s: float = 60.0) -> None:
        self.columns = columns
        self.window_s = window_s
        self._rows: deque[tuple[float, ...]] = deque()

    def add(self, t_s: float, *values: float) -> None:
        """Append one sample (NaN where a value is unknown)."""
        if len(values) != self.columns:
            raise ValueError(f"expected {self.columns} values, got {len(values)}")
        if self._rows and t_s < self._rows[-1][0]:
            self._rows.clear()
        self._rows.append((t_s, *values))
        while self._rows and self._rows[0][0] < t_s - self.window_s:
            self._rows.popleft()

    def __len__(self) -> int:
        return len(self._rows)

    def data(self) -> tuple[NDArray[np.float64], ...]:
        """The columns: times, then each value series."""
        if not self._rows:
            return tuple(np.zeros(0) for _ in range(self.columns + 1))
        table = np.asarray(self._rows, dtype=np.float64)
        return tuple(np.ascontiguousarray(table[:, i]) for i in range(self.columns + 1))
