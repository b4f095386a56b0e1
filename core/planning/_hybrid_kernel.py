"""The Hybrid A* expansion loop in one numba kernel (see :mod:`core.planning.hybrid_astar`).

State of one search lives in arrays the caller keeps between calls: the kernel returns after a
chunk of expansions so the caller can read the wall clock, and when the arrays are about to
fill so the caller can grow them (allocation stays out of the kernel, which keeps its
compile time down):

* nodes: ``nf`` (cap, 5) float64 x, y, θ, g, h; ``ni`` (cap, 2) int64 parent, direction
  (+1 forward, -1 reverse, 0 root) and ``seg`` (cap, 2) float64 the arc from the parent
  (curvature, signed length);
* the queue: the indexed binary heap of :mod:`core.planning._heap` over node ids;
* the (search cell, heading bin) table (search cells ``key_res`` wide, coarser than the map's
  when steps are long): open addressing on int64 keys, the node holding the best g
  of that cell and whether the cell is closed;
* ``ctr`` int64: node count, queue size, expansions, analytic tries, table entries, the node
  the analytic shot leaves from; ``shot`` (3, 2) float64: that shot's segments.

Curves to the goal (heuristic and analytic expansion) are Dubins words, or with reverse the
Reeds–Shepp CSC/CCC words too, from the compiled formulas of :mod:`core.planning.dubins` and
:mod:`core.planning.reeds_shepp`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning._heap import heap_pop, heap_push
from core.planning.collision import _piece_free
from core.planning.dubins import WORD_SIGNS, _mod2pi, word_params
from core.planning.reeds_shepp import MAX_WORDS, _mod_pi, csc_ccc_words

RUNNING, FOUND, EXHAUSTED, BUDGET, GROW = 0, 1, 2, 3, 4
NODES, QUEUED, EXPANSIONS, TRIES, ENTRIES, END = 0, 1, 2, 3, 4, 5
#: shots tried per analytic expansion (the shortest obstacle-blind curves first); 6 rather
#: than 3 took the warehouse's hardest heading pair (dock -> dropoff_2 facing the box beside
#: it) from 8,163 expansions to under 5,600, and no pair of 700 sampled needed more
_SHOTS = 6
#: headings tried for a free-heading goal's shot: the bearing and this many around the turn
_FREE_GOAL_HEADINGS = 8
_TWO_PI = 2.0 * math.pi

Floats = NDArray[np.float64]
Ints = NDArray[np.int64]


@njit(cache=True)
def _words(
    x: float, y: float, th: float, gx: float, gy: float, gth: float, r: float, reverse: bool,
    signs: Ints, params: Floats, lengths: Floats, at: int,
) -> int:  # fmt: skip
    """Every Dubins (and with ``reverse`` CSC/CCC Reeds–Shepp) word from (x, y, th) to the
    goal: curvature signs, lengths in metres (signed: negative drives backwards) and total
    lengths written into the arrays; returns how many."""
    n = 0
    dx, dy = gx - x, gy - y
    if reverse:
        c, s = math.cos(th), math.sin(th)
        n = csc_ccc_words(
            (c * dx + s * dy) / r, (-s * dx + c * dy) / r, _mod_pi(gth - th), signs, params, n
        )
    d = math.hypot(dx, dy) / r
    phi = math.atan2(dy, dx)
    a, b = _mod2pi(th - phi), _mod2pi(gth - phi)
    for w in range(6):
        ok, t, p, q = word_params(w, d, a, b)
        if ok:
            signs[n, 0], signs[n, 1], signs[n, 2] = (
                WORD_SIGNS[w, 0],
                WORD_SIGNS[w, 1],
                WORD_SIGNS[w, 2],
            )
            params[n, 0], params[n, 1], params[n, 2] = t, p, q
            n += 1
    for i in range(at, n):
        total = 0.0
        for k in range(3):
            params[i, k] *= r
            total += abs(params[i, k])
        lengths[i] = total
    return n


@njit(cache=True)
def curve_length(
    x: float, y: float, th: float, gx: float, gy: float, gth: float, r: float, reverse: bool,
    signs: Ints, params: Floats, lengths: Floats,
) -> float:  # fmt: skip
    """Length of the shortest obstacle-blind curve to the goal (straight distance when the
    goal's heading is free); the arrays are scratch (:func:`scratch`)."""
    if not math.isfinite(gth):
        return math.hypot(gx - x, gy - y)
    n = _words(x, y, th, gx, gy, gth, r, reverse, signs, params, lengths, 0)
    best = math.inf
    for i in range(n):
        best = min(best, lengths[i])
    return best


@njit(cache=True)
def _curve_free(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float,
    x: float, y: float, th: float, r: float, signs: Ints, params: Floats, i: int,
) -> bool:  # fmt: skip
    """Whether word ``i`` from (x, y, th) touches no blocked cell (exact arcs)."""
    for k in range(3):
        length = params[i, k]
        if length == 0.0:
            continue
        kappa = signs[i, k] / r
        rev = length < 0.0
        travel = th + math.pi if rev else th
        if not _piece_free(blocked, ox, oy, res, x, y, travel, -kappa if rev else kappa,
                           abs(length)):  # fmt: skip
            return False
        th1 = th + kappa * length
        if kappa != 0.0:
            x += (math.sin(th1) - math.sin(th)) / kappa
            y -= (math.cos(th1) - math.cos(th)) / kappa
        else:
            x += length * math.cos(th)
            y += length * math.sin(th)
        th = th1
    return True


@njit(cache=True)
def _shot(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float,
    x: float, y: float, th: float, goal: Floats, r: float, reverse: bool, shot: Floats,
    signs: Ints, params: Floats, lengths: Floats,
) -> bool:  # fmt: skip
    """Analytic expansion: the shortest free curve of the few shortest to the goal, written to
    ``shot`` as (curvature, signed length) rows; False when none is free."""
    gx, gy, gth = goal[0], goal[1], goal[2]
    if math.isfinite(gth):
        n = _words(x, y, th, gx, gy, gth, r, reverse, signs, params, lengths, 0)
        tries = _SHOTS
    else:  # one shot: the shortest Dubins curve over a few final headings
        bearing = math.atan2(gy - y, gx - x)
        n = 0
        for k in range(_FREE_GOAL_HEADINGS):
            heading = bearing + _TWO_PI * k / _FREE_GOAL_HEADINGS
            n = _words(x, y, th, gx, gy, heading, r, False, signs, params, lengths, n)
        tries = 1
    for _ in range(min(tries, n)):
        i = 0  # the shortest word not tried yet (a sort would cost more to compile than run)
        for j in range(1, n):
            if lengths[j] < lengths[i]:
                i = j
        lengths[i] = math.inf
        if _curve_free(blocked, ox, oy, res, x, y, th, r, signs, params, i):
            for k in range(3):
                shot[k, 0] = signs[i, k] / r
                shot[k, 1] = params[i, k]
            return True
    return False


def scratch() -> tuple[Ints, Floats, Floats]:
    """Room for every word to the goal (all final headings of a free-heading goal): signs,
    lengths per segment, total lengths."""
    m = (MAX_WORDS + 6) * _FREE_GOAL_HEADINGS
    return np.empty((m, 3), dtype=np.int64), np.empty((m, 3)), np.empty(m)


@njit(cache=True)
def _slot(keys: Ints, key: int) -> int:
    """The table slot of ``key``, or the empty slot where it would go (linear probing)."""
    mask = keys.shape[0] - 1
    i = (key * 0x9E3779B97F4A7C15) & mask  # Fibonacci hashing spreads neighbouring cells
    while keys[i] != -1 and keys[i] != key:
        i = (i + 1) & mask
    return i


@njit(cache=True)
def rehash(
    keys: Ints, best: Ints, closed: NDArray[np.uint8]
) -> tuple[Ints, Ints, NDArray[np.uint8]]:
    n = 2 * keys.shape[0]
    k2 = np.full(n, -1, dtype=np.int64)
    b2 = np.empty(n, dtype=np.int64)
    c2 = np.zeros(n, dtype=np.uint8)
    for i in range(keys.shape[0]):
        if keys[i] != -1:
            j = _slot(k2, keys[i])
            k2[j], b2[j], c2[j] = keys[i], best[i], closed[i]
    return k2, b2, c2


@njit(cache=True)
def _cell_key(
    x: float, y: float, th: float, ox: float, oy: float, res: float, nx: int, bins: int
) -> int:
    ix = int(math.floor((x - ox) / res))
    iy = int(math.floor((y - oy) / res))
    b = int(math.floor((th % _TWO_PI) / _TWO_PI * bins + 0.5)) % bins
    return (iy * nx + ix) * bins + b


@njit(cache=True)
def heuristic(
    h2d: Floats, ox: float, oy: float, res: float, x: float, y: float, th: float,
    goal: Floats, r: float, reverse: bool, signs: Ints, params: Floats, lengths: Floats,
) -> float:  # fmt: skip
    """max(the 2-D lower bound around obstacles, the obstacle-blind curve): both are lower
    bounds of the driven length, so their maximum is too (the arrays: :func:`scratch`)."""
    h = h2d[int(math.floor((y - oy) / res)), int(math.floor((x - ox) / res))]
    if not math.isfinite(h):
        return h
    c = curve_length(x, y, th, goal[0], goal[1], goal[2], r, reverse, signs, params, lengths)
    return max(h, c)


@njit(cache=True)
def search(
    blocked: NDArray[np.uint8], ox: float, oy: float, res: float, h2d: Floats, goal: Floats,
    prims: Floats, step: float, r: float, reverse: bool, key_res: float, bins: int,
    weight: float, switch_penalty: float, max_expansions: int, chunk: int,
    nf: Floats, ni: Ints, seg: Floats, hf: Floats, hg: Floats, hn: Ints, pos: Ints,
    keys: Ints, best: Ints, closed: NDArray[np.uint8], ctr: Ints, shot: Floats,
    signs: Ints, params: Floats, lengths: Floats,
) -> int:  # fmt: skip
    """Run up to ``chunk`` expansions; returns the status (GROW: the caller grows the node
    arrays or the table and calls again).

    ``prims`` rows: direction (±1), curvature (1/m), cost of one step (m).
    """
    nx = blocked.shape[1]
    done = 0
    status = RUNNING
    while True:
        if ctr[QUEUED] == 0:
            status = EXHAUSTED
            break
        if done >= chunk:
            break
        room = prims.shape[0]
        if ctr[NODES] + room > nf.shape[0] or 2 * (ctr[ENTRIES] + room) > keys.shape[0]:
            status = GROW
            break
        i = hn[0]
        ctr[QUEUED] = heap_pop(hf, hg, hn, pos, ctr[QUEUED])
        x, y, th, g = nf[i, 0], nf[i, 1], nf[i, 2], nf[i, 3]
        s = _slot(keys, _cell_key(x, y, th, ox, oy, key_res, nx, bins))
        if closed[s]:
            continue
        closed[s] = 1
        ctr[EXPANSIONS] += 1
        done += 1
        if ctr[EXPANSIONS] > max_expansions:
            status = BUDGET
            break
        every = max(1, min(10, int(nf[i, 4] / (10.0 * step))))
        if every == 1 or ctr[EXPANSIONS] % every == 1:
            ctr[TRIES] += 1
            if _shot(
                blocked, ox, oy, res, x, y, th, goal, r, reverse, shot, signs, params, lengths
            ):
                ctr[END] = i
                status = FOUND
                break
        for m in range(prims.shape[0]):
            d, kappa, cost = prims[m, 0], prims[m, 1], prims[m, 2]
            rev = d < 0
            if not _piece_free(blocked, ox, oy, res, x, y, th + math.pi if rev else th,
                               -kappa if rev else kappa, step):  # fmt: skip
                continue
            th1 = th + kappa * d * step
            if kappa != 0.0:
                x1 = x + (math.sin(th1) - math.sin(th)) / kappa
                y1 = y - (math.cos(th1) - math.cos(th)) / kappa
            else:
                x1 = x + d * step * math.cos(th)
                y1 = y + d * step * math.sin(th)
            th1 = (th1 + math.pi) % _TWO_PI - math.pi
            key = _cell_key(x1, y1, th1, ox, oy, key_res, nx, bins)
            s1 = _slot(keys, key)
            fresh = keys[s1] == -1
            if not fresh and closed[s1]:
                continue
            g1 = g + cost
            if ni[i, 1] != 0 and d != ni[i, 1]:
                g1 += switch_penalty
            if not fresh and g1 >= nf[best[s1], 3]:
                continue
            h = heuristic(h2d, ox, oy, res, x1, y1, th1, goal, r, reverse, signs, params, lengths)
            if not math.isfinite(h):
                continue
            n = ctr[NODES]
            nf[n, 0], nf[n, 1], nf[n, 2], nf[n, 3], nf[n, 4] = x1, y1, th1, g1, h
            ni[n, 0], ni[n, 1] = i, int(d)
            seg[n, 0], seg[n, 1] = kappa, d * step
            ctr[NODES] = n + 1
            if fresh:
                keys[s1] = key
                ctr[ENTRIES] += 1
            best[s1] = n
            ctr[QUEUED] = heap_push(hf, hg, hn, pos, ctr[QUEUED], n, True, g1 + weight * h, g1)
    return status
