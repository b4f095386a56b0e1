"""The planner interface, its result and catalogue entry, and the checks of a request.

:func:`core.planning.plan` (in :mod:`core.planning.registry`) validates every request with
the helpers here (finite numbers, on the map, in free cells, reachable) before it runs the
named planner. A start or goal given as (x, y) leaves the heading free (``theta`` NaN
inside, see :class:`Planner`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from core.errors import GoalOccupied, InvalidOption, NoPath, OutOfMap, StartOccupied
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.params import ParamSpec, param_specs, parse_params
from core.planning.params import CommonPlanParams

#: The options every planner reads (the fields of :class:`CommonPlanParams`).
COMMON_OPTIONS = frozenset(f.name for f in dataclasses.fields(CommonPlanParams))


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

    ``grid`` is already inflated and start/goal already validated by
    :func:`core.planning.plan`; ``options`` is an instance of its spec's parameter class. A
    pose whose ``theta`` is NaN has a free heading.
    """

    name: str

    def plan(self, grid: OccupancyGrid, start: Pose, goal: Pose, options: Any) -> PlanResult: ...


@dataclass(frozen=True)
class PlannerCapabilities:
    """What a planner can do, asked by callers instead of inferring it from its name.

    Args:
        returns_curves: every path is a drivable curve (``PlanResult.curved``), never a
            polyline to smooth or to turn on the spot at its corners.
        supports_dubins: ``steering="dubins"`` makes its paths Dubins curves.
        supports_reverse: ``reverse=True`` lets its paths drive backwards.
        may_fall_back_to: the planner a mission tries when this one finds no path within its
            budget (None: no fallback); the fallback gets the common options only.
    """

    returns_curves: bool = False
    supports_dubins: bool = False
    supports_reverse: bool = False
    may_fall_back_to: str | None = None

    def curved(self, params: object) -> bool:
        """Paths made with ``params`` are curves (so ``smooth`` does not apply to them)."""
        return self.returns_curves or (
            self.supports_dubins and getattr(params, "steering", "straight") == "dubins"
        )


@dataclass(frozen=True)
class PlannerSpec:
    """A catalogue entry: a planner's name, what it is, how to build it, what it takes.

    Args:
        name: the name the CLI, REST API, settings and GUI use.
        summary: one line saying what it is (with its source).
        factory: builds a fresh planner.
        params: its parameter dataclass (help text, units, bounds; see
            :mod:`core.planning.params`).
        capabilities: what it can do.
    """

    name: str
    summary: str
    factory: Callable[[], Planner]
    params: type
    capabilities: PlannerCapabilities = PlannerCapabilities()

    @property
    def param_specs(self) -> tuple[ParamSpec, ...]:
        """Its parameters with defaults, units and bounds (the common ones first)."""
        return param_specs(self.params)

    @property
    def option_names(self) -> frozenset[str]:
        """Every option it takes, the common ones included."""
        return frozenset(p.name for p in self.param_specs)

    def options(self, values: Mapping[str, object]) -> Any:
        """Its parameter dataclass from ``values``; an unknown option or a bad value raises
        :class:`~core.errors.InvalidOption` naming the option and its bound."""
        unknown = sorted(set(values) - self.option_names)
        if unknown:
            raise InvalidOption(
                f"planner {self.name!r} takes no option {unknown[0]!r}; "
                f"it takes {', '.join(sorted(self.option_names))}"
            )
        try:
            return parse_params(self.params, values, InvalidOption)
        except InvalidOption as err:
            raise InvalidOption(f"planner {self.name!r}: {err}") from None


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


def to_pose(value: Pose | Sequence[float], what: str) -> Pose:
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


def check_on_map(grid: OccupancyGrid, p: Pose, what: str) -> None:
    """Raise OutOfMap, saying what the map spans, when ``p`` is not on ``grid``."""
    if not grid.contains(p.x, p.y):
        x0, y0 = grid.origin_xy
        raise OutOfMap(
            f"{what} ({p.x:.2f}, {p.y:.2f}) m lies outside the map, which spans "
            f"x {x0:.2f}..{x0 + grid.width_m:.2f} m and y {y0:.2f}..{y0 + grid.height_m:.2f} m"
        )


def check_pose_on_map(grid: OccupancyGrid, pose: Pose | Sequence[float], what: str) -> Pose:
    """The pose, checked: finite, on ``grid`` and in none of its occupied cells as drawn
    (the planners add their inflation when they plan). Raises OutOfMap, StartOccupied or
    GoalOccupied saying what to change (where the map is, where the nearest free cell is)."""
    checked = to_pose(pose, what)
    check_free(grid, grid, checked, what, 0.0)
    return checked


def check_free(
    raw: OccupancyGrid, grid: OccupancyGrid, p: Pose, what: str, inflate_m: float
) -> None:
    """Raise OutOfMap / StartOccupied / GoalOccupied with what to change (``what`` is
    ``start``, ``goal`` or ``pose``; a pose given to the localizer is where the next plan
    starts, so it is refused as a start)."""
    check_on_map(grid, p, what)
    xy = f"({p.x:.2f}, {p.y:.2f}) m"
    if grid.is_free(p.x, p.y):  # one cell read: no mask of the whole map on the way in
        return
    ix, iy = grid.world_to_cell(p.x, p.y)
    blocked = grid.occupied()
    error = GoalOccupied if what == "goal" else StartOccupied
    free = ~blocked
    if not free.any():
        raise error(f"{what} {xy}: no cell of the map is free (inflate_m={inflate_m:g} m)")
    from scipy import ndimage  # here, not at the top: importing it costs a fresh CLI ~0.2 s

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
    from scipy import ndimage  # as in check_free: A* (the default) never gets here

    labels, _ = ndimage.label(~grid.occupied())
    sx, sy = grid.world_to_cell(start.x, start.y)
    gx, gy = grid.world_to_cell(goal.x, goal.y)
    if labels[sy, sx] != labels[gy, gx]:
        raise NoPath(
            f"the goal ({goal.x:.2f}, {goal.y:.2f}) m is walled off from the start "
            f"({start.x:.2f}, {start.y:.2f}) m on this grid; lower inflate_m or check the map"
        )
