"""Grid A* with 8, 16 or 32 directions (the thesis' connection distance 1, 2, 3).

* Moves join cell centres; a move costs its Euclidean length, so the path found is the
  shortest polyline through cell centres made of those moves.
* No corner cutting: a move is allowed only if every cell its closed segment meets is free
  (:func:`core.planning.collision.swept_cells`; for 8 directions this is Moving AI's rule: a
  diagonal needs both side cells free).
* Heuristic: octile distance for 8 directions, Euclidean for 16 and 32; both are admissible
  and consistent, so the first time the goal leaves the queue its cost is optimal.
* Ties: equal f pops the larger g first (fewer expansions), and among parents of equal cost a
  cell keeps the one it reaches without turning, so equal-length paths come out straight.
* 8 directions run as Jump Point Search (:mod:`core.planning.jps`): the same optimum, and of
  the equal-length paths a diagonal-first one (straight: it turns only where it must), with
  far fewer queue operations; the order of equal f there is the radix heap's
  (:mod:`core.planning._radix`).

The kernel is resumable: all state lives in arrays owned by the caller, and it returns after
``max_expansions`` so the caller can check the wall clock.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.errors import NoPath, PlanningTimeout
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.planning._heap import heap_pop, heap_push
from core.planning.base import PlannerSpec, PlanResult, poses_from_points
from core.planning.collision import move_offsets, swept_cells
from core.planning.jps import jps_search
from core.planning.params import AStarParams

RUNNING, FOUND, EXHAUSTED = 0, 1, 2
_CHUNK = 400_000  # expansions between wall-clock checks
_SQRT2 = math.sqrt(2.0)


class MoveTable:
    """Moves flattened for the kernel: offsets in nodes, costs, and for each move the nodes
    besides its target that must be free (its sweep)."""

    def __init__(
        self,
        moves: list[tuple[int, int]],
        costs: list[float],
        sweeps: list[list[tuple[int, int]]],
        connect: int = 0,
    ) -> None:
        self.connect = connect
        self.dx = np.array([m[0] for m in moves], dtype=np.int64)
        self.dy = np.array([m[1] for m in moves], dtype=np.int64)
        self.cost = np.array(costs, dtype=np.float64)
        self.sweep_ptr = np.cumsum([0] + [len(s) for s in sweeps]).astype(np.int64)
        self.sweep_dx = np.array([c[0] for s in sweeps for c in s], dtype=np.int64)
        self.sweep_dy = np.array([c[1] for s in sweeps for c in s], dtype=np.int64)

    @classmethod
    def for_connect(cls, connect: int) -> MoveTable:
        """The 8, 16 or 32 moves between cell centres (connect 1, 2, 3), no corner cutting."""
        moves = move_offsets(connect)
        sweeps = [[c for c in swept_cells(*m) if c != (0, 0)] for m in moves]
        return cls(moves, [math.hypot(*m) for m in moves], sweeps, connect)


@njit(cache=True)
def _astar_kernel(  # type: ignore[no-untyped-def]
    blocked,  # (ny, nx) uint8
    mdx,
    mdy,
    mcost,
    sptr,
    sdx,
    sdy,
    goal: int,  # flat index
    octile: bool,
    g,  # float64[n]
    hf,  # float64[n], heap keys f
    hg,  # float64[n], heap keys g
    parent,  # int64[n]
    pdir,  # int64[n], move index that reached the cell
    status,  # uint8[n]: 0 unseen (other arrays unset), 1 queued, 2 closed
    heap,  # int64[n]
    pos,  # int64[n], slot in the heap while queued
    state,  # int64[2]: heap size, expansions so far
    max_expansions: int,
) -> int:
    ny, nx = blocked.shape
    gx, gy = goal % nx, goal // nx
    size = state[0]
    done = 0
    while size > 0:
        if done >= max_expansions:
            state[0] = size
            state[1] += done
            return RUNNING
        u = heap[0]
        size = heap_pop(hf, hg, heap, pos, size)
        status[u] = 2
        done += 1
        if u == goal:
            state[0] = size
            state[1] += done
            return FOUND
        ux, uy = u % nx, u // nx
        for m in range(mdx.shape[0]):
            vx, vy = ux + mdx[m], uy + mdy[m]
            if vx < 0 or vy < 0 or vx >= nx or vy >= ny or blocked[vy, vx] != 0:
                continue
            ok = True
            for k in range(sptr[m], sptr[m + 1]):
                cx, cy = ux + sdx[k], uy + sdy[k]
                if cx < 0 or cy < 0 or cx >= nx or cy >= ny or blocked[cy, cx] != 0:
                    ok = False
                    break
            if not ok:
                continue
            v = vy * nx + vx
            seen = status[v]
            if seen == 2:
                continue
            ng = g[u] + mcost[m]
            if seen == 0 or ng < g[v] - 1e-9 * (1.0 + ng):
                status[v] = 1
                g[v] = ng
                parent[v] = u
                pdir[v] = m
                ddx, ddy = abs(vx - gx), abs(vy - gy)
                if octile:
                    h = ddx + ddy + (math.sqrt(2.0) - 2.0) * min(ddx, ddy)
                else:
                    h = math.sqrt(ddx * ddx + ddy * ddy)
                fv = ng + h
                size = heap_push(hf, hg, heap, pos, size, v, seen == 0, fv, ng)
            elif ng <= g[v] + 1e-9 * (1.0 + ng) and pdir[u] == m and pdir[v] != m:
                parent[v] = u  # same cost, no turn: prefer it
                pdir[v] = m
    state[0] = size
    state[1] += done
    return EXHAUSTED


class _Search:
    """The arrays of one A* search, and the loop that runs the kernel under a time limit."""

    def __init__(self, blocked: NDArray[np.uint8], table: MoveTable, sources: list[int]) -> None:
        n = blocked.size
        self.blocked, self.table = blocked, table
        # only ``status`` needs zeros (calloc'd lazily); the rest is read once a cell is seen
        self.status = np.zeros(n, dtype=np.uint8)
        self.g, self.hf, self.hg = np.empty(n), np.empty(n), np.empty(n)
        self.parent = np.empty(n, dtype=np.int64)
        self.pdir = np.empty(n, dtype=np.int64)
        self.heap = np.empty(n, dtype=np.int64)
        self.pos = np.empty(n, dtype=np.int64)
        for i, s in enumerate(sources):
            self.g[s], self.hf[i], self.hg[i], self.heap[i], self.pos[s] = 0.0, 0.0, 0.0, s, i
            self.parent[s], self.pdir[s], self.status[s] = -1, -1, 1
        self.state = np.array([len(sources), 0], dtype=np.int64)

    def run(self, goal: int, deadline: float) -> int:
        t = self.table
        while True:
            status = _astar_kernel(
                self.blocked, t.dx, t.dy, t.cost, t.sweep_ptr, t.sweep_dx, t.sweep_dy, goal,
                t.connect == 1, self.g, self.hf, self.hg, self.parent, self.pdir, self.status,
                self.heap, self.pos, self.state, _CHUNK,
            )  # fmt: skip
            if status != RUNNING or time.perf_counter() > deadline:
                return int(status)

    def path(self, start: int, goal: int) -> list[int]:
        cells = [goal]
        while cells[-1] != start:
            cells.append(int(self.parent[cells[-1]]))
        return cells[::-1]


class AStarPlanner:
    """Grid A* on cell centres (JPS for 8 directions); options: ``connect``, ``time_limit_s``."""

    name = "astar"

    def plan(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, options: AStarParams
    ) -> PlanResult:
        t0 = time.perf_counter()
        blocked = grid.occupied()
        nx = blocked.shape[1]
        sx, sy = grid.world_to_cell(start.x, start.y)
        gx, gy = grid.world_to_cell(goal.x, goal.y)
        s, gidx = sy * nx + sx, gy * nx + gx
        limit = options.time_limit_s if options.time_limit_s is not None else math.inf
        directions = len(move_offsets(options.connect))
        if options.connect == 1:
            # 8 directions on a uniform grid: Jump Point Search finds the same optimum faster
            status, cells, cost, expansions = jps_search(blocked, s, gidx, t0 + limit, _CHUNK)
        else:
            table = MoveTable.for_connect(options.connect)
            search = _Search(np.ascontiguousarray(blocked, dtype=np.uint8), table, [s])
            status = search.run(gidx, t0 + limit)
            expansions = int(search.state[1])
            found = status == FOUND
            cells = np.array(search.path(s, gidx) if found else [], dtype=np.int64)
            cost = float(search.g[gidx]) if found else math.inf
        if status == RUNNING:
            raise PlanningTimeout(
                f"A* stopped after {expansions} expansions at the time limit; "
                "raise time_limit_s or use a coarser map"
            )
        if status != FOUND:
            raise NoPath(
                f"no path from cell ({sx}, {sy}) to cell ({gx}, {gy}) with {directions} "
                f"directions after {expansions} expansions: the goal is walled off; "
                "lower inflate_m or check the map"
            )
        r = grid.resolution_m
        pts = np.column_stack(
            (
                grid.origin_xy[0] + (cells % nx + 0.5) * r,
                grid.origin_xy[1] + (cells // nx + 0.5) * r,
            )
        )
        return PlanResult(
            poses=poses_from_points(pts, goal.theta),
            length_m=cost * r,
            planner=self.name,
            stats={
                "expansions": expansions,
                "directions": directions,
                "cost_cells": cost,
                "search": "jps" if options.connect == 1 else "astar",
            },
            time_s=time.perf_counter() - t0,
        )


SPEC = PlannerSpec(
    name=AStarPlanner.name,
    summary="grid A* with 8, 16 or 32 directions (connect 1, 2, 3); optimal on the grid",
    factory=AStarPlanner,
    params=AStarParams,
)
