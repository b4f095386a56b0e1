"""RRT (LaValle 1998) and RRT* (Karaman & Frazzoli 2011) with straight or Dubins edges.

* Samples are uniform over the free cells (a random free cell, then a uniform point in it);
  with probability ``goal_bias`` the goal itself.
* Every edge is checked exactly against the inflated grid, segment or arcs
  (:mod:`core.planning.collision`), never by point sampling.
* Near-neighbour queries use a grid of buckets one connection distance wide.
* Straight edges run in one numba loop (:mod:`core.planning.rrt_kernel`); Dubins edges in the
  Python loop below.
* RRT stops at the first path. RRT* keeps sampling after the goal is reached until
  ``iterations`` samples (and, while no path exists, until 20× that or the time limit),
  choosing the cheapest parent and rewiring within
  r(n) = min(γ (log n / n)^(1/2), max_connection), γ = 2 (1 + 1/2)^(1/2) (μ_free / π)^(1/2)
  (Karaman & Frazzoli 2011, Theorem 38, with d = 2 for the position space).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidOption, PlanningTimeout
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
from core.planning.curves import collision_pieces
from core.planning.params import (
    MAX_RRT_ITERATIONS,
    MAX_RRTSTAR_ITERATIONS,
    MAX_TIME_LIMIT_S,
    RRTParams,
    RRTStarParams,
)
from core.planning.rrt_kernel import rrt_kernel

_REFERENCE_AREA_M2 = 400.0  # the 20 × 20 m map on which the thesis ran 3000 iterations at 0.9 m
_DEFAULT_TIME_LIMIT_S = MAX_TIME_LIMIT_S
_CHUNK = 2000  # kernel iterations between wall-clock checks


def default_max_connection_m(grid: OccupancyGrid) -> float:
    """The thesis' 0.9 m on small maps, growing with the map's diagonal on large ones."""
    return max(0.9, math.hypot(grid.width_m, grid.height_m) / 35.0)


def default_iterations(grid: OccupancyGrid, max_connection_m: float, star: bool) -> int:
    """Samples per 20 × 20 m at 0.9 m edges, scaled by area / edge²: 3000 for RRT* (the
    thesis' budget), 100 000 for RRT, which stops at its first path anyway."""
    scale = (grid.width_m * grid.height_m / max_connection_m**2) / (_REFERENCE_AREA_M2 / 0.81)
    base = 3000 if star else 100_000
    return int(base * max(1.0, scale))


class _Buckets:
    """Node ids hashed by position into square buckets of side ``cell_m``."""

    def __init__(self, cell_m: float) -> None:
        self.cell = cell_m
        self.table: dict[tuple[int, int], list[int]] = {}

    def key(self, x: float, y: float) -> tuple[int, int]:
        return (math.floor(x / self.cell), math.floor(y / self.cell))

    def add(self, i: int, x: float, y: float) -> None:
        self.table.setdefault(self.key(x, y), []).append(i)

    def near(self, xs: list[float], ys: list[float], x: float, y: float, r: float) -> list[int]:
        kx, ky = self.key(x, y)
        reach = math.ceil(r / self.cell)
        r2 = r * r
        out = []
        for bx in range(kx - reach, kx + reach + 1):
            for by in range(ky - reach, ky + reach + 1):
                for i in self.table.get((bx, by), ()):
                    if (xs[i] - x) ** 2 + (ys[i] - y) ** 2 <= r2:
                        out.append(i)
        return out

    def _ring(self, kx: int, ky: int, ring: int) -> list[tuple[int, int]]:
        """The buckets at Chebyshev distance ``ring`` from bucket (kx, ky)."""
        if ring == 0:
            return [(kx, ky)]
        keys = [(bx, ky + s) for s in (-ring, ring) for bx in range(kx - ring, kx + ring + 1)]
        keys += [(kx + s, by) for s in (-ring, ring) for by in range(ky - ring + 1, ky + ring)]
        return keys

    def nearest(self, xs: list[float], ys: list[float], x: float, y: float) -> int:
        kx, ky = self.key(x, y)
        best, best_d2 = -1, math.inf
        ring = 0
        while True:
            for key in self._ring(kx, ky, ring):
                for i in self.table.get(key, ()):
                    d2 = (xs[i] - x) ** 2 + (ys[i] - y) ** 2
                    if d2 < best_d2:
                        best, best_d2 = i, d2
            # every node beyond this ring is at least ring · cell away
            if best >= 0 and best_d2 <= (ring * self.cell) ** 2:
                return best
            ring += 1


class _Tree:
    """Nodes as parallel lists (fast scalar access); edges to the parent and child lists."""

    def __init__(self, root: Pose, cell_m: float) -> None:
        self.x, self.y, self.th = [root.x], [root.y], [root.theta]
        self.parent, self.cost = [-1], [0.0]
        self.edge: list[dubins.DubinsPath | None] = [None]
        self.children: list[list[int]] = [[]]
        self.buckets = _Buckets(cell_m)
        self.buckets.add(0, root.x, root.y)

    def __len__(self) -> int:
        return len(self.x)

    def add(self, p: Pose, parent: int, cost: float, edge: dubins.DubinsPath | None) -> int:
        i = len(self.x)
        self.x.append(p.x)
        self.y.append(p.y)
        self.th.append(p.theta)
        self.parent.append(parent)
        self.cost.append(cost)
        self.edge.append(edge)
        self.children.append([])
        self.children[parent].append(i)
        self.buckets.add(i, p.x, p.y)
        return i

    def reparent(self, i: int, parent: int, cost: float, edge: dubins.DubinsPath | None) -> None:
        self.children[self.parent[i]].remove(i)
        self.children[parent].append(i)
        self.parent[i], self.edge[i] = parent, edge
        delta = cost - self.cost[i]
        stack = [i]
        while stack:  # descendants' costs shift by the same amount
            j = stack.pop()
            self.cost[j] += delta
            stack.extend(self.children[j])

    def pose(self, i: int) -> Pose:
        return Pose(self.x[i], self.y[i], self.th[i])


class RRTPlanner:
    """RRT or RRT* (``star``) on the inflated grid."""

    def __init__(self, star: bool) -> None:
        self.star = star
        self.name = "rrtstar" if star else "rrt"

    def plan(self, grid: OccupancyGrid, start: Pose, goal: Pose, options: RRTParams) -> PlanResult:
        if options.steering == "straight":
            return _plan_straight(grid, start, goal, options, self.star)
        return _DubinsRun(grid, start, goal, options, self.star).solve()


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


def _timeout(star: bool, why: str, nodes: int) -> PlanningTimeout:
    return PlanningTimeout(
        f"{'RRT*' if star else 'RRT'} found no path within its budget ({why}, {nodes} nodes); "
        "raise iterations or time_limit_s, or max_connection_m"
    )


def _plan_straight(
    grid: OccupancyGrid, start: Pose, goal: Pose, opts: RRTParams, star: bool
) -> PlanResult:
    """Straight edges: the numba loop of :mod:`core.planning.rrt_kernel`, in timed chunks."""
    t0 = time.perf_counter()
    step, iterations, cap, deadline = _budget(grid, opts, star)
    blocked = np.ascontiguousarray(grid.occupied(), dtype=np.uint8)
    free = np.flatnonzero(blocked.ravel() == 0)
    rand = np.random.default_rng(opts.seed).random((cap, 4))
    n = cap + 2
    xs, ys, cost = np.empty(n), np.empty(n), np.empty(n)
    parent, child, sibling, nxt = (np.empty(n, dtype=np.int64) for _ in range(4))
    nbx, nby = math.ceil(grid.width_m / step) + 1, math.ceil(grid.height_m / step) + 1
    head = np.full(nbx * nby, -1, dtype=np.int64)
    ox, oy = float(grid.origin_xy[0]), float(grid.origin_xy[1])
    xs[0], ys[0], cost[0], parent[0], child[0], sibling[0] = start.x, start.y, 0.0, -1, -1, -1
    b = min(int((start.y - oy) / step), nby - 1) * nbx + min(int((start.x - ox) / step), nbx - 1)
    head[b], nxt[0] = 0, -1
    state = np.array([1, 0, -1, 0, -1], dtype=np.int64)
    first = np.array([math.nan])
    gamma = _gamma(grid, free.size)
    while True:
        found = state[2] >= 0
        end = iterations if (star and found) else cap
        if (found and not star) or state[1] >= end or time.perf_counter() > deadline:
            break
        rrt_kernel(
            blocked, ox, oy, grid.resolution_m, star, step, gamma, opts.goal_bias, goal.x, goal.y,
            free, rand, min(int(state[1]) + _CHUNK, end), xs, ys, cost, parent, child, sibling,
            head, nxt, step, nbx, nby, state, first,
        )  # fmt: skip
    nodes, it, goal_node = int(state[0]), int(state[1]), int(state[2])
    if goal_node < 0:
        why = "time limit" if time.perf_counter() > deadline else f"{it} samples"
        raise _timeout(star, why, nodes)
    chain = [goal_node]
    while parent[chain[-1]] >= 0:
        chain.append(int(parent[chain[-1]]))
    chain.reverse()
    poses = poses_from_points(np.column_stack((xs[chain], ys[chain])), goal.theta)
    return PlanResult(
        poses=poses,
        length_m=path_length_m(poses),
        planner="rrtstar" if star else "rrt",
        stats={
            "iterations": it,
            "nodes": nodes,
            "edge_checks": int(state[3]),
            "first_solution_iteration": int(state[4]),
            "first_solution_length_m": float(first[0]),
            "tree_cost_m": float(cost[goal_node]),
            "max_connection_m": step,
        },
        time_s=time.perf_counter() - t0,
    )


class _DubinsRun:
    """One Dubins-edge run in Python: the tree, the sampler, steering along Dubins curves."""

    def __init__(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, opts: RRTParams, star: bool
    ) -> None:
        self.t0 = time.perf_counter()
        self.grid, self.opts, self.star = grid, opts, star
        self.checker = GridChecker(grid)
        self.radius = opts.turning_radius_m
        self.step, self.iterations, self.cap, self.deadline = _budget(grid, opts, star)
        self.rng = np.random.default_rng(opts.seed)
        self.free = np.flatnonzero(~grid.occupied())
        self.gamma = _gamma(grid, self.free.size)
        if math.isnan(start.theta):  # free start heading: face the goal
            start = Pose(start.x, start.y, math.atan2(goal.y - start.y, goal.x - start.x))
        self.start, self.goal = start, goal
        self.tree = _Tree(start, self.step)
        self.goal_node = -1
        self.checks = 0

    def _edge(self, a: int, b: Pose) -> dubins.DubinsPath:
        return dubins.shortest_path(self.tree.pose(a), b, self.radius)

    def _free(self, edge: dubins.DubinsPath) -> bool:
        self.checks += 1
        return bool(self.checker.pieces_free(collision_pieces(edge.start, edge.segments)).all())

    def _sample(self) -> Pose:
        rng, grid = self.rng, self.grid
        if rng.random() < self.opts.goal_bias:
            th = self.goal.theta if math.isfinite(self.goal.theta) else rng.uniform(-np.pi, np.pi)
            return Pose(self.goal.x, self.goal.y, th)
        cell = int(self.free[rng.integers(self.free.size)])
        iy, ix = divmod(cell, grid.shape[1])
        u, v, th = rng.random(3)
        r = grid.resolution_m
        return Pose(
            grid.origin_xy[0] + (ix + u) * r,
            grid.origin_xy[1] + (iy + v) * r,
            (th - 0.5) * 2 * np.pi,
        )

    def _try_goal(self, i: int) -> None:
        t, g = self.tree, self.goal
        if math.hypot(g.x - t.x[i], g.y - t.y[i]) > self.step:
            return
        if math.isfinite(g.theta):
            edge = dubins.shortest_path(t.pose(i), g, self.radius)
        else:
            edge = dubins.shortest_path_to_point(t.pose(i), g.x, g.y, self.radius)
        if self._free(edge):
            end = edge.end
            self.goal_node = t.add(Pose(g.x, g.y, end.theta), i, t.cost[i] + edge.length_m, edge)

    def _connect_star(self, new: Pose, near: Sequence[int]) -> int:
        """Choose the cheapest collision-free parent among ``near``; rewire the others."""
        t = self.tree
        cands = sorted(
            ((t.cost[j] + e.length_m, j, e) for j in near for e in [self._edge(j, new)]),
            key=lambda c: c[0],
        )
        parent = -1
        for c, j, edge in cands:
            if edge.length_m <= 2.0 * self.step and self._free(edge):
                parent, cost, chosen = j, c, edge
                break
        if parent < 0:
            return -1
        i = t.add(new, parent, cost, chosen)
        for j in near:
            if j == parent or j == 0:
                continue
            # no edge is shorter than the straight distance: skip hopeless rewires cheaply
            if cost + math.hypot(t.x[j] - new.x, t.y[j] - new.y) >= t.cost[j] - 1e-12:
                continue
            edge = self._edge(i, t.pose(j))
            if cost + edge.length_m < t.cost[j] - 1e-12 and self._free(edge):
                t.reparent(j, i, cost + edge.length_m, edge)
        return i

    def solve(self) -> PlanResult:
        t = self.tree
        first_iter, first_len = -1, math.nan
        it = 0
        while it < self.cap and not (self.star and it >= self.iterations and self.goal_node >= 0):
            it += 1
            if time.perf_counter() > self.deadline:
                break
            target = self._sample()
            a = t.buckets.nearest(t.x, t.y, target.x, target.y)
            edge = self._edge(a, target).truncated(self.step)
            new = edge.end
            if self.star:
                n = len(t) + 1
                r = min(self.gamma * math.sqrt(math.log(n) / n), self.step)
                near = t.buckets.near(t.x, t.y, new.x, new.y, max(r, 1e-9))
                if a not in near:
                    near.append(a)
                i = self._connect_star(new, near)
            else:
                i = t.add(new, a, t.cost[a] + edge.length_m, edge) if self._free(edge) else -1
            if i < 0 or self.goal_node >= 0:
                continue
            self._try_goal(i)
            if self.goal_node >= 0:
                first_iter, first_len = it, t.cost[self.goal_node]
                if not self.star:
                    break
        if self.goal_node < 0:
            why = "time limit" if time.perf_counter() > self.deadline else f"{it} samples"
            raise _timeout(self.star, why, len(t))
        return self._result(it, first_iter, first_len)

    def _result(self, it: int, first_iter: int, first_len: float) -> PlanResult:
        t = self.tree
        chain = [self.goal_node]
        while t.parent[chain[-1]] >= 0:
            chain.append(t.parent[chain[-1]])
        chain.reverse()
        step = min(0.25 * self.radius, self.grid.resolution_m)
        parts: list[NDArray[np.float64]] = [np.array([[t.x[0], t.y[0], t.th[0]]])]
        for i in chain[1:]:
            edge = t.edge[i]
            assert edge is not None
            # chords halved where they would cut a corner the arc clears (the poses are a polyline)
            parts.append(edge.sample(step, self.checker.chords_free)[1:])
        poses = np.concatenate(parts)
        return PlanResult(
            poses=poses,
            length_m=path_length_m(poses),
            planner="rrtstar" if self.star else "rrt",
            stats={
                "iterations": it,
                "nodes": len(t),
                "edge_checks": self.checks,
                "first_solution_iteration": first_iter,
                "first_solution_length_m": first_len,
                "tree_cost_m": t.cost[self.goal_node],
                "max_connection_m": self.step,
            },
            time_s=time.perf_counter() - self.t0,
            curved=True,
        )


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
