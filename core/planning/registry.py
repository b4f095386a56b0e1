"""The planners by name, and :func:`plan`, the one entry point every caller plans through.

``plan(grid, start, goal, planner, **options)`` validates the request once for every planner
(its options against the planner's parameter class and bounds, the map's size, finite
numbers, on the map, in free cells, reachable), inflates the grid if asked, runs the named
planner and optionally shortcuts its path.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from core.errors import InvalidOption
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.maps.limits import MAX_GRID_CELLS
from core.planning import astar, hybrid_astar, rrt
from core.planning.base import (
    PlannerSpec,
    PlanResult,
    check_free,
    check_reachable,
    path_length_m,
    to_pose,
)

#: Planner name (the CLI, REST, settings and GUI value) → its catalogue entry.
PLANNERS: dict[str, PlannerSpec] = {
    spec.name: spec for spec in (astar.SPEC, rrt.RRT_SPEC, rrt.RRTSTAR_SPEC, hybrid_astar.SPEC)
}


def planner_spec(name: str) -> PlannerSpec:
    """The catalogue entry of planner ``name``; an unknown name raises ``InvalidOption``."""
    spec = PLANNERS.get(name)
    if spec is None:
        raise InvalidOption(f"unknown planner {name!r}; choose one of {', '.join(PLANNERS)}")
    return spec


def check_grid_size(grid: OccupancyGrid) -> None:
    """Refuse a grid larger than the map loaders' :data:`~core.maps.limits.MAX_GRID_CELLS`
    (one built in memory skips the loaders), saying how to shrink it: the planners' search
    arrays take a few bytes to a few float64 per cell."""
    cells = grid.shape[0] * grid.shape[1]
    if cells > MAX_GRID_CELLS:
        raise InvalidOption(
            f"the map has {cells} cells ({grid.shape[1]} × {grid.shape[0]}); planning is "
            f"limited to MAX_GRID_CELLS = {MAX_GRID_CELLS}; use a coarser resolution or crop it"
        )


def plan(
    grid: OccupancyGrid,
    start: Pose | Sequence[float],
    goal: Pose | Sequence[float],
    planner: str = "astar",
    **options: Any,
) -> PlanResult:
    """Plan a collision-free path from ``start`` to ``goal`` (world metres / radians).

    Args:
        grid: the map as given; it is inflated by ``inflate_m`` (default 0) before planning.
        start: (x, y) or (x, y, theta); without theta the heading is free.
        goal: (x, y) or (x, y, theta).
        planner: a key of :data:`PLANNERS`.
        **options: fields of the planner's parameter class (others are rejected, and so are
            values out of their bounds).

    Raises:
        OutOfMap, StartOccupied, GoalOccupied, NoPath, PlanningTimeout, InvalidOption.
    """
    t0 = time.perf_counter()
    spec = planner_spec(planner)
    opts = spec.options(options)
    check_grid_size(grid)
    s, g = to_pose(start, "start"), to_pose(goal, "goal")
    work = grid.inflate(opts.inflate_m) if opts.inflate_m > 0 else grid
    check_free(grid, work, s, "start", opts.inflate_m)
    check_free(grid, work, g, "goal", opts.inflate_m)
    if opts.smooth and spec.capabilities.curved(opts):
        raise InvalidOption(
            "smooth shortcuts polyline paths (astar, rrt/rrtstar with straight steering); "
            f"{planner} with these options already returns a drivable curve"
        )
    if planner != astar.SPEC.name:  # A* finds out itself, at no extra cost
        check_reachable(work, s, g)
    result = spec.factory().plan(work, s, g, opts)
    if opts.smooth:
        from core.planning.smoothing import shortcut

        poses = shortcut(work, result.poses)
        stats = {**result.stats, "points_before_smoothing": len(result.poses)}
        result = replace(result, poses=poses, length_m=path_length_m(poses), stats=stats)
    return replace(result, time_s=time.perf_counter() - t0)
