"""Planning for the navigator: which options a request gets and how it is planned.

:func:`compute_plan` is what the navigator (inline) and the server's worker thread (deferred
replans) call; it tries the preferred clearance and the plain inflation, carves a way out for
a robot standing inside the inflation, and falls back from Hybrid A* to A*.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from core.errors import NoPath, PlanningError, PlanningTimeout
from core.geometry import Pose
from core.maps.grid import FREE, OccupancyGrid
from core.nav.config import NavigatorConfig, ReplanRequest
from core.planning import PlanResult, plan
from core.planning.base import COMMON_OPTIONS, PlannerCapabilities
from core.planning.registry import PLANNERS

#: A path with the preferred extra clearance is taken only if at most this much longer.
DETOUR_FACTOR = 1.2
#: Expansions per attempt in a mission of a planner that may fall back (Hybrid A*: a
#: deterministic budget, about 0.5 s here): its search can wander for seconds where the extra
#: clearance does not fit; the fallback (A*) takes over.
FALLBACK_BUDGET_EXPANSIONS = 5000


def capabilities(planner: str) -> PlannerCapabilities:
    """What the catalogue says ``planner`` can do (nothing special for an unknown name, which
    :func:`core.planning.plan` then refuses with the known ones)."""
    spec = PLANNERS.get(planner)
    return spec.capabilities if spec is not None else PlannerCapabilities()


def planner_options(config: NavigatorConfig) -> dict[str, Any]:
    """The planner options of a mission: inflation, smoothing of polylines, search budget."""
    c, caps = config, capabilities(config.planner)
    options = {"inflate_m": c.inflate_m, **dict(c.planner_options)}
    polyline = not caps.returns_curves and options.get("steering", "straight") == "straight"
    if c.smooth and "smooth" not in options and polyline:
        options["smooth"] = True
    if caps.may_fall_back_to is not None and "iterations" not in options:
        options["iterations"] = FALLBACK_BUDGET_EXPANSIONS  # then the fallback
    return options


def carve(raw: OccupancyGrid, inflated: OccupancyGrid, at: Pose) -> OccupancyGrid:
    """``inflated`` with a way out for a robot standing inside the inflation at ``at``: the
    inflated (not really occupied) cells within the robot's intrusion into the inflation, plus
    two cells, are freed. Only the robot's immediate surroundings lose their margin, never the
    rest of the path (easing the inflation everywhere would let the plan squeeze through gaps
    narrower than the robot)."""
    ix, iy = inflated.world_to_cell(at.x, at.y)
    if not inflated.in_bounds(ix, iy) or inflated.cells[iy, ix] == FREE:
        return inflated
    if not raw.in_bounds(ix, iy) or raw.cells[iy, ix] != FREE:
        return inflated  # inside a real obstacle: nothing to carve
    res = raw.resolution_m
    # for each blocked cell, the nearest free one: how far the robot stands inside the zone
    _, (ry, rx) = ndimage.distance_transform_edt(inflated.occupied(), return_indices=True)
    radius = math.hypot(int(rx[iy, ix]) - ix, int(ry[iy, ix]) - iy) * res + 2 * res
    n = math.ceil(radius / res)
    y0, y1 = max(iy - n, 0), min(iy + n + 1, raw.shape[0])
    x0, x1 = max(ix - n, 0), min(ix + n + 1, raw.shape[1])
    ys, xs = np.mgrid[y0:y1, x0:x1]
    near = (np.hypot(xs - ix, ys - iy) * res <= radius) & (raw.cells[y0:y1, x0:x1] == FREE)
    cells = inflated.cells.copy()
    cells[y0:y1, x0:x1][near] = FREE
    return inflated.with_cells(cells)


def compute_plan(request: ReplanRequest) -> PlanResult:
    """Plan a request with the plain inflation and with the preferred extra clearance, and
    take the roomier path unless it is much longer (``DETOUR_FACTOR``); last, on the fallback
    grids (the echoes not grown for hysteresis; then shrunk, since a sonar echo looks wider
    than its object until seen up close: the robot goes to look, the monitor keeps it safe;
    while a repeated hold is marked, the same two again without it, last);
    such a plan says so in ``stats["fallback"]`` (its index). A start or goal inside the
    inflation (but not in an obstacle) gets a way out carved (see :func:`carve`)."""
    inflate = float(request.options.get("inflate_m", 0.0))
    options = {**dict(request.options), "inflate_m": 0.0}
    fields: dict[int, NDArray[np.float64]] = {}  # per grid: its distance field, made once

    def attempt(grid: OccupancyGrid, margin: float) -> PlanResult | PlanningError:
        if margin > 0:
            if id(grid) not in fields:
                fields[id(grid)] = grid.distance_to_obstacle_m()
            work = grid.inflate(margin, distance_m=fields[id(grid)])
        else:
            work = grid
        work = carve(grid, carve(grid, work, request.start), request.goal)
        try:
            return plan_or_fallback(work, request, options)
        except PlanningError as err:
            return err

    plain = attempt(request.grid, inflate)
    if isinstance(plain, PlanResult):
        if request.clearance_m <= 0:
            return plain
        roomy = attempt(request.grid, inflate + request.clearance_m)
        if isinstance(roomy, PlanResult) and roomy.length_m <= DETOUR_FACTOR * plain.length_m:
            return roomy
        return plain
    for k, grid in enumerate(request.fallback_grids):
        fallback = attempt(grid, inflate)
        if isinstance(fallback, PlanResult):
            return replace(fallback, stats={**fallback.stats, "fallback": k})
    raise plain


def plan_or_fallback(
    work: OccupancyGrid, request: ReplanRequest, options: dict[str, Any]
) -> PlanResult:
    """The request's planner on ``work``; its fallback (the catalogue's ``may_fall_back_to``,
    with the common options, smoothed) when it finds no path within its budget.

    Hybrid A*'s turning radius buys smooth paths; it is no limit of the robot, which turns on
    the spot (short final approaches, tight spots), so A* plans those.
    """
    try:
        return plan(work, request.start, request.goal, request.planner, **options)
    except (NoPath, PlanningTimeout):
        name = capabilities(request.planner).may_fall_back_to
        if name is None:
            raise
    fallback = {k: v for k, v in options.items() if k in COMMON_OPTIONS}
    fallback["smooth"] = True
    result = plan(work, request.start, request.goal, name, **fallback)
    return replace(result, planner=f"{request.planner}→{name}")
