"""Jump Point Search (Harabor & Grastien 2011; no-corner-cutting rules as in their 2014
"Improving Jump Point Search"): A* for 8 directions on a uniform grid, same optimum, far fewer
queue operations.

Of all optimal paths it keeps the *diagonal-first* ones, so a search never needs to queue a
cell unless a turn might be required there (a jump point):

* a straight step east into cell n makes n a jump point when the cell above (below) the
  previous cell is blocked and the cell above (below) n is free (a *forced* neighbour): the
  free region there cannot be entered diagonally from the row behind;
* a diagonal step needs both side cells free (no corner cutting) and so never forces
  anything; it stops at a cell whose straight scans along its two components find a jump
  point;
* successors: after a diagonal move its diagonal and both components; after a straight move
  the same direction plus, for each forced side, that side and the diagonal toward it.

Each jump is a straight or a diagonal line, so the path expands to cell centres exactly.
The search runs on a copy of the grid with a blocked border, so scans need no bounds checks.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning._heap import heap_pop, heap_push

RUNNING, FOUND, EXHAUSTED = 0, 1, 2
Grid = NDArray[np.uint8]


@njit(cache=True)
def _free(blocked: Grid, x: int, y: int) -> bool:
    return blocked[y, x] == 0  # the padded border keeps (x, y) on the array


@njit(cache=True)
def _forced(blocked: Grid, x: int, y: int, dx: int, dy: int, side: int) -> bool:
    """After a straight step (dx, dy) into (x, y): is the neighbour on ``side`` (±1) forced?"""
    if dx != 0:
        return not _free(blocked, x - dx, y + side) and _free(blocked, x, y + side)
    return not _free(blocked, x + side, y - dy) and _free(blocked, x + side, y)


@njit(cache=True)
def _jump_straight(blocked: Grid, x: int, y: int, dx: int, dy: int, gx: int, gy: int) -> int:
    """Steps to the next jump point along (dx, dy), or 0 if the scan hits a wall."""
    steps = 0
    while True:
        x += dx
        y += dy
        steps += 1
        if not _free(blocked, x, y):
            return 0
        if (x == gx and y == gy) or _forced(blocked, x, y, dx, dy, 1):
            return steps
        if _forced(blocked, x, y, dx, dy, -1):
            return steps


@njit(cache=True)
def _jump_diagonal(blocked: Grid, x: int, y: int, dx: int, dy: int, gx: int, gy: int) -> int:
    """Diagonal steps to the next jump point, or 0."""
    steps = 0
    while True:
        if not (_free(blocked, x + dx, y) and _free(blocked, x, y + dy)):
            return 0
        x += dx
        y += dy
        steps += 1
        if not _free(blocked, x, y):
            return 0
        if x == gx and y == gy:
            return steps
        if _jump_straight(blocked, x, y, dx, 0, gx, gy) or _jump_straight(
            blocked, x, y, 0, dy, gx, gy
        ):
            return steps


@njit(cache=True)
def _jps_kernel(
    blocked: Grid,
    goal: int,
    g: NDArray[np.float64],
    hf: NDArray[np.float64],
    hg: NDArray[np.float64],
    parent: NDArray[np.int64],
    pdx: NDArray[np.int64],
    pdy: NDArray[np.int64],
    status: NDArray[np.uint8],
    heap: NDArray[np.int64],
    pos: NDArray[np.int64],
    state: NDArray[np.int64],
    max_expansions: int,
) -> int:
    """Run JPS from the queued cells toward ``goal`` (flat index in the padded grid); resumable.

    ``status`` 0 = unseen (other arrays unset), 1 = queued, 2 = closed; ``pdx``/``pdy`` are
    the direction that reached a cell, (0, 0) for a start."""
    nx = blocked.shape[1]
    gx, gy = goal % nx, goal // nx
    sqrt2 = math.sqrt(2.0)
    dirs = np.empty((8, 2), dtype=np.int64)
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
        ax, ay = pdx[u], pdy[u]
        n = 0
        if ax == 0 and ay == 0:  # a start: every direction
            for ddx in (-1, 0, 1):
                for ddy in (-1, 0, 1):
                    if ddx != 0 or ddy != 0:
                        dirs[n, 0], dirs[n, 1] = ddx, ddy
                        n += 1
        elif ax != 0 and ay != 0:
            dirs[0, 0], dirs[0, 1] = ax, ay
            dirs[1, 0], dirs[1, 1] = ax, 0
            dirs[2, 0], dirs[2, 1] = 0, ay
            n = 3
        else:
            dirs[0, 0], dirs[0, 1] = ax, ay
            n = 1
            for side in (-1, 1):
                if _forced(blocked, ux, uy, ax, ay, side):
                    sx, sy = (0, side) if ax != 0 else (side, 0)
                    dirs[n, 0], dirs[n, 1] = sx, sy
                    dirs[n + 1, 0], dirs[n + 1, 1] = ax + sx, ay + sy
                    n += 2
        for k in range(n):
            ddx, ddy = dirs[k, 0], dirs[k, 1]
            if ddx != 0 and ddy != 0:
                steps = _jump_diagonal(blocked, ux, uy, ddx, ddy, gx, gy)
                cost = steps * sqrt2
            else:
                steps = _jump_straight(blocked, ux, uy, ddx, ddy, gx, gy)
                cost = float(steps)
            if steps == 0:
                continue
            vx, vy = ux + steps * ddx, uy + steps * ddy
            v = vy * nx + vx
            seen = status[v]
            if seen == 2:
                continue
            ng = g[u] + cost
            if seen == 0 or ng < g[v] - 1e-9 * (1.0 + ng):
                status[v] = 1
                g[v] = ng
                parent[v] = u
                pdx[v], pdy[v] = ddx, ddy
                hx, hy = abs(vx - gx), abs(vy - gy)
                fv = ng + hx + hy + (sqrt2 - 2.0) * min(hx, hy)
                size = heap_push(hf, hg, heap, pos, size, v, seen == 0, fv, ng)
    state[0] = size
    state[1] += done
    return EXHAUSTED


def jps_search(
    blocked: NDArray[np.uint8], start: int, goal: int, deadline: float, chunk: int
) -> tuple[int, list[int], float, int]:
    """(status, jump-point cells start..goal, cost in cells, expansions); flat indices into
    ``blocked``. Returns RUNNING when the wall clock passed ``deadline``."""
    ny, nx = blocked.shape
    padded = np.ones((ny + 2, nx + 2), dtype=np.uint8)
    padded[1:-1, 1:-1] = blocked
    w = nx + 2

    def to_padded(c: int) -> int:
        return (c // nx + 1) * w + c % nx + 1

    n = padded.size
    status = np.zeros(n, dtype=np.uint8)
    g, hf, hg = np.empty(n), np.empty(n), np.empty(n)
    parent = np.empty(n, dtype=np.int64)
    pdx, pdy = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    heap, pos = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    s, t = to_padded(start), to_padded(goal)
    g[s] = hf[0] = hg[0] = 0.0
    parent[s], pdx[s], pdy[s], status[s], heap[0], pos[s] = -1, 0, 0, 1, s, 0
    state = np.array([1, 0], dtype=np.int64)
    while True:
        result = _jps_kernel(
            padded, t, g, hf, hg, parent, pdx, pdy, status, heap, pos, state, chunk
        )
        if result != RUNNING or time.perf_counter() > deadline:
            break
    if result != FOUND:
        return int(result), [], math.inf, int(state[1])
    cells = [t]
    while cells[-1] != s:
        cells.append(int(parent[cells[-1]]))
    jumps = [(c // w - 1) * nx + c % w - 1 for c in reversed(cells)]
    return FOUND, jumps, float(g[t]), int(state[1])


def expand_jumps(jump_cells: list[int], nx: int) -> NDArray[np.int64]:
    """Flat indices of every cell along the straight / diagonal lines between jump points."""
    out = [jump_cells[0]]
    for a, b in zip(jump_cells[:-1], jump_cells[1:], strict=True):
        ax, ay, bx, by = a % nx, a // nx, b % nx, b // nx
        steps = max(abs(bx - ax), abs(by - ay))
        sx, sy = np.sign(bx - ax), np.sign(by - ay)
        out.extend((ay + k * sy) * nx + ax + k * sx for k in range(1, steps + 1))
    return np.array(out, dtype=np.int64)
