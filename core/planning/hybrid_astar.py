"""Hybrid A* (Dolgov, Thrun, Montemerlo & Diebel 2008): search over (x, y, θ) with arcs.

* States are continuous; the search keeps one per cell of (x, y, heading bin), the cheapest.
* Primitives: arcs of one step length at five curvatures in [-κ, κ] (κ = 1/turning radius,
  capped so one step turns at most 90° on coarse maps), forward and, if ``reverse``, backward.
  Costs: length × (1 + steer_penalty·|κ_i|/κ) × (reverse_penalty when reversing), plus
  ``switch_penalty_m`` at each change of direction.
* Heuristic: max(the Dubins / Reeds–Shepp length ignoring obstacles, the 2-D shortest path
  around obstacles from a Dijkstra on the inflated grid), weighted by ``heuristic_weight``
  (default 1.5: on a 20 × 20 m map at 0.1 m this cuts expansions ~80× for ~7 % longer paths;
  1.0 is the unweighted search, whose paths are shorter but slow to find in Python).
* Analytic expansion: now and then the shortest Dubins (or Reeds–Shepp) curves from the
  expanded state to the goal are checked; the first free one ends the search exactly at the
  goal pose.
* Output: every piece is a line or an arc of radius ≥ the turning radius, so the path is
  drivable; it is sampled at most min(r/4, resolution) apart.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from core.errors import NoPath, PlanningTimeout
from core.geometry import Pose, wrap_angle
from core.maps.grid import OccupancyGrid
from core.planning import dubins, reeds_shepp
from core.planning.astar import AStarPlanner, distance_field_cells
from core.planning.base import PlannerCapabilities, PlannerSpec, PlanResult, path_length_m
from core.planning.collision import GridChecker
from core.planning.curves import Segment, collision_pieces, curve_length_m, sample_segments
from core.planning.params import MAX_TIME_LIMIT_S, HybridAStarParams

_DEFAULT_TIME_LIMIT_S = MAX_TIME_LIMIT_S
_STEER_FRACTIONS = (-1.0, -0.5, 0.0, 0.5, 1.0)
_FREE_START_HEADINGS = 16


class HybridAStarPlanner:
    """Hybrid A* on the inflated grid (see the module docstring)."""

    name = "hybrid_astar"

    def plan(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, options: HybridAStarParams
    ) -> PlanResult:
        return _Search(grid, goal, options).run(start)


class _Search:
    def __init__(self, grid: OccupancyGrid, goal: Pose, opts: HybridAStarParams) -> None:
        self.t0 = time.perf_counter()
        self.grid, self.goal, self.opts = grid, goal, opts
        self.checker = GridChecker(grid)
        self.r = opts.turning_radius_m
        self.cell = grid.resolution_m
        self.step = 1.5 * self.cell
        self.kappa = min(1.0 / self.r, 0.5 * math.pi / self.step)
        self.bins = opts.heading_bins
        self.dirs = (1, -1) if opts.reverse else (1,)
        self.deadline = self.t0 + (opts.time_limit_s or _DEFAULT_TIME_LIMIT_S)
        free_cells = int((~grid.occupied()).sum())
        self.max_expansions = int(opts.iterations or 8 * free_cells)
        gx, gy = grid.world_to_cell(goal.x, goal.y)
        nx = grid.shape[1]
        self.h2d = distance_field_cells(self.checker.blocked, [gy * nx + gx], connect=2)
        self.h2d *= self.cell
        prims = [(d, f * self.kappa) for d in self.dirs for f in _STEER_FRACTIONS]
        self.prims = prims
        self.prim_kappa = np.array([k for _, k in prims])
        self.analytic_tries = 0
        self.weight = opts.heuristic_weight

    def _key(self, x: float, y: float, th: float) -> tuple[int, int, int]:
        ix, iy = self.grid.world_to_cell(x, y)
        return ix, iy, int(round(wrap_angle(th) / (2 * math.pi) * self.bins)) % self.bins

    def _heuristic(self, p: Pose) -> float:
        ix, iy = self.grid.world_to_cell(p.x, p.y)
        h = float(self.h2d[iy, ix])
        g = self.goal
        if math.isfinite(g.theta):
            curve = (reeds_shepp if self.opts.reverse else dubins).shortest_path(p, g, self.r)
            h = max(h, curve.length_m)
        else:
            h = max(h, math.hypot(g.x - p.x, g.y - p.y))
        return h

    def _analytic(self, p: Pose) -> list[Segment] | None:
        """Segments of the shortest free obstacle-blind curve to the goal, if one is free."""
        self.analytic_tries += 1
        g = self.goal
        if math.isfinite(g.theta):
            mod = reeds_shepp if self.opts.reverse else dubins
            cands = [c.segments for c in mod.all_paths(p, g, self.r)[:3]]
        else:
            cands = [dubins.shortest_path_to_point(p, g.x, g.y, self.r, headings=8).segments]
        for segs in cands:
            if self.checker.pieces_free(collision_pieces(p, segs)).all():
                return segs
        return None

    def run(self, start: Pose) -> PlanResult:
        # node arrays: pose, g, parent, direction, segment from the parent
        xs: list[float] = []
        ys: list[float] = []
        ths: list[float] = []
        gs: list[float] = []
        parent: list[int] = []
        dirs: list[int] = []
        segs: list[Segment] = []
        best: dict[tuple[int, int, int], float] = {}

        def add(x: float, y: float, th: float, g: float, up: int, d: int, seg: Segment) -> None:
            xs.append(x)
            ys.append(y)
            ths.append(th)
            gs.append(g)
            parent.append(up)
            dirs.append(d)
            segs.append(seg)

        open_: list[tuple[float, int]] = []
        headings = (
            [start.theta]
            if math.isfinite(start.theta)
            else [2 * math.pi * k / _FREE_START_HEADINGS for k in range(_FREE_START_HEADINGS)]
        )
        for th in headings:
            add(start.x, start.y, th, 0.0, -1, 0, (0.0, 0.0))
            heapq.heappush(
                open_, (self.weight * self._heuristic(Pose(start.x, start.y, th)), len(xs) - 1)
            )
        closed: set[tuple[int, int, int]] = set()
        expansions = 0
        finish: list[Segment] | None = None
        end = -1
        o = self.opts
        while open_:
            f, i = heapq.heappop(open_)
            key = self._key(xs[i], ys[i], ths[i])
            if key in closed:
                continue
            closed.add(key)
            expansions += 1
            if expansions > self.max_expansions or time.perf_counter() > self.deadline:
                raise PlanningTimeout(
                    f"Hybrid A* stopped after {expansions - 1} expansions at its budget; raise "
                    "time_limit_s or iterations, or lower turning_radius_m"
                )
            p = Pose(xs[i], ys[i], ths[i])
            h_here = (f - gs[i]) / self.weight
            every = max(1, min(10, int(h_here / (10.0 * self.step))))
            if expansions % every == 1 or every == 1:
                finish = self._analytic(p)
                if finish is not None:
                    end = i
                    break
            rev = np.array([d < 0 for d, _ in self.prims])
            pieces = np.empty((len(self.prims), 5))
            pieces[:, 0], pieces[:, 1], pieces[:, 4] = p.x, p.y, self.step
            pieces[:, 2] = np.where(rev, p.theta + math.pi, p.theta)  # travel direction
            pieces[:, 3] = np.where(rev, -self.prim_kappa, self.prim_kappa)
            free = self.checker.pieces_free(pieces)
            for (d, k), ok in zip(self.prims, free, strict=True):
                if not ok:
                    continue
                th1 = p.theta + k * d * self.step
                if abs(k) > 1e-12:
                    x1 = p.x + (math.sin(th1) - math.sin(p.theta)) / k
                    y1 = p.y - (math.cos(th1) - math.cos(p.theta)) / k
                else:
                    x1 = p.x + d * self.step * math.cos(p.theta)
                    y1 = p.y + d * self.step * math.sin(p.theta)
                k1 = self._key(x1, y1, th1)
                if k1 in closed:
                    continue
                cost = self.step * (1.0 + o.steer_penalty * abs(k) / self.kappa)
                if d < 0:
                    cost *= o.reverse_penalty
                if dirs[i] != 0 and d != dirs[i]:
                    cost += o.switch_penalty_m
                g1 = gs[i] + cost
                if g1 >= best.get(k1, math.inf):
                    continue
                q = Pose(x1, y1, wrap_angle(th1))
                h = self._heuristic(q)
                if not math.isfinite(h):
                    continue
                best[k1] = g1
                add(x1, y1, q.theta, g1, i, d, (k, d * self.step))
                heapq.heappush(open_, (g1 + self.weight * h, len(xs) - 1))
        if finish is None:
            raise NoPath(
                f"no drivable path with turning radius {self.r:g} m after {expansions} expansions"
                + ("" if o.reverse else "; allow reverse or lower turning_radius_m")
            )
        chain = [end]
        while parent[chain[-1]] >= 0:
            chain.append(parent[chain[-1]])
        chain.reverse()
        root = Pose(xs[chain[0]], ys[chain[0]], ths[chain[0]])
        pieces_all = [segs[j] for j in chain[1:]] + list(finish)
        step_out = min(0.25 * self.r, self.cell)
        poses = sample_segments(root, pieces_all, step_out)
        return PlanResult(
            poses=poses,
            length_m=path_length_m(poses),
            planner=HybridAStarPlanner.name,
            stats={
                "expansions": expansions,
                "nodes": len(xs),
                "analytic_tries": self.analytic_tries,
                "curve_length_m": curve_length_m(pieces_all),
                "reverse_m": float(sum(-s for _, s in pieces_all if s < 0)),
                "segments": len(pieces_all),
            },
            time_s=time.perf_counter() - self.t0,
            curved=True,
        )


SPEC = PlannerSpec(
    name=HybridAStarPlanner.name,
    summary="Hybrid A* (Dolgov et al. 2008): drivable arcs, Reeds-Shepp/Dubins shots",
    factory=HybridAStarPlanner,
    params=HybridAStarParams,
    # its turning radius buys smooth paths but is no limit of a robot that turns on the spot,
    # so a mission falls back to A* where the arcs find no way (short approaches, tight spots)
    capabilities=PlannerCapabilities(
        returns_curves=True, supports_reverse=True, may_fall_back_to=AStarPlanner.name
    ),
)
