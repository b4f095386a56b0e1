"""The Dubins-edge RRT / RRT* loop compiled with numba: :mod:`core.planning.rrt_kernel`'s loop
with poses for nodes and shortest Dubins words for edges (the algorithm is described in
:mod:`core.planning.rrt`).

Tree and buckets as in :mod:`core.planning.rrt_kernel` (whose ``_nearest``, ``near_set``, ``_add``
and ``_reparent`` this reuses: nearness is the straight distance between positions), plus per node
its heading ``ths`` and the edge from its parent: the word ``word`` (an index into
:data:`core.planning.dubins.WORDS`) and its three normalised lengths ``prm`` (segment length /
turning radius), from which the caller rebuilds the curve. Edges are checked exactly against
the blocked cells (Hybrid A*'s curve check). Random numbers
come in from the caller, five per iteration (goal bias, cell, two offsets in the cell,
heading).

``state`` and ``first_cost`` as in :func:`core.planning.rrt_kernel.rrt_kernel`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning._hybrid_kernel import _curve_free
from core.planning.dubins import WORD_SIGNS, _mod2pi, word_params
from core.planning.rrt_kernel import _add, _nearest, _reparent, near_set

F = NDArray[np.float64]
I = NDArray[np.int64]
_TWO_PI = 2.0 * math.pi
#: final headings tried toward a goal whose heading is free (with the bearing itself)
FREE_GOAL_HEADINGS = 16


@njit(cache=True)
def shortest_word(
    x0: float, y0: float, th0: float, x1: float, y1: float, th1: float, r: float
) -> tuple[int, float, float, float]:
    """The shortest Dubins word between two poses: (word, t, p, q) normalised by ``r``."""
    dx, dy = x1 - x0, y1 - y0
    d = math.sqrt(dx * dx + dy * dy) / r
    phi = math.atan2(dy, dx)
    a, b = _mod2pi(th0 - phi), _mod2pi(th1 - phi)
    best, bt, bp, bq, blen = 0, 0.0, 0.0, 0.0, math.inf
    for w in range(6):
        ok, t, p, q = word_params(w, d, a, b)
        if ok and t + p + q < blen:
            best, bt, bp, bq, blen = w, t, p, q, t + p + q
    return best, bt, bp, bq


@njit(cache=True)
def _word_to_point(
    x0: float, y0: float, th0: float, gx: float, gy: float, r: float
) -> tuple[int, float, float, float]:
    """The shortest word to a point over the bearing and ``FREE_GOAL_HEADINGS`` headings."""
    bearing = math.atan2(gy - y0, gx - x0)
    best, bt, bp, bq, blen = 0, 0.0, 0.0, 0.0, math.inf
    for k in range(FREE_GOAL_HEADINGS):
        w, t, p, q = shortest_word(
            x0, y0, th0, gx, gy, bearing + _TWO_PI * k / FREE_GOAL_HEADINGS, r
        )
        if t + p + q < blen:
            best, bt, bp, bq, blen = w, t, p, q, t + p + q
    return best, bt, bp, bq


@njit(cache=True)
def _end(
    x: float, y: float, th: float, w: int, t: float, p: float, q: float, r: float
) -> tuple[float, float, float]:
    """The pose at the end of word ``w`` from (x, y, th), heading wrapped to [-π, π)."""
    for k in range(3):
        s = (t, p, q)[k] * r
        sign = WORD_SIGNS[w, k]
        if sign == 0:
            x += s * math.cos(th)
            y += s * math.sin(th)
        else:
            kappa = sign / r
            th1 = th + kappa * s
            x += (math.sin(th1) - math.sin(th)) / kappa
            y -= (math.cos(th1) - math.cos(th)) / kappa
            th = th1
    return x, y, (th + math.pi) % _TWO_PI - math.pi


@njit(cache=True)
def _free(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float,
    x: float, y: float, th: float, w: int, t: float, p: float, q: float, r: float,
    signs: I, lengths: F,
) -> bool:  # fmt: skip
    """Whether word ``w`` from (x, y, th) touches no blocked cell: Hybrid A*'s exact check
    (:func:`core.planning._hybrid_kernel._curve_free`) on the word, written into row 0 of the
    scratch ``signs`` (1, 3) and ``lengths`` (1, 3)."""
    for k in range(3):
        signs[0, k] = WORD_SIGNS[w, k]
    lengths[0, 0], lengths[0, 1], lengths[0, 2] = t * r, p * r, q * r
    return _curve_free(blocked, ox, oy, res, x, y, th, r, signs, lengths, 0)


@njit(cache=True)
def _truncate(t: float, p: float, q: float, left: float) -> tuple[float, float, float]:
    """The first ``left`` (normalised length) of the word's three segments."""
    t1 = min(t, left)
    left -= t1
    p1 = min(p, left)
    left -= p1
    return t1, p1, min(q, max(left, 0.0))


@njit(cache=True)
def dubins_rrt_kernel(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float,
    star: bool, step: float, gamma: float, goal_bias: float, goal: F, radius: float,
    free_cells: I, rand: F, it0: int, it_end: int, iterations: int,
    xs: F, ys: F, ths: F, cost: F, parent: I, child: I, sibling: I, word: I, prm: F,
    head: I, nxt: I, cell: float, nbx: int, nby: int, state: I, first_cost: F,
    near: I, cand: F, cword: I, cprm: F, stack: I,
) -> None:  # fmt: skip
    """Run iterations ``state[1]`` .. ``it_end``; ``rand`` holds the random numbers of
    iterations ``it0`` on. RRT returns at its first path, RRT* once it has a path and has
    drawn ``iterations`` samples. ``near`` .. ``stack`` are RRT*'s scratch, one slot (row of
    ``cprm``) per node, the caller's."""
    nx = blocked.shape[1]
    cap = xs.shape[0]
    gx, gy, gth = goal[0], goal[1], goal[2]
    free_heading = not math.isfinite(gth)
    signs, lengths = np.empty((1, 3), dtype=np.int64), np.empty((1, 3))  # see _free
    n, it, goal_node, checks = state[0], state[1], state[2], state[3]
    r = radius
    while it < it_end and n < cap - 1:
        if star and goal_node >= 0 and it >= iterations:
            break
        u = rand[it - it0]
        it += 1
        if u[0] < goal_bias:
            tx, ty = gx, gy
            tth = (u[4] - 0.5) * _TWO_PI if free_heading else gth
        else:
            c = free_cells[min(int(u[1] * free_cells.shape[0]), free_cells.shape[0] - 1)]
            tx = ox + (c % nx + u[2]) * res
            ty = oy + (c // nx + u[3]) * res
            tth = (u[4] - 0.5) * _TWO_PI
        a = _nearest(xs, ys, head, nxt, cell, nbx, nby, ox, oy, tx, ty)
        w, t, p, q = shortest_word(xs[a], ys[a], ths[a], tx, ty, tth, r)
        t, p, q = _truncate(t, p, q, step / r)
        length = (t + p + q) * r
        if length <= 1e-12:
            continue
        nxp, nyp, nth = _end(xs[a], ys[a], ths[a], w, t, p, q, r)
        if not star:
            checks += 1
            if not _free(blocked, ox, oy, res, xs[a], ys[a], ths[a], w, t, p, q, r, signs, lengths):
                continue
            _add(n, nxp, nyp, a, cost[a] + length, xs, ys, cost, parent, child, sibling, head,
                 nxt, cell, nbx, nby, ox, oy)  # fmt: skip
            ths[n], word[n] = nth, w
            prm[n, 0], prm[n, 1], prm[n, 2] = t, p, q
            new = n
            n += 1
        else:
            m = n + 1
            rad = max(min(gamma * math.sqrt(math.log(m) / m), step), 1e-9)
            cnt = near_set(xs, ys, head, nxt, cell, nbx, nby, ox, oy, nxp, nyp, rad, a, near)
            # choose the parent: the cheapest free edge no longer than two steps
            for k in range(cnt):
                j = near[k]
                cw, ct, cp, cq = shortest_word(xs[j], ys[j], ths[j], nxp, nyp, nth, r)
                cword[k] = cw
                cprm[k, 0], cprm[k, 1], cprm[k, 2] = ct, cp, cq
                cand[k] = cost[j] + (ct + cp + cq) * r
            order = np.argsort(cand[:cnt], kind="mergesort")
            best = -1
            for k in order:
                j = near[k]
                if cand[k] - cost[j] > 2.0 * step:
                    continue
                checks += 1
                if _free(blocked, ox, oy, res, xs[j], ys[j], ths[j], cword[k], cprm[k, 0],
                         cprm[k, 1], cprm[k, 2], r, signs, lengths):  # fmt: skip
                    best = k
                    break
            if best < 0:
                continue
            pnode = near[best]
            cn = cand[best]
            _add(n, nxp, nyp, pnode, cn, xs, ys, cost, parent, child, sibling, head, nxt, cell,
                 nbx, nby, ox, oy)  # fmt: skip
            ths[n], word[n] = nth, cword[best]
            prm[n, 0], prm[n, 1], prm[n, 2] = cprm[best, 0], cprm[best, 1], cprm[best, 2]
            new = n
            n += 1
            # rewire: the near nodes a path through the new node makes cheaper
            for k in range(cnt):
                j = near[k]
                if j == pnode or j == 0:
                    continue
                # no edge is shorter than the straight distance: skip hopeless rewires cheaply
                if cn + math.sqrt((xs[j] - nxp) ** 2 + (ys[j] - nyp) ** 2) >= cost[j] - 1e-12:
                    continue
                rw, rt, rp, rq = shortest_word(nxp, nyp, nth, xs[j], ys[j], ths[j], r)
                c2 = cn + (rt + rp + rq) * r
                if c2 < cost[j] - 1e-12:
                    checks += 1
                    if _free(
                        blocked, ox, oy, res, nxp, nyp, nth, rw, rt, rp, rq, r, signs, lengths
                    ):
                        _reparent(j, new, c2, cost, parent, child, sibling, stack)
                        word[j] = rw
                        prm[j, 0], prm[j, 1], prm[j, 2] = rt, rp, rq
        if goal_node < 0:
            if (gx - xs[new]) ** 2 + (gy - ys[new]) ** 2 <= step * step:
                if free_heading:
                    w, t, p, q = _word_to_point(xs[new], ys[new], ths[new], gx, gy, r)
                else:
                    w, t, p, q = shortest_word(xs[new], ys[new], ths[new], gx, gy, gth, r)
                checks += 1
                if _free(
                    blocked, ox, oy, res, xs[new], ys[new], ths[new], w, t, p, q, r, signs, lengths
                ):
                    end_th = _end(xs[new], ys[new], ths[new], w, t, p, q, r)[2]
                    _add(n, gx, gy, new, cost[new] + (t + p + q) * r, xs, ys, cost, parent,
                         child, sibling, head, nxt, cell, nbx, nby, ox, oy)  # fmt: skip
                    ths[n] = gth if not free_heading else end_th
                    word[n] = w
                    prm[n, 0], prm[n, 1], prm[n, 2] = t, p, q
                    goal_node = n
                    n += 1
            if goal_node >= 0:
                state[4] = it
                first_cost[0] = cost[goal_node]
                if not star:
                    break
    state[0], state[1], state[2], state[3] = n, it, goal_node, checks
