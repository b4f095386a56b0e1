"""The straight-edge RRT / RRT* loop compiled with numba (the algorithm is described in
:mod:`core.planning.rrt`; this is the same loop on flat arrays, resumable in chunks).

Tree: ``xs, ys, cost, parent`` per node, children as singly linked lists (``child``,
``sibling``); near-neighbour buckets of side ``cell`` as linked lists (``head``, ``nxt``).
Random numbers come in from the caller's seeded generator, four per iteration, a chunk at
a time.
``state``: [nodes, iterations done, goal node (-1 = none yet), edge checks, iteration of the
first path]; ``first_cost[0]``: that path's length.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning.collision import _segment_free

F = NDArray[np.float64]
I = NDArray[np.int64]


@njit(cache=True)
def _bucket(x: float, y: float, cell: float, nbx: int, nby: int) -> int:
    bx = min(max(int(x / cell), 0), nbx - 1)
    by = min(max(int(y / cell), 0), nby - 1)
    return by * nbx + bx


@njit(cache=True)
def _nearest(
    xs: F, ys: F, head: I, nxt: I, cell: float, nbx: int, nby: int, ox: float, oy: float,
    x: float, y: float,
) -> int:  # fmt: skip
    kx = min(max(int((x - ox) / cell), 0), nbx - 1)
    ky = min(max(int((y - oy) / cell), 0), nby - 1)
    best, best_d2 = -1, math.inf
    ring = 0
    while True:
        for by in range(ky - ring, ky + ring + 1):
            if by < 0 or by >= nby:
                continue
            edge_row = by == ky - ring or by == ky + ring
            step = 1 if edge_row else 2 * ring
            bx = kx - ring
            while bx <= kx + ring:
                if 0 <= bx < nbx:
                    i = head[by * nbx + bx]
                    while i >= 0:
                        d2 = (xs[i] - x) ** 2 + (ys[i] - y) ** 2
                        if d2 < best_d2:
                            best, best_d2 = i, d2
                        i = nxt[i]
                bx += step
        # nodes beyond this ring lie at least ring · cell away
        if best >= 0 and best_d2 <= (ring * cell) ** 2:
            return best
        if ring > nbx + nby:
            return best
        ring += 1


@njit(cache=True)
def near_set(
    xs: F, ys: F, head: I, nxt: I, cell: float, nbx: int, nby: int, ox: float, oy: float,
    x: float, y: float, r: float, nearest: int, near: I,
) -> int:  # fmt: skip
    """Write into ``near`` every node within ``r`` of (x, y), then ``nearest``; the count."""
    cnt = 0
    r2 = r * r
    b0x = min(max(int((x - r - ox) / cell), 0), nbx - 1)
    b1x = min(max(int((x + r - ox) / cell), 0), nbx - 1)
    b0y = min(max(int((y - r - oy) / cell), 0), nby - 1)
    b1y = min(max(int((y + r - oy) / cell), 0), nby - 1)
    for by in range(b0y, b1y + 1):
        for bx in range(b0x, b1x + 1):
            i = head[by * nbx + bx]
            while i >= 0:
                if (xs[i] - x) ** 2 + (ys[i] - y) ** 2 <= r2 and i != nearest:
                    near[cnt] = i
                    cnt += 1
                i = nxt[i]
    near[cnt] = nearest
    return cnt + 1


@njit(cache=True)
def _add(
    i: int, x: float, y: float, p: int, c: float, xs: F, ys: F, cost: F, parent: I,
    child: I, sibling: I, head: I, nxt: I, cell: float, nbx: int, nby: int, bx0: float,
    by0: float,
) -> None:  # fmt: skip
    xs[i], ys[i], cost[i], parent[i] = x, y, c, p
    child[i] = -1
    sibling[i] = child[p] if p >= 0 else -1
    if p >= 0:
        child[p] = i
    b = _bucket(x - bx0, y - by0, cell, nbx, nby)
    nxt[i] = head[b]
    head[b] = i


@njit(cache=True)
def _reparent(j: int, p: int, c: float, cost: F, parent: I, child: I, sibling: I, stack: I) -> None:
    old = parent[j]
    if child[old] == j:
        child[old] = sibling[j]
    else:
        k = child[old]
        while sibling[k] != j:
            k = sibling[k]
        sibling[k] = sibling[j]
    parent[j] = p
    sibling[j] = child[p]
    child[p] = j
    delta = c - cost[j]
    top = 0
    stack[0] = j
    top = 1
    while top > 0:  # the whole subtree shifts by the same amount
        top -= 1
        k = stack[top]
        cost[k] += delta
        m = child[k]
        while m >= 0:
            stack[top] = m
            top += 1
            m = sibling[m]


@njit(cache=True)
def rrt_kernel(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float,
    star: bool, step: float, gamma: float, goal_bias: float, gx: float, gy: float,
    free_cells: I, rand: F, it0: int, it_end: int, iterations: int,
    xs: F, ys: F, cost: F, parent: I, child: I, sibling: I,
    head: I, nxt: I, cell: float, nbx: int, nby: int, state: I, first_cost: F,
    near: I, cand: F, stack: I,
) -> None:  # fmt: skip
    """Run iterations ``state[1]`` .. ``it_end``; ``rand`` holds the random numbers of
    iterations ``it0`` on. RRT returns at its first path, RRT* once it has a path and has
    drawn ``iterations`` samples. ``near``, ``cand`` and ``stack`` are RRT*'s scratch, one
    slot per node (the caller's, so a chunk allocates nothing)."""
    nx = blocked.shape[1]
    cap = xs.shape[0]
    n, it, goal_node, checks = state[0], state[1], state[2], state[3]
    while it < it_end and n < cap - 1:
        if star and goal_node >= 0 and it >= iterations:
            break
        u = rand[it - it0]
        it += 1
        if u[0] < goal_bias:
            tx, ty = gx, gy
        else:
            c = free_cells[min(int(u[1] * free_cells.shape[0]), free_cells.shape[0] - 1)]
            tx = ox + (c % nx + u[2]) * res
            ty = oy + (c // nx + u[3]) * res
        a = _nearest(xs, ys, head, nxt, cell, nbx, nby, ox, oy, tx, ty)
        d = math.sqrt((tx - xs[a]) ** 2 + (ty - ys[a]) ** 2)
        if d > step:
            k = step / d
            tx, ty, d = xs[a] + k * (tx - xs[a]), ys[a] + k * (ty - ys[a]), step
        if d <= 1e-12:
            continue
        if not star:
            checks += 1
            if not _segment_free(
                blocked, (xs[a] - ox) / res, (ys[a] - oy) / res, (tx - ox) / res, (ty - oy) / res
            ):
                continue
            _add(n, tx, ty, a, cost[a] + d, xs, ys, cost, parent, child, sibling, head, nxt,
                 cell, nbx, nby, ox, oy)  # fmt: skip
            new = n
            n += 1
        else:
            m = n + 1
            r = min(gamma * math.sqrt(math.log(m) / m), step)
            cnt = near_set(xs, ys, head, nxt, cell, nbx, nby, ox, oy, tx, ty, r, a, near)
            for q in range(cnt):
                j = near[q]
                cand[q] = cost[j] + math.sqrt((xs[j] - tx) ** 2 + (ys[j] - ty) ** 2)
            order = np.argsort(cand[:cnt])
            best = -1
            for q in order:
                j = near[q]
                checks += 1
                if _segment_free(
                    blocked, (xs[j] - ox) / res, (ys[j] - oy) / res, (tx - ox) / res,
                    (ty - oy) / res,
                ):  # fmt: skip
                    best = q
                    break
            if best < 0:
                continue
            p = near[best]
            cn = cand[best]
            _add(n, tx, ty, p, cn, xs, ys, cost, parent, child, sibling, head, nxt, cell, nbx,
                 nby, ox, oy)  # fmt: skip
            new = n
            n += 1
            for q in range(cnt):
                j = near[q]
                if j == p or j == 0:
                    continue
                dj = math.sqrt((xs[j] - tx) ** 2 + (ys[j] - ty) ** 2)
                if cn + dj < cost[j] - 1e-12:
                    checks += 1
                    if _segment_free(
                        blocked, (tx - ox) / res, (ty - oy) / res, (xs[j] - ox) / res,
                        (ys[j] - oy) / res,
                    ):  # fmt: skip
                        _reparent(j, new, cn + dj, cost, parent, child, sibling, stack)
        if goal_node < 0:
            dg = math.sqrt((gx - xs[new]) ** 2 + (gy - ys[new]) ** 2)
            if dg <= step:
                checks += 1
                if dg <= 1e-12:
                    goal_node = new
                elif _segment_free(
                    blocked, (xs[new] - ox) / res, (ys[new] - oy) / res, (gx - ox) / res,
                    (gy - oy) / res,
                ):  # fmt: skip
                    _add(n, gx, gy, new, cost[new] + dg, xs, ys, cost, parent, child, sibling,
                         head, nxt, cell, nbx, nby, ox, oy)  # fmt: skip
                    goal_node = n
                    n += 1
            if goal_node >= 0:
                state[4] = it
                first_cost[0] = cost[goal_node]
                if not star:
                    break
    state[0], state[1], state[2], state[3] = n, it, goal_node, checks
