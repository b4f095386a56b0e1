"""The planner interface, its options and result, the registry, and :func:`plan`.

``plan(grid, start, goal, planner="astar", **options)`` validates the request once for every
planner (finite numbers, on the map, in free cells, reachable), inflates the grid if asked,
runs the named planner and optionally shortcuts its path. A start or goal given as (x, y)
leaves the heading free (``theta`` NaN inside, see :class:`Planner`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from core.errors import GoalOccupied, InvalidOption, NoPath, OutOfMap, StartOccupied
from core.geometry import Pose
from core.maps.grid import OccupancyGrid

Steering = Literal["straight", "dubins"]


@dataclass(frozen=True)
class PlanOptions:
    """Every planning option; each planner reads the common ones and its own.

    Args:
        seed: RNG seed of the sampling planners (None = fresh entropy).
        time_limit_s: wall-clock budget; None = the planner's default (A*: unlimited).
        inflate_m: grow obstacles by this radius before planning (robot radius + margin).
        smooth: shortcut the path afterwards, keeping to free cells (polyline paths only).
        connect: A*'s connection distance 1, 2 or 3 = 8, 16 or 32 directions.
        steering: RRT/RRT* edges, "straight" segments or "dubins" curves.
        turning_radius_m: minimum turning radius (Dubins RRT, Hybrid A*).
        max_connection_m: RRT/RRT* longest edge; None = scaled with the map.
        iterations: RRT/RRT* samples, Hybrid A* expansions; None = scaled with the map.
        goal_bias: RRT/RRT* probability of sampling the goal.
        reverse: Hybrid A* may drive backwards.
        reverse_penalty: Hybrid A* cost factor on reverse driving (≥ 1).
        switch_penalty_m: Hybrid A* cost added at each change of direction.
        steer_penalty: Hybrid A* extra cost factor on turning arcs (≥ 0).
        heading_bins: Hybrid A* heading cells per turn.
        heuristic_weight: Hybrid A* weight on the heuristic (1 = plain A* order; more = faster,
            longer paths).
    """

    seed: int | None = None
    time_limit_s: float | None = None
    inflate_m: float = 0.0
    smooth: bool = False
    connect: int = 1
    steering: Steering = "straight"
    turning_radius_m: float = 0.5
    max_connection_m: float | None = None
    iterations: int | None = None
    goal_bias: float = 0.05
    reverse: bool = False
    reverse_penalty: float = 2.0
    switch_penalty_m: float = 1.0
    steer_penalty: float = 0.05
    heading_bins: int = 72
    heuristic_weight: float = 1.5

    def __post_init__(self) -> None:
        def bad(name: str, want: str) -> InvalidOption:
            return InvalidOption(f"{name} must be {want}; got {getattr(self, name)!r}")

        if self.time_limit_s is not None and not (self.time_limit_s > 0):
            raise bad("time_limit_s", "a positive number of seconds or None")
        if not (math.isfinite(self.inflate_m) and self.inflate_m >= 0):
            raise bad("inflate_m", "a finite number of metres ≥ 0")
        if self.connect not in (1, 2, 3):
            raise bad("connect", "1, 2 or 3 (8, 16 or 32 directions)")
        if self.steering not in ("straight", "dubins"):
            raise bad("steering", "'straight' or 'dubins'")
        if not (math.isfinite(self.turning_radius_m) and self.turning_radius_m > 0):
            raise bad("turning_radius_m", "a positive number of metres")
        if self.max_connection_m is not None and not (
            math.isfinite(self.max_connection_m) and self.max_connection_m > 0
        ):
            raise bad("max_connection_m", "a positive number of metres or None")
        if self.iterations is not None and not (int(self.iterations) >= 1):
            raise bad("iterations", "a positive integer or None")
        if not (0.0 <= self.goal_bias < 1.0):
            raise bad("goal_bias", "a probability in [0, 1)")
        if not (math.isfinite(self.reverse_penalty) and self.reverse_penalty >= 1.0):
            raise bad("reverse_penalty", "a factor ≥ 1")
        if not (math.isfinite(self.switch_penalty_m) and self.switch_penalty_m >= 0.0):
            raise bad("switch_penalty_m", "a cost in metres ≥ 0")
        if not (math.isfinite(self.steer_penalty) and self.steer_penalty >= 0.0):
            raise bad("steer_penalty", "a factor ≥ 0")
        if not (math.isfinite(self.heuristic_weight) and self.heuristic_weight >= 1.0):
            raise bad("heuristic_weight", "a factor ≥ 1")
        if not (8 <= self.heading_bins <= 720):
            raise bad("heading_bins", "an integer in [8, 720]")


COMMON_OPTIONS = frozenset({"seed", "time_limit_s", "inflate_m", "smooth"})


@dataclass(frozen=True)
class PlanResult:
    """A planned path.

    Args:
        poses: (N, 3) array of ``[x_m, y_m, theta_rad]``; theta is the robot's heading (the
            path tangent, or the tangent + π where the robot reverses).
        length_m: length of the polyline through ``poses``.
        planner: name of the planner that made it.
        stats: planner-specific counters (expansions, iterations, nodes, …).
        time_s: wall-clock planning time.
        curved: the poses sample a drivable curve (headings are the curve's tangent), not a
            polyline whose corners a follower must round.
    """

    poses: NDArray[np.float64]
    length_m: float
    planner: str
    stats: dict[str, Any] = field(default_factory=dict)
    time_s: float = 0.0
    curved: bool = False


class Planner(Protocol):
    """A path planner: ``plan`` returns a collision-free path on ``grid`` or raises.

    ``grid`` is already inflated and start/goal already validated by :func:`plan`. A pose
    whose ``theta`` is NaN has a free heading.
    """

    name: str
    #: the planner-specific fields of :class:`PlanOptions` it reads
    options_used: frozenset[str]

    def plan(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, options: PlanOptions
    ) -> PlanResult: ...


def _astar() -> Planner:
    from core.planning.astar import AStarPlanner

    return AStarPlanner()


def _rrt() -> Planner:
    from core.planning.rrt import RRTPlanner

    return RRTPlanner(star=False)


def _rrtstar() -> Planner:
    from core.planning.rrt import RRTPlanner

    return RRTPlanner(star=True)


def _hybrid_astar() -> Planner:
    from core.planning.hybrid_astar import HybridAStarPlanner

    return HybridAStarPlanner()


#: Planner name (the CLI, REST and GUI value) → factory.
PLANNERS: dict[str, Callable[[], Planner]] = {
    "astar": _astar,
    "rrt": _rrt,
    "rrtstar": _rrtstar,
    "hybrid_astar": _hybrid_astar,
}


def path_length_m(poses: NDArray[np.float64]) -> float:
    """Length of the polyline through the (N, 2+) points."""
    p = np.asarray(poses, dtype=np.float64)
    return float(np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])).sum()) if len(p) > 1 else 0.0


def poses_from_points(points: NDArray[np.float64], final_theta: float) -> NDArray[np.float64]:
    """(N, 2) points → (N, 3) poses heading along each next segment (the last keeps the one
    before; a single point takes ``final_theta``, or 0 if that is NaN)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.empty((len(pts), 3))
    out[:, :2] = pts
    if len(pts) == 1:
        out[0, 2] = final_theta if math.isfinite(final_theta) else 0.0
        return out
    d = np.diff(pts, axis=0)
    out[:-1, 2] = np.arctan2(d[:, 1], d[:, 0])
    out[-1, 2] = out[-2, 2]
    return out


def _to_pose(value: Pose | Sequence[float], what: str) -> Pose:
    """(x, y) → Pose with a free (NaN) heading; (x, y, θ) or a Pose as given."""
    vals: tuple[float, ...]
    if isinstance(value, Pose):
        vals = (value.x, value.y, value.theta)
    else:
        vals = tuple(float(v) for v in value)
        if len(vals) not in (2, 3):
            raise OutOfMap(f"{what} must be (x, y) or (x, y, theta); got {len(vals)} numbers")
    if not all(math.isfinite(v) for v in vals):
        raise OutOfMap(f"{what} {vals} has a non-finite number; give finite metres and radians")
    return Pose(vals[0], vals[1], vals[2] if len(vals) == 3 else math.nan)


def _check_free(
    raw: OccupancyGrid, grid: OccupancyGrid, p: Pose, what: str, inflate_m: float
) -> None:
    """Raise OutOfMap / StartOccupied / GoalOccupied with what to change."""
    xy = f"({p.x:.2f}, {p.y:.2f}) m"
    ix, iy = grid.world_to_cell(p.x, p.y)
    if not grid.in_bounds(ix, iy):
        x0, y0 = grid.origin_xy
        raise OutOfMap(
            f"{what} {xy} lies outside the map, which spans x {x0:.2f}..{x0 + grid.width_m:.2f} m "
            f"and y {y0:.2f}..{y0 + grid.height_m:.2f} m"
        )
    blocked = grid.occupied()
    if not blocked[iy, ix]:
        return
    error = StartOccupied if what == "start" else GoalOccupied
    free = ~blocked
    if not free.any():
        raise error(f"{what} {xy}: no cell of the map is free (inflate_m={inflate_m:g} m)")
    _, (ry, rx) = ndimage.distance_transform_edt(blocked, return_indices=True)
    fx, fy = grid.cell_to_world(int(rx[iy, ix]), int(ry[iy, ix]))
    away = math.hypot(fx - p.x, fy - p.y)
    if raw.occupied()[iy, ix] or inflate_m == 0:
        raise error(
            f"{what} {xy} lies in an occupied cell; the nearest free cell centre is "
            f"({fx:.2f}, {fy:.2f}), {away:.2f} m away"
            + (f" (with inflate_m={inflate_m:g})" if inflate_m else "")
        )
    clearance = float(raw.distance_to_obstacle_m()[iy, ix])
    raise error(
        f"{what} {xy} lies {clearance:.2f} m from an obstacle, inside inflate_m={inflate_m:g} m; "
        f"move it at least {away:.2f} m away (to ({fx:.2f}, {fy:.2f})) or lower inflate_m "
        f"below {clearance:.2f}"
    )


def check_reachable(grid: OccupancyGrid, start: Pose, goal: Pose) -> None:
    """Raise NoPath when start and goal lie in different 4-connected free regions.

    Every planner's moves pass through a 4-connected chain of free cells (a curve that meets
    a corner meets all four cells there), so this is exact for reachability.
    """
    labels, _ = ndimage.label(~grid.occupied())
    sx, sy = grid.world_to_cell(start.x, start.y)
    gx, gy = grid.world_to_cell(goal.x, goal.y)
    if labels[sy, sx] != labels[gy, gx]:
        raise NoPath(
            f"the goal ({goal.x:.2f}, {goal.y:.2f}) m is walled off from the start "
            f"({start.x:.2f}, {start.y:.2f}) m on this grid; lower inflate_m or check the map"
        )


def make_options(planner: str, options: dict[str, Any]) -> tuple[Planner, PlanOptions]:
    """The named planner and validated options, rejecting options it does not read."""
    if planner not in PLANNERS:
        raise InvalidOption(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    chosen = PLANNERS[planner]()
    known = {f.name for f in fields(PlanOptions)}
    allowed = COMMON_OPTIONS | chosen.options_used
    for key in options:
        if key not in known or key not in allowed:
            raise InvalidOption(
                f"planner {planner!r} takes no option {key!r}; "
                f"it takes {', '.join(sorted(allowed))}"
            )
    try:
        opts = PlanOptions(**options)
    except TypeError as err:  # a value of the wrong type deep in validation
        raise InvalidOption(f"bad planning option: {err}") from None
    return chosen, opts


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
        **options: fields of :class:`PlanOptions` the planner reads (others are rejected).

    Raises:
        OutOfMap, StartOccupied, GoalOccupied, NoPath, PlanningTimeout, InvalidOption.
    """
    t0 = time.perf_counter()
    chosen, opts = make_options(planner, options)
    s, g = _to_pose(start, "start"), _to_pose(goal, "goal")
    work = grid.inflate(opts.inflate_m) if opts.inflate_m > 0 else grid
    _check_free(grid, work, s, "start", opts.inflate_m)
    _check_free(grid, work, g, "goal", opts.inflate_m)
    if opts.smooth and (planner == "hybrid_astar" or opts.steering == "dubins"):
        raise InvalidOption(
            "smooth shortcuts polyline paths (astar, rrt/rrtstar with straight steering); "
            f"{planner} with these options already returns a drivable curve"
        )
    if planner != "astar":  # A* finds out itself, at no extra cost
        check_reachable(work, s, g)
    result = chosen.plan(work, s, g, opts)
    if opts.smooth:
        from core.planning.smoothing import shortcut

        poses = shortcut(work, result.poses)
        stats = {**result.stats, "points_before_smoothing": len(result.poses)}
        result = replace(result, poses=poses, length_m=path_length_m(poses), stats=stats)
    return replace(result, time_s=time.perf_counter() - t0)
