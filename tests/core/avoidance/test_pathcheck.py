import math

import numpy as np

from core.avoidance.pathcheck import PathTracker
from core.maps import OccupancyGrid

GRID = OccupancyGrid.from_array(np.zeros((100, 100), dtype=bool), 0.1)


def straight(x0: float, x1: float) -> np.ndarray:
    xs = np.arange(x0, x1 + 1e-9, 0.05)
    return np.stack([xs, np.full_like(xs, 5.0)], axis=1)


def test_progress_follows_the_robot_and_never_jumps_far_ahead() -> None:
    tracker = PathTracker(straight(1.0, 8.0))
    tracker.update(2.0, 5.1)
    assert math.isclose(tracker.progress_m, 1.0, abs_tol=0.03)
    tracker.update(7.0, 5.0)  # far beyond the search window: progress moves only so far
    assert tracker.progress_m < 3.0


def test_blocked_distance_is_measured_along_the_path() -> None:
    tracker = PathTracker(straight(1.0, 8.0))
    marked = np.zeros(GRID.shape, dtype=bool)
    marked[50, 40] = True  # a cell centred at (4.05, 5.05)
    gap = tracker.blocked_at(marked, GRID, 0.3, 5.0)
    assert math.isclose(gap, 4.05 - 0.3 - 1.0, abs_tol=0.06)
    assert tracker.blocked_at(marked, GRID, 0.3, 2.0) == math.inf  # beyond the horizon
