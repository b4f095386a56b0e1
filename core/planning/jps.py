"""Jump Point Search (Harabor & Grastien 2011; no-corner-cutting rules and the pruning of
intermediate jump points as in their 2014 "Improving Jump Point Search"): A* for 8 directions
on a uniform grid, same optimum, far fewer queue operations.

Of all optimal paths it keeps the *diagonal-first* ones, so a search never needs to queue a
cell unless a turn might be required there (a jump point):

* a straight step east into cell n makes n a jump point when the cell above (below) the
  previous cell is blocked and the cell above (below) n is free (a *forced* neighbour): the
  free region there cannot be entered diagonally from the row behind;
* a diagonal step needs both side cells free (no corner cutting) and so never forces
  anything; its successors are the next diagonal step and straight scans along its two
  components;
* successors of a cell reached straight: the same direction plus, for each forced side, that
  side and the diagonal toward it.

Intermediate pruning (2014): a cell on a diagonal ray is never queued itself. Expanding a cell
walks the whole ray and queues the jump points its straight scans find, each with an L-shaped
edge (diagonal first, then straight) from the expanded cell; so every queued cell except the
goal is reached straight, and the direction that reached it follows from its parent.

Queue: a radix heap (:mod:`core.planning._radix`, each bucket keeping its least key) on f in
fixed point, without decrease-key: an improved cell is queued again and its stale entry
skipped, because the cell is closed by the time that entry comes out. The search state of a
cell (seen, closed) lives in spare bits of its grid byte, which the scan that reaches the cell
has just read, so the check costs no memory access of its own; g and parent are read only
for cells already queued.

The search runs on a copy of the grid with a blocked border, so scans need no bounds checks
(and 8 bytes of slack either side for the east and west scans' 8-byte loads),
and indexes it with unsigned integers, so numba adds no fix-up for negative indices. The
kernels are inlined into one loop and compiled without reference counting
(:mod:`core.planning._jit`).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning._jit import INLINE, KERNEL, ctlz, cttz, load8
from core.planning._radix import (
    LAST,
    USED,
    Queue,
    grow_radix,
    new_radix,
    radix_pop,
    radix_push,
)

RUNNING, FOUND, EXHAUSTED, GROW = 0, 1, 2, 3
Grid = NDArray[np.uint8]
Ids = NDArray[np.int64]
Floats = NDArray[np.float64]
#: bits of a padded-grid byte: the cell is blocked; it has a g (and a parent); it is closed;
#: a straight step east / west / north / south into it makes it a jump point (a forced
#: neighbour: blocked beside the previous cell, free beside this one; the goal has all four)
BLOCKED, SEEN, CLOSED, FORCED_E, FORCED_W, FORCED_N, FORCED_S = 1, 2, 4, 8, 16, 32, 64

SQRT2 = math.sqrt(2.0)
_XY_BITS = 29  # payload: x | y << 29 | direction code << 58
_XY_MASK = (1 << _XY_BITS) - 1
_START = 4  # direction code (dx + 1) * 3 + (dy + 1) of "no direction"


def key_scale(nx: int, ny: int) -> float:
    """Fixed-point scale of f in the queue key: 2**22, or less where keys would pass 2**62.

    Any queued f is at most √2 · (cells + 2 (nx + ny)) (an optimal g, one jump, a heuristic).
    Rounding is monotone, so keys never invert two f values, and distinct path costs
    a + b·√2 on a grid of up to millions of cells differ by far more than 2**-22, so they are
    never merged: only float noise on equal costs is, which is what we want.
    """
    f_max = SQRT2 * (nx * ny + 2 * (nx + ny)) + 2.0
    return float(2.0 ** min(22, 61 - math.ceil(math.log2(f_max))))


@njit(cache=True)
def _prepare(blocked: NDArray[np.bool_], pad: NDArray[np.uint8], grid: NDArray[np.uint8]) -> None:
    """Fill ``pad`` with ``blocked`` plus a blocked border, then ``grid`` (same shape) with its
    BLOCKED and FORCED_* bits.

    Row by row into a separate array, so the compiler vectorises both loops (about 0.1 ms for
    a million cells); the scans then test one byte per step."""
    ny, nx = blocked.shape
    pad[0, :] = BLOCKED
    pad[ny + 1, :] = BLOCKED
    grid[0, :] = BLOCKED
    grid[ny + 1, :] = BLOCKED
    for y in range(ny):
        row, src = pad[y + 1], blocked[y]
        row[0] = row[nx + 1] = BLOCKED
        for x in range(nx):
            row[x + 1] = src[x]
    for y in range(1, ny + 1):
        up, row, dn, out = pad[y + 1], pad[y], pad[y - 1], grid[y]
        out[0] = out[nx + 1] = BLOCKED
        for x in range(1, nx + 1):
            e = (up[x - 1] & ~up[x]) | (dn[x - 1] & ~dn[x])
            wst = (up[x + 1] & ~up[x]) | (dn[x + 1] & ~dn[x])
            n = (dn[x + 1] & ~row[x + 1]) | (dn[x - 1] & ~row[x - 1])
            sth = (up[x + 1] & ~row[x + 1]) | (up[x - 1] & ~row[x - 1])
            out[x] = row[x] | ((e & 1) << 3) | ((wst & 1) << 4) | ((n & 1) << 5) | ((sth & 1) << 6)


@njit(**INLINE)
def _straight(grid: Grid, c: int, d: int, stop: int) -> int:
    """Steps from flat cell ``c`` along offset ``d`` to the next jump point (a cell with the
    ``stop`` bit: FORCED_* of this direction, which the goal has too), or 0 if a blocked cell
    comes first.

    East and west read eight cells at a time (one unaligned load; the nearest flagged byte is
    the lowest set one going east, the highest going west): a scan then ends without the
    mispredicted loop exit of a cell-by-cell walk. About 10 % off the search on the 1000²
    random map; the same for north and south through a transposed copy was not worth its
    transposition (built per search)."""
    uc, ud = np.uint64(c), np.uint64(d)  # unsigned: no negative-index fix-up
    mask = stop | BLOCKED
    if d == 1 or d == -1:
        bytes_mask = np.uint64(mask) * np.uint64(0x0101010101010101)
        k = 0
        if d == 1:
            while True:
                hits = load8(grid, uc + np.uint64(1)) & bytes_mask
                if hits != 0:
                    j = int(cttz(hits)) >> 3
                    return 0 if grid[uc + np.uint64(j + 1)] & BLOCKED else k + j + 1
                uc += np.uint64(8)
                k += 8
        while True:
            hits = load8(grid, uc - np.uint64(8)) & bytes_mask
            if hits != 0:
                j = int(ctlz(hits)) >> 3
                return 0 if grid[uc - np.uint64(j + 1)] & BLOCKED else k + j + 1
            uc -= np.uint64(8)
            k += 8
    k = 0
    while True:
        uc += ud
        k += 1
        f = grid[uc]
        if f & mask:
            return 0 if f & BLOCKED else k


@njit(**INLINE)
def _relax(
    grid: Grid,
    gval: Floats,
    parent: Ids,
    q: Queue,
    gx: int,
    gy: int,
    scale: float,
    u: int,
    v: int,
    vx: int,
    vy: int,
    ng: float,
    code: int,
) -> None:
    """Queue cell v = (vx, vy) with cost ``ng`` from u, reached in direction ``code``, unless
    it is closed or already as cheap."""
    iv = np.uint64(v)  # unsigned indices: no negative-index fix-up
    st = grid[iv]  # just read by the scan that found v: in cache
    if st & CLOSED:
        return
    if st & SEEN:
        if ng >= gval[iv] - 1e-9 * (1.0 + ng):
            return
    else:
        grid[iv] = st | SEEN
    gval[iv] = ng
    parent[iv] = u
    hx, hy = abs(vx - gx), abs(vy - gy)
    h = max(hx, hy) + (SQRT2 - 1.0) * min(hx, hy)  # octile distance to the goal
    radix_push(q, int((ng + h) * scale + 0.5), vx | (vy << _XY_BITS) | (code << 58), ng)


@njit(**INLINE)
def _ray(
    grid: Grid,
    gval: Floats,
    parent: Ids,
    q: Queue,
    w: int,
    goal: int,
    gx: int,
    gy: int,
    scale: float,
    u: int,
    ux: int,
    uy: int,
    g: float,
    dx: int,
    dy: int,
) -> None:
    """Walk the diagonal ray (dx, dy) from u, queueing what its straight scans find."""
    ox, oy = dx, dy * w
    stop_x, stop_y = FORCED_E if dx > 0 else FORCED_W, FORCED_N if dy > 0 else FORCED_S
    code_x, code_y = (dx + 1) * 3 + 1, 3 + dy + 1
    c, x, y, k = u, ux, uy, 0
    while True:
        if (grid[np.uint64(c + ox)] | grid[np.uint64(c + oy)]) & BLOCKED:  # no corner cutting
            return
        c += ox + oy
        x += dx
        y += dy
        k += 1
        if grid[np.uint64(c)] & BLOCKED:
            return
        gk = g + k * SQRT2
        if c == goal:
            _relax(grid, gval, parent, q, gx, gy, scale, u, c, x, y, gk, (dx + 1) * 3 + dy + 1)
            return
        m = _straight(grid, c, ox, stop_x)
        if m:
            _relax(
                grid, gval, parent, q, gx, gy, scale, u, c + m * ox, x + m * dx, y, gk + m, code_x
            )
        m = _straight(grid, c, oy, stop_y)
        if m:
            _relax(
                grid, gval, parent, q, gx, gy, scale, u, c + m * oy, x, y + m * dy, gk + m, code_y
            )


@njit(**INLINE)
def _scan(
    grid: Grid,
    gval: Floats,
    parent: Ids,
    q: Queue,
    w: int,
    gx: int,
    gy: int,
    scale: float,
    u: int,
    ux: int,
    uy: int,
    g: float,
    dx: int,
    dy: int,
) -> None:
    """The straight scan (dx, dy) from u, queueing the jump point it finds."""
    d = dx + dy * w
    if dx != 0:
        stop = FORCED_E if dx > 0 else FORCED_W
    else:
        stop = FORCED_N if dy > 0 else FORCED_S
    m = _straight(grid, u, d, stop)
    if m:
        vx, vy, code = ux + m * dx, uy + m * dy, (dx + 1) * 3 + dy + 1
        _relax(grid, gval, parent, q, gx, gy, scale, u, u + m * d, vx, vy, g + m, code)


@njit(**KERNEL)
def _jps_kernel(
    grid: Grid,
    gval: Floats,
    parent: Ids,
    q: Queue,
    w: int,
    goal: int,
    scale: float,
    state: Ids,
    max_expansions: int,
) -> int:
    """Run JPS from the queued cells toward ``goal`` (flat index into the padded, flattened
    grid of row width ``w``); resumable. ``state`` = [expansions so far].

    Returns GROW when the queue might overflow during the next expansion."""
    rq = q[4]
    gx, gy = goal % w, goal // w
    reserve = 8 * (w + grid.shape[0] // w) + 16  # pushes one expansion can make
    capacity = q[0].shape[0]
    done = 0
    while True:
        if done >= max_expansions or rq[USED] + reserve > capacity:
            state[0] += done
            return RUNNING if done >= max_expansions else GROW
        pl, g = radix_pop(q)
        if pl < 0:
            break
        ux, uy, code = pl & _XY_MASK, (pl >> _XY_BITS) & _XY_MASK, pl >> 58
        u = uy * w + ux
        st = grid[np.uint64(u)]
        if st & CLOSED:  # a stale entry: the cell was closed at a lower cost
            continue
        grid[np.uint64(u)] = st | CLOSED
        done += 1
        if u == goal:
            state[0] += done
            return FOUND
        ax, ay = code // 3 - 1, code % 3 - 1
        if ax == 0 and ay == 0:  # a start: every direction
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                _scan(grid, gval, parent, q, w, gx, gy, scale, u, ux, uy, g, dx, dy)
            for dx, dy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                _ray(grid, gval, parent, q, w, goal, gx, gy, scale, u, ux, uy, g, dx, dy)
        elif ax != 0 and ay != 0:  # reached diagonally (only the goal, kept for completeness)
            _ray(grid, gval, parent, q, w, goal, gx, gy, scale, u, ux, uy, g, ax, ay)
            for dx, dy in ((ax, 0), (0, ay)):
                _scan(grid, gval, parent, q, w, gx, gy, scale, u, ux, uy, g, dx, dy)
        else:
            _scan(grid, gval, parent, q, w, gx, gy, scale, u, ux, uy, g, ax, ay)
            back = ax + ay * w
            for side in (-1, 1):
                sx, sy = (0, side) if ax != 0 else (side, 0)
                p = sx + sy * w
                # a forced neighbour: blocked beside the previous cell, free beside this one
                if (grid[np.uint64(u - back + p)] & BLOCKED) > (grid[np.uint64(u + p)] & BLOCKED):
                    _scan(grid, gval, parent, q, w, gx, gy, scale, u, ux, uy, g, sx, sy)
                    ddx, ddy = ax + sx, ay + sy
                    _ray(grid, gval, parent, q, w, goal, gx, gy, scale, u, ux, uy, g, ddx, ddy)
    state[0] += done
    return EXHAUSTED


@njit(cache=True)
def _trace(parent: Ids, start: int, goal: int, w: int, nx: int) -> Ids:
    """Flat indices (unpadded, row width ``nx``) of every cell from start to goal: each edge
    runs diagonally for min(|dx|, |dy|) steps, then straight."""
    count = 1
    c = goal
    while c != start:
        p = parent[c]
        count += max(abs(c % w - p % w), abs(c // w - p // w))
        c = p
    out = np.empty(count, dtype=np.int64)
    i = count - 1
    c = goal
    while True:
        cx, cy = c % w, c // w
        out[i] = (cy - 1) * nx + cx - 1
        if c == start:
            return out
        p = parent[c]
        px, py = p % w, p // w
        ddx, ddy = px - cx, py - cy  # walking back toward the parent
        sx, sy = (ddx > 0) - (ddx < 0), (ddy > 0) - (ddy < 0)
        straight = abs(abs(ddx) - abs(ddy))
        for k in range(1, max(abs(ddx), abs(ddy)) + 1):
            if k <= straight:  # the straight leg comes last from the parent, first from here
                if abs(ddx) > abs(ddy):
                    cx += sx
                else:
                    cy += sy
            else:
                cx += sx
                cy += sy
            i -= 1
            out[i] = (cy - 1) * nx + cx - 1
        c = p


def jps_search(
    blocked: NDArray[np.bool_] | NDArray[np.uint8],
    start: int,
    goal: int,
    deadline: float,
    chunk: int,
    queue_capacity: int | None = None,
) -> tuple[int, Ids, float, int]:
    """(status, every cell start..goal, cost in cells, expansions); flat indices into
    ``blocked`` (row-major, nonzero = blocked). Returns RUNNING when the wall clock passed
    ``deadline``; the wall clock is read every ``chunk`` expansions. ``queue_capacity``: the
    queue's first size (it doubles as needed; default: a few expansions' worth)."""
    ny, nx = blocked.shape
    if max(nx, ny) + 2 > _XY_MASK:
        raise ValueError(f"grid {nx} x {ny} too large for JPS (at most {_XY_MASK - 2} a side)")
    w = nx + 2
    n = (ny + 2) * w
    # 8 blocked bytes either side: the 8-byte loads of the east and west scans stay inside
    buf = np.empty(n + 16, dtype=np.uint8)
    buf[:8] = buf[-8:] = BLOCKED
    grid = buf[8 : 8 + n]
    shape = (ny + 2, w)
    _prepare(np.asarray(blocked, dtype=np.bool_), np.empty(shape, np.uint8), grid.reshape(shape))
    s = (start // nx + 1) * w + start % nx + 1
    t = (goal // nx + 1) * w + goal % nx + 1
    grid[t] |= FORCED_E | FORCED_W | FORCED_N | FORCED_S  # every straight scan stops there
    # g and parent are valid only where the grid byte says SEEN, so neither needs clearing
    gval = np.empty(n)
    parent = np.empty(n, dtype=np.int32 if n < 2**31 else np.int64)
    default = 16 * (w + ny + 2) + 4096  # two expansions' worth of pushes, and more
    q = new_radix(default if queue_capacity is None else max(1, queue_capacity))
    grid[s] |= SEEN
    gval[s], parent[s] = 0.0, -1
    scale = key_scale(nx, ny)
    rq = q[4]
    rq[LAST] = int(_octile(s % w, s // w, t % w, t // w) * scale)  # f of the start
    radix_push(q, int(rq[LAST]), (s % w) | ((s // w) << _XY_BITS) | (_START << 58), 0.0)
    state = np.zeros(1, dtype=np.int64)
    while True:
        result = _jps_kernel(grid, gval, parent, q, w, t, scale, state, chunk)
        if result == GROW:
            q = grow_radix(q)
            continue
        if result != RUNNING or time.perf_counter() > deadline:
            break
    if result != FOUND:
        return int(result), np.zeros(0, dtype=np.int64), math.inf, int(state[0])
    cells = _trace(parent, s, t, w, nx)
    return FOUND, cells, float(gval[t]), int(state[0])


def _octile(x0: int, y0: int, x1: int, y1: int) -> float:
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)
