"""RRT (LaValle 1998) and RRT* (Karaman & Frazzoli 2011) with straight or Dubins edges.

* Samples are uniform over the free cells (a random free cell, then a uniform point in it);
  with probability ``goal_bias`` the goal itself.
* Every edge is checked exactly against the inflated grid, segment or arcs
  (:mod:`core.planning.collision`), never by point sampling.
* Near-neighbour queries use a grid of buckets one connection distance wide.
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

from core.errors import PlanningTimeout
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.planning import dubins
from core.planning.base import PlanOptions, PlanResult, path_length_m, poses_from_points
from core.planning.collision import GridChecker
from core.planning.curves import collision_pieces

_REFERENCE_AREA_M2 = 400.0  # the 20 × 20 m map on which the thesis ran 3000 iterations at 0.9 m
_DEFAULT_TIME_LIMIT_S = 30.0


def default_max_connection_m(grid: OccupancyGrid) -> float:
    """The thesis' 0.9 m on small maps, growing with the map's diagonal on large ones."""
    return max(0.9, math.hypot(grid.width_m, grid.height_m) / 35.0)


def default_iterations(grid: OccupancyGrid, max_connection_m: float, star: bool) -> int:
    """3000 samples (the thesis) per 20 × 20 m at 0.9 m edges, scaled by area / edge²."""
    scale = (grid.width_m * grid.height_m / max_connection_m**2) / (_REFERENCE_AREA_M2 / 0.81)
    base = 3000 if star else 30000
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

    options_used = frozenset(
        {"steering", "turning_radius_m", "max_connection_m", "iterations", "goal_bias"}
    )

    def __init__(self, star: bool) -> None:
        self.star = star
        self.name = "rrtstar" if star else "rrt"

    def plan(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, options: PlanOptions
    ) -> PlanResult:
        return _Run(grid, start, goal, options, self.star).solve()


class _Run:
    """One planning run: the tree, the sampler and the edge model."""

    def __init__(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, opts: PlanOptions, star: bool
    ) -> None:
        self.t0 = time.perf_counter()
        self.grid, self.opts, self.star = grid, opts, star
        self.checker = GridChecker(grid)
        self.dubins = opts.steering == "dubins"
        self.radius = opts.turning_radius_m
        self.step = opts.max_connection_m or default_max_connection_m(grid)
        self.iterations = int(opts.iterations or default_iterations(grid, self.step, star))
        self.deadline = self.t0 + (opts.time_limit_s or _DEFAULT_TIME_LIMIT_S)
        self.rng = np.random.default_rng(opts.seed)
        self.free = np.flatnonzero(~grid.occupied())
        free_area = self.free.size * grid.resolution_m**2
        self.gamma = 2.0 * math.sqrt(1.5) * math.sqrt(free_area / math.pi)
        if math.isnan(start.theta):  # free start heading: face the goal
            start = Pose(start.x, start.y, math.atan2(goal.y - start.y, goal.x - start.x))
        self.start, self.goal = start, goal
        self.tree = _Tree(start, self.step)
        self.goal_node = -1
        self.checks = 0

    # -- edges ----------------------------------------------------------------------------
    def _edge(self, a: int, b: Pose) -> tuple[float, dubins.DubinsPath | None]:
        """Length of the edge from node ``a`` to pose ``b`` (straight or Dubins)."""
        t = self.tree
        if not self.dubins:
            return math.hypot(b.x - t.x[a], b.y - t.y[a]), None
        path = dubins.shortest_path(t.pose(a), b, self.radius)
        return path.length_m, path

    def _free(self, a: int, b: Pose, edge: dubins.DubinsPath | None) -> bool:
        self.checks += 1
        t = self.tree
        if edge is None:
            return self.checker.segment_free(t.x[a], t.y[a], b.x, b.y)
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

    def _steer(self, a: int, target: Pose) -> tuple[Pose, float, dubins.DubinsPath | None]:
        t = self.tree
        if not self.dubins:
            d = math.hypot(target.x - t.x[a], target.y - t.y[a])
            if d <= self.step:
                return target, d, None
            k = self.step / d
            p = Pose(t.x[a] + k * (target.x - t.x[a]), t.y[a] + k * (target.y - t.y[a]))
            return p, self.step, None
        path = dubins.shortest_path(t.pose(a), target, self.radius).truncated(self.step)
        return path.end, path.length_m, path

    # -- the loop -------------------------------------------------------------------------
    def _try_goal(self, i: int) -> None:
        t, g = self.tree, self.goal
        if math.hypot(g.x - t.x[i], g.y - t.y[i]) > self.step:
            return
        if not self.dubins:
            edge: dubins.DubinsPath | None = None
            length, target = math.hypot(g.x - t.x[i], g.y - t.y[i]), Pose(g.x, g.y, 0.0)
        else:
            if math.isfinite(g.theta):
                edge = dubins.shortest_path(t.pose(i), g, self.radius)
            else:
                edge = dubins.shortest_path_to_point(t.pose(i), g.x, g.y, self.radius)
            length, target = edge.length_m, edge.end
        if self._free(i, target, edge):
            self.goal_node = t.add(Pose(g.x, g.y, target.theta), i, t.cost[i] + length, edge)

    def _connect_star(self, new: Pose, near: Sequence[int]) -> int:
        """Choose the cheapest collision-free parent among ``near``; rewire the others."""
        t = self.tree
        cands = sorted((t.cost[j] + e[0], j, e) for j in near for e in [self._edge(j, new)])
        parent = -1
        for c, j, (length, edge) in cands:
            if length <= 2.0 * self.step and self._free(j, new, edge):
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
            target = t.pose(j)
            length, edge = self._edge(i, target)
            if cost + length < t.cost[j] - 1e-12 and self._free(i, target, edge):
                t.reparent(j, i, cost + length, edge)
        return i

    def solve(self) -> PlanResult:
        t = self.tree
        first_iter, first_len = -1, math.nan
        it = 0
        cap = self.iterations * (20 if self.star else 1)
        while it < cap and not (self.star and it >= self.iterations and self.goal_node >= 0):
            it += 1
            if time.perf_counter() > self.deadline:
                break
            target = self._sample()
            a = t.buckets.nearest(t.x, t.y, target.x, target.y)
            new, length, edge = self._steer(a, target)
            if self.star:
                n = len(t) + 1
                r = min(self.gamma * math.sqrt(math.log(n) / n), self.step)
                near = t.buckets.near(t.x, t.y, new.x, new.y, max(r, 1e-9))
                if a not in near:
                    near.append(a)
                i = self._connect_star(new, near)
            else:
                i = t.add(new, a, t.cost[a] + length, edge) if self._free(a, new, edge) else -1
            if i < 0:
                continue
            if self.goal_node < 0:
                self._try_goal(i)
                if self.goal_node >= 0:
                    first_iter, first_len = it, t.cost[self.goal_node]
                    if not self.star:
                        break
        if self.goal_node < 0:
            why = "time limit" if time.perf_counter() > self.deadline else f"{it} samples"
            raise PlanningTimeout(
                f"{'RRT*' if self.star else 'RRT'} found no path within its budget ({why}, "
                f"{len(t)} nodes); raise iterations or time_limit_s, or max_connection_m"
            )
        return self._result(it, first_iter, first_len)

    def _result(self, it: int, first_iter: int, first_len: float) -> PlanResult:
        t = self.tree
        chain = [self.goal_node]
        while t.parent[chain[-1]] >= 0:
            chain.append(t.parent[chain[-1]])
        chain.reverse()
        if not self.dubins:
            pts = np.array([[t.x[i], t.y[i]] for i in chain])
            poses = poses_from_points(pts, self.goal.theta)
        else:
            step = min(0.25 * self.radius, self.grid.resolution_m)
            parts: list[NDArray[np.float64]] = [np.array([[t.x[0], t.y[0], t.th[0]]])]
            for i in chain[1:]:
                edge = t.edge[i]
                assert edge is not None
                parts.append(edge.sample(step)[1:])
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
        )
