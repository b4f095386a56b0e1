"""RRT (LaValle 1998) and RRT* (Karaman & Frazzoli 2011) with straight or Dubins edges.

* Samples are uniform over the free cells (a random free cell, then a uniform point in it);
  with probability ``goal_bias`` the goal itself.
* Every edge is checked exactly against the inflated grid, segment or arcs
  (:mod:`core.planning.collision`), never by point sampling.
* Near-neighbour queries use a grid of buckets one connection distance wide.
* The loop runs in numba: straight edges in :mod:`core.planning.rrt_kernel`, Dubins edges (the
  shortest Dubins word between two poses; nearness is still the straight distance) in
  :mod:`core.planning.rrt_dubins_kernel`.
* RRT stops at the first path. RRT* keeps sampling after the goal is reached until
  ``iterations`` samples (and, while no path exists, until 20× that or the time limit),
  choosing the cheapest parent and rewiring within
  r(n) = min(γ (log n / n)^(1/2), max_connection), γ = 2 (1 + 1/2)^(1/2) (μ_free / π)^(1/2)
  (Karaman & Frazzoli 2011, Theorem 38, with d = 2 for the position space).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidOption, NoPath, PlanningTimeout
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.planning import dubins
from core.planning.base import (
    PlannerCapabilities,
    PlannerSpec,
    PlanResult,
    path_length_m,
    poses_from_points,
)
from core.planning.collision import GridChecker
from core.planning.params import (
    MAX_RRT_ITERATIONS,
    MAX_RRTSTAR_ITERATIONS,
    MAX_TIME_LIMIT_S,
    RRTParams,
    RRTStarParams,
)
from core.planning.rrt_dubins_kernel import dubins_rrt_kernel
from core.planning.rrt_kernel import rrt_kernel

_REFERENCE_AREA_M2 = 400.0  # the 20 × 20 m map on which the thesis ran 3000 iterations at 0.9 m
_DEFAULT_TIME_LIMIT_S = MAX_TIME_LIMIT_S
#: kernel iterations between wall-clock checks: the first chunk, then as many as take about
#: ``_CHUNK_S`` (within the bounds)
_FIRST_CHUNK, _MIN_CHUNK, _MAX_CHUNK, _CHUNK_S = 500, 50, 20_000, 0.01


def default_max_connection_m(grid: OccupancyGrid) -> float:
    """The thesis' 0.9 m on small maps, growing with the map's diagonal on large ones, and
    never shorter than a cell (the near-neighbour buckets are an edge wide)."""
    return max(0.9, math.hypot(grid.width_m, grid.height_m) / 35.0, grid.resolution_m)


def default_iterations(grid: OccupancyGrid, max_connection_m: float, star: bool) -> int:
    """Samples per 20 × 20 m at 0.9 m edges, scaled by area / edge²: 3000 for RRT* (the
    thesis' budget), 100 000 for RRT, which stops at its first path anyway."""
    scale = (grid.width_m * grid.height_m / max_connection_m**2) / (_REFERENCE_AREA_M2 / 0.81)
    base = 3000 if star else 100_000
    return int(base * max(1.0, scale))


class RRTPlanner:
    """RRT or RRT* (``star``) on the inflated grid."""

    def __init__(self, star: bool) -> None:
        self.star = star
        self.name = "rrtstar" if star else "rrt"

    def plan(self, grid: OccupancyGrid, start: Pose, goal: Pose, options: RRTParams) -> PlanResult:
        if _already_there(start, goal, options.steering == "dubins"):
            poses = poses_from_points(np.array([[start.x, start.y]]), goal.theta)
            return PlanResult(poses=poses, length_m=0.0, planner=self.name,
                              stats={"iterations": 0, "nodes": 1}, time_s=0.0)  # fmt: skip
        return _Run(grid, start, goal, options, self.star).solve()


def _already_there(start: Pose, goal: Pose, dubins_edges: bool) -> bool:
    """Whether the start is the goal: the same point, and for Dubins edges the same heading
    too (or a free one); a different heading takes a loop, which the tree plans."""
    if math.hypot(goal.x - start.x, goal.y - start.y) > 1e-9:
        return False
    if not dubins_edges or not (math.isfinite(start.theta) and math.isfinite(goal.theta)):
        return True
    return abs(math.remainder(goal.theta - start.theta, 2 * math.pi)) <= 1e-9


def _budget(grid: OccupancyGrid, opts: RRTParams, star: bool) -> tuple[float, int, int, float]:
    """(edge length, iterations, iteration cap, deadline) from the options and the map."""
    step = opts.max_connection_m or default_max_connection_m(grid)
    if step < grid.resolution_m:  # the near-neighbour buckets would outnumber the cells
        raise InvalidOption(
            f"max_connection_m {step:g} m is below the map's resolution "
            f"{grid.resolution_m:g} m; give at least {grid.resolution_m:g}"
        )
    bound = MAX_RRTSTAR_ITERATIONS if star else MAX_RRT_ITERATIONS
    iterations = int(opts.iterations or min(default_iterations(grid, step, star), bound))
    cap = iterations * (20 if star else 1)
    limit = opts.time_limit_s or _DEFAULT_TIME_LIMIT_S
    return step, iterations, cap, time.perf_counter() + limit


def _gamma(grid: OccupancyGrid, free_cells: int) -> float:
    """Karaman & Frazzoli's γ for d = 2, from the free area."""
    return 2.0 * math.sqrt(1.5) * math.sqrt(free_cells * grid.resolution_m**2 / math.pi)


class _Run:
    """One run: the tree's flat arrays, the kernel (straight or Dubins) called in timed chunks,
    and the path read back from the tree."""

    def __init__(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, opts: RRTParams, star: bool
    ) -> None:
        self.t0 = time.perf_counter()
        self.grid, self.opts, self.star = grid, opts, star
        self.dubins = opts.steering == "dubins"
        self.radius = opts.turning_radius_m
        self.step, self.iterations, self.cap, self.deadline = _budget(grid, opts, star)
        if self.dubins and math.isnan(start.theta):  # free start heading: face the goal
            start = Pose(start.x, start.y, math.atan2(goal.y - start.y, goal.x - start.x))
        self.start, self.goal = start, goal
        self.blocked = np.ascontiguousarray(grid.occupied(), dtype=np.uint8)
        self.free = np.flatnonzero(self.blocked.ravel() == 0)
        if self.free.size == 0:
            raise NoPath("no cell of the map is free: nothing to sample (check the map)")
        self.rng = np.random.default_rng(opts.seed)  # drawn per chunk: the same stream
        n = self.cap + 2
        self.xs, self.ys, self.cost = np.empty(n), np.empty(n), np.empty(n)
        self.parent, self.child, self.sibling, self.nxt = (
            np.empty(n, dtype=np.int64) for _ in range(4)
        )
        m = n if self.dubins else 1  # heading and edge per node: Dubins runs only
        self.ths, self.word, self.prm = np.empty(m), np.empty(m, dtype=np.int64), np.empty((m, 3))
        # RRT*'s scratch (kept across chunks): the near set, its costs and Dubins edges, and
        # the rewiring stack
        k, kd = (n if star else 1), (n if star and self.dubins else 1)
        self.near, self.cand = np.empty(k, dtype=np.int64), np.empty(k)
        self.stack = np.empty(k, dtype=np.int64)
        self.cword, self.cprm = np.empty(kd, dtype=np.int64), np.empty((kd, 3))
        step = self.step
        self.nbx = math.ceil(grid.width_m / step) + 1
        self.nby = math.ceil(grid.height_m / step) + 1
        self.head = np.full(self.nbx * self.nby, -1, dtype=np.int64)
        self.ox, self.oy = float(grid.origin_xy[0]), float(grid.origin_xy[1])
        self.xs[0], self.ys[0], self.ths[0], self.cost[0] = start.x, start.y, start.theta, 0.0
        self.parent[0] = self.child[0] = self.sibling[0] = -1
        bx = min(int((start.x - self.ox) / step), self.nbx - 1)
        by = min(int((start.y - self.oy) / step), self.nby - 1)
        self.head[by * self.nbx + bx], self.nxt[0] = 0, -1
        # nodes, iterations, goal node, edge checks, iteration of the first path
        self.state = np.array([1, 0, -1, 0, -1], dtype=np.int64)
        self.first = np.array([math.nan])
        self.gamma = _gamma(grid, self.free.size)

    def _chunk(self, it_end: int) -> None:
        g, s, res = self.goal, self.step, self.grid.resolution_m
        it0 = int(self.state[1])
        rand = self.rng.random((it_end - it0, 5 if self.dubins else 4))
        if self.dubins:
            dubins_rrt_kernel(
                self.blocked, self.ox, self.oy, res, self.star, s, self.gamma,
                self.opts.goal_bias, np.array([g.x, g.y, g.theta]), self.radius, self.free,
                rand, it0, it_end, self.iterations, self.xs, self.ys, self.ths, self.cost,
                self.parent, self.child, self.sibling, self.word, self.prm, self.head,
                self.nxt, s, self.nbx, self.nby, self.state, self.first, self.near,
                self.cand, self.cword, self.cprm, self.stack,
            )  # fmt: skip
        else:
            rrt_kernel(
                self.blocked, self.ox, self.oy, res, self.star, s, self.gamma,
                self.opts.goal_bias, g.x, g.y, self.free, rand, it0, it_end, self.iterations,
                self.xs, self.ys, self.cost, self.parent, self.child, self.sibling, self.head,
                self.nxt, s, self.nbx, self.nby, self.state, self.first, self.near, self.cand,
                self.stack,
            )  # fmt: skip

    def solve(self) -> PlanResult:
        star, state = self.star, self.state
        chunk = _FIRST_CHUNK
        while True:
            found = state[2] >= 0
            end = self.iterations if (star and found) else self.cap
            t0 = time.perf_counter()
            if (found and not star) or state[1] >= end or t0 > self.deadline:
                break
            before = int(state[1])
            self._chunk(min(before + chunk, end))
            # size the next chunk to about _CHUNK_S of work (iterations get dearer as the
            # tree grows), so the time limit is read that often; the results do not depend on
            # where the chunks end
            done, spent = int(state[1]) - before, time.perf_counter() - t0
            if done > 0 and spent > 0:
                chunk = max(_MIN_CHUNK, min(_MAX_CHUNK, int(done * _CHUNK_S / spent)))
        nodes, it, goal_node = int(state[0]), int(state[1]), int(state[2])
        if goal_node < 0:
            why = "time limit" if time.perf_counter() > self.deadline else f"{it} samples"
            raise PlanningTimeout(
                f"{'RRT*' if star else 'RRT'} found no path within its budget ({why}, {nodes} "
                "nodes); raise iterations or time_limit_s, or max_connection_m"
            )
        chain = [goal_node]
        while self.parent[chain[-1]] >= 0:
            chain.append(int(self.parent[chain[-1]]))
        chain.reverse()
        poses = self._dubins_poses(chain) if self.dubins else self._straight_poses(chain)
        return PlanResult(
            poses=poses,
            length_m=path_length_m(poses),
            planner="rrtstar" if star else "rrt",
            stats={
                "iterations": it,
                "nodes": nodes,
                "edge_checks": int(state[3]),
                "first_solution_iteration": int(state[4]),
                "first_solution_length_m": float(self.first[0]),
                "tree_cost_m": float(self.cost[goal_node]),
                "max_connection_m": self.step,
            },
            time_s=time.perf_counter() - self.t0,
            curved=self.dubins,
        )

    def _straight_poses(self, chain: list[int]) -> NDArray[np.float64]:
        return poses_from_points(np.column_stack((self.xs[chain], self.ys[chain])), self.goal.theta)

    def _dubins_poses(self, chain: list[int]) -> NDArray[np.float64]:
        """The tree's Dubins edges along ``chain`` sampled as poses; chords halved where they
        would cut a corner the arc clears (the poses are a polyline)."""
        checker = GridChecker(self.grid)
        step = min(0.25 * self.radius, self.grid.resolution_m)
        parts: list[NDArray[np.float64]] = [np.array([[self.xs[0], self.ys[0], self.ths[0]]])]
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            edge = dubins.DubinsPath(
                Pose(float(self.xs[a]), float(self.ys[a]), float(self.ths[a])),
                self.radius,
                dubins.WORDS[int(self.word[b])],
                (float(self.prm[b, 0]), float(self.prm[b, 1]), float(self.prm[b, 2])),
            )
            parts.append(edge.sample(step, checker.chords_free)[1:])
        return np.concatenate(parts)


_RRT_CAPABILITIES = PlannerCapabilities(supports_dubins=True)
RRT_SPEC = PlannerSpec(
    name="rrt",
    summary="rapidly-exploring random tree (LaValle 1998), straight or Dubins edges",
    factory=lambda: RRTPlanner(star=False),
    params=RRTParams,
    capabilities=_RRT_CAPABILITIES,
)
RRTSTAR_SPEC = PlannerSpec(
    name="rrtstar",
    summary="RRT* (Karaman & Frazzoli 2011): RRT with choose-parent and rewiring",
    factory=lambda: RRTPlanner(star=True),
    params=RRTStarParams,
    capabilities=_RRT_CAPABILITIES,
)
