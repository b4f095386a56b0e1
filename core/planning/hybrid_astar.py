"""Hybrid A* (Dolgov, Thrun, Montemerlo & Diebel 2008): search over (x, y, θ) with arcs.

* States are continuous; the search keeps one per search cell of (x, y, heading bin), the
  cheapest. A search cell is step/√2 wide (at least one map cell), so every step leaves it.
* Primitives: arcs of one step length at five curvatures in [-κ, κ] (κ = 1/turning radius,
  capped so one step turns at most 90° on coarse maps), forward and, if ``reverse``, backward.
  A step is half the turning radius (at least 1.5 map cells): on the warehouse at 0.05 m,
  r = 0.5 m, steps of 1.5 cells over one-cell states flooded a band of near-equal f a metre
  wide (up to 130,000 expansions for one heading pair; 1,228 of the 7,040 pairs of
  ``bench.planners --sweep-only`` ran out of 0.25 s); with 0.25 m steps every pair solves,
  the hardest in ~5,600 expansions. The arcs stay exact, so no narrower gap is passed than
  before; fewer states are tried.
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

import hashlib
import math
import time
from collections import OrderedDict
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from core.errors import NoPath, PlanningTimeout
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.planning import _hybrid_kernel as kernel
from core.planning.astar import AStarPlanner
from core.planning.base import PlannerCapabilities, PlannerSpec, PlanResult, path_length_m
from core.planning.collision import GridChecker
from core.planning.corner_lattice import lower_bound_cells
from core.planning.curves import Segment, curve_length_m, sample_segments
from core.planning.params import MAX_TIME_LIMIT_S, HybridAStarParams

_DEFAULT_TIME_LIMIT_S = MAX_TIME_LIMIT_S
_T = TypeVar("_T", bound=np.generic)
_STEER_FRACTIONS = (-1.0, -0.5, 0.0, 0.5, 1.0)
_FREE_START_HEADINGS = 16
#: a primitive's length: this share of the turning radius, at least this many map cells
_STEP_PER_RADIUS = 0.5
_MIN_STEP_CELLS = 1.5
#: expansions between two looks at the wall clock (~10 ms of search)
_CHUNK = 2_000
#: the 2-D heuristics kept (per inflated map and goal cell); one per console map and station
_HEURISTIC_CACHE_SIZE = 16
_heuristic_cache: OrderedDict[tuple[bytes, tuple[int, int], float, int], NDArray[np.float64]] = (
    OrderedDict()
)


def holonomic_heuristic_m(
    blocked: NDArray[np.uint8], resolution_m: float, goal_cell: int
) -> tuple[NDArray[np.float64], bool]:
    """A lower bound (m) of the free-space path length from each cell to the goal's cell, and
    whether it came from the cache.

    :func:`core.planning.corner_lattice.lower_bound_cells`: a Dijkstra on the grid's corners,
    so the bound holds for curves that hug the corners of blocked cells too (proof there); inf
    where the goal's region is not reached. Computed once per map and goal cell (Nav2 Smac
    caches its obstacle heuristic the same way): the key is a digest of the blocked cells, so
    a changed map or goal cell builds it again.
    """
    key = (
        hashlib.blake2b(blocked.tobytes(), digest_size=16).digest(),
        blocked.shape,
        resolution_m,
        goal_cell,
    )
    hit = _heuristic_cache.get(key)
    if hit is not None:
        _heuristic_cache.move_to_end(key)
        return hit, True
    h = lower_bound_cells(blocked, goal_cell) * resolution_m
    h.setflags(write=False)
    _heuristic_cache[key] = h
    if len(_heuristic_cache) > _HEURISTIC_CACHE_SIZE:
        _heuristic_cache.popitem(last=False)
    return h, False


class HybridAStarPlanner:
    """Hybrid A* on the inflated grid (see the module docstring)."""

    name = "hybrid_astar"

    def plan(
        self, grid: OccupancyGrid, start: Pose, goal: Pose, options: HybridAStarParams
    ) -> PlanResult:
        return _Search(grid, goal, options).run(start)


def _doubled(a: NDArray[_T]) -> NDArray[_T]:
    return np.concatenate((a, np.empty_like(a)))


class _State:
    """The kernel's state arrays (:mod:`core.planning._hybrid_kernel`), grown on demand."""

    def __init__(self, nodes: int = 4096, table: int = 1 << 14) -> None:
        self.nf, self.seg = np.empty((nodes, 5)), np.empty((nodes, 2))
        self.ni = np.empty((nodes, 2), dtype=np.int64)
        self.hf, self.hg = np.empty(nodes), np.empty(nodes)
        self.hn, self.pos = np.empty(nodes, dtype=np.int64), np.empty(nodes, dtype=np.int64)
        self.keys = np.full(table, -1, dtype=np.int64)
        self.best = np.empty(table, dtype=np.int64)
        self.closed = np.zeros(table, dtype=np.uint8)
        self.ctr = np.zeros(6, dtype=np.int64)
        self.shot = np.zeros((3, 2))

    def grow(self, room: int) -> None:
        """Double what lacks ``room`` more nodes (the table stays at most half full)."""
        if 2 * (self.ctr[kernel.ENTRIES] + room) > len(self.keys):
            self.keys, self.best, self.closed = kernel.rehash(self.keys, self.best, self.closed)
        if self.ctr[kernel.NODES] + room > len(self.nf):
            self.nf, self.seg, self.hf, self.hg = (
                _doubled(self.nf),
                _doubled(self.seg),
                _doubled(self.hf),
                _doubled(self.hg),
            )
            self.ni, self.hn, self.pos = _doubled(self.ni), _doubled(self.hn), _doubled(self.pos)


class _Search:
    """One search: the kernel's inputs, its state arrays and the loop under the time limit."""

    def __init__(self, grid: OccupancyGrid, goal: Pose, opts: HybridAStarParams) -> None:
        self.t0 = time.perf_counter()
        self.grid, self.goal, self.opts = grid, goal, opts
        self.checker = GridChecker(grid)
        self.blocked = self.checker.blocked
        self.r = opts.turning_radius_m
        self.cell = grid.resolution_m
        self.step = max(_MIN_STEP_CELLS * self.cell, _STEP_PER_RADIUS * self.r)
        self.key_res = max(self.cell, self.step / math.sqrt(2.0))
        kappa = min(1.0 / self.r, 0.5 * math.pi / self.step)
        self.deadline = self.t0 + (opts.time_limit_s or _DEFAULT_TIME_LIMIT_S)
        free_cells = int(self.blocked.size - np.count_nonzero(self.blocked))
        self.max_expansions = int(opts.iterations or 8 * free_cells)
        gx, gy = grid.world_to_cell(goal.x, goal.y)
        self.h2d, self.cached = holonomic_heuristic_m(
            self.blocked, self.cell, gy * grid.shape[1] + gx
        )
        rows = []
        for d in (1, -1) if opts.reverse else (1,):
            for frac in _STEER_FRACTIONS:
                cost = self.step * (1.0 + opts.steer_penalty * abs(frac))
                rows.append((d, frac * kappa, cost * (opts.reverse_penalty if d < 0 else 1.0)))
        self.prims = np.array(rows, dtype=np.float64)
        self.goal_arr = np.array([goal.x, goal.y, goal.theta])
        self.origin = (float(grid.origin_xy[0]), float(grid.origin_xy[1]))
        self.scratch = kernel.scratch()

    def _roots(self, start: Pose) -> _State:
        headings = (
            [start.theta]
            if math.isfinite(start.theta)
            else [2 * math.pi * k / _FREE_START_HEADINGS for k in range(_FREE_START_HEADINGS)]
        )
        st = _State()
        ox, oy = self.origin
        for n, th in enumerate(headings):
            h = kernel.heuristic(
                self.h2d, ox, oy, self.cell, start.x, start.y, th, self.goal_arr, self.r,
                self.opts.reverse, *self.scratch,
            )  # fmt: skip
            st.nf[n] = (start.x, start.y, th, 0.0, h)
            st.ni[n] = (-1, 0)
            st.hf[n], st.hg[n] = self.opts.heuristic_weight * h, 0.0
            st.hn[n], st.pos[n] = n, n  # equal g: any order of the roots is a heap
        st.ctr[kernel.NODES] = st.ctr[kernel.QUEUED] = len(headings)
        return st

    def _search(self, st: _State) -> int:
        """Run the kernel to its end, growing its arrays; returns its status."""
        o, (ox, oy) = self.opts, self.origin
        while True:
            status = int(kernel.search(
                self.blocked, ox, oy, self.cell, self.h2d, self.goal_arr, self.prims, self.step,
                self.r, o.reverse, self.key_res, o.heading_bins, o.heuristic_weight,
                o.switch_penalty_m, self.max_expansions, _CHUNK, st.nf, st.ni, st.seg, st.hf,
                st.hg, st.hn, st.pos, st.keys, st.best, st.closed, st.ctr, st.shot,
                *self.scratch,
            ))  # fmt: skip
            if status == kernel.GROW:
                st.grow(len(self.prims))
            elif status != kernel.RUNNING:
                return status
            elif time.perf_counter() > self.deadline:
                return kernel.BUDGET

    def _poses(self, root: Pose, pieces: list[Segment]) -> NDArray[np.float64]:
        """The path's samples, whose chords are as free as its arcs (checked exactly)."""
        poses = sample_segments(
            root, pieces, min(0.25 * self.r, self.cell), self.checker.chords_free
        )
        poses[-1, :2] = self.goal.x, self.goal.y  # the shot ends there up to rounding
        if math.isfinite(self.goal.theta):
            poses[-1, 2] = self.goal.theta
        if not self.checker.polyline_free(poses):  # the arcs were checked exactly: a bug
            raise NoPath(
                "Hybrid A* found arcs clear of every blocked cell but their samples touch "
                "one; report this problem (map, start, goal) as a bug"
            )
        return poses

    def run(self, start: Pose) -> PlanResult:
        o = self.opts
        st = self._roots(start)
        status = self._search(st)
        ctr, ni, nf, seg, shot = st.ctr, st.ni, st.nf, st.seg, st.shot
        expansions = int(min(ctr[kernel.EXPANSIONS], self.max_expansions))
        if status == kernel.BUDGET:
            raise PlanningTimeout(
                f"Hybrid A* stopped after {expansions} expansions at its budget; raise "
                "time_limit_s or iterations, or lower turning_radius_m"
            )
        if status != kernel.FOUND:
            raise NoPath(
                f"no drivable path with turning radius {self.r:g} m after {expansions} expansions"
                + ("" if o.reverse else "; allow reverse or lower turning_radius_m")
            )
        chain = [int(ctr[kernel.END])]
        while ni[chain[-1], 0] >= 0:
            chain.append(int(ni[chain[-1], 0]))
        chain.reverse()
        root = Pose(*(float(v) for v in nf[chain[0], :3]))
        pieces: list[Segment] = [(float(seg[j, 0]), float(seg[j, 1])) for j in chain[1:]]
        pieces += [(float(a), float(b)) for a, b in shot if b != 0.0]
        poses = self._poses(root, pieces)
        return PlanResult(
            poses=poses,
            length_m=path_length_m(poses),
            planner=HybridAStarPlanner.name,
            stats={
                "expansions": expansions,
                "nodes": int(ctr[kernel.NODES]),
                "analytic_tries": int(ctr[kernel.TRIES]),
                "curve_length_m": curve_length_m(pieces),
                "reverse_m": float(sum(-s for _, s in pieces if s < 0)),
                "segments": len(pieces),
                "heuristic_cached": self.cached,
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
