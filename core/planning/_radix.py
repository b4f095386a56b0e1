"""A radix heap (Ahuja, Mehlhorn, Orlin & Tarjan 1990) for A* with a consistent heuristic.

Keys are non-negative int64 (f in fixed point) that never fall below the last key popped: a
successor's f is at least its parent's. Bucket b holds the entries whose key first differs
from the last popped key at bit b - 1 (bucket 0: equal to it). A push is a few integer
operations; a pop takes from bucket 0, or else makes the minimum of the lowest non-empty
bucket the last key and moves that bucket's entries to lower ones. Each bucket keeps its
smallest key as entries arrive, so that move is the only walk of its list (finding the minimum
by a second walk cost about 5 % of a JPS search on a 1000² random map). Each entry moves
a few times at most, with no comparisons that branch unpredictably, which is what makes it
several times faster here than a binary heap. Equal keys queued while they equal the last
key popped come out last-in first-out (the deepest first on a plateau of equal f); equal keys
moved down together from a higher bucket come out in the order they were queued (the move
reverses the bucket's list).

Storage: each bucket is a singly linked list through a pool of entries (``keys``, ``pays``,
``nexts`` int64 and ``vals`` float64, one slot per entry) recycled through a free list, so the
memory touched stays the size of the queue, not of the map. ``rq`` (int64) holds the 64
bucket heads (slot + 1, 0 = empty), then the last key, a spare slot, the free-list head
(slot + 1), the slots used so far (which only grows when every used slot is live: the caller
keeps it below the pool's size) and the 64 buckets' smallest keys (valid while the bucket is
not empty).

Editing this file: the JPS kernel and the corner lattice's Dijkstra inline these functions,
and numba caches each on disk keyed on its own file alone (numba does not track the files a
cached function calls into: its pull requests 8396 and 9563 to do so were never merged), so
touch jps.py and corner_lattice.py after a change here, or the cached kernels keep the old
queue code and its old ``rq`` layout.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning._jit import INLINE, ctlz

Ids = NDArray[np.int64]
Floats = NDArray[np.float64]
#: (keys, pays, vals, nexts, rq), passed around as one tuple
Queue = tuple[Ids, Ids, Floats, Ids, Ids]
LAST, FREE, USED, MIN = 64, 66, 67, 68  # MIN + b: bucket b's smallest key


def new_radix(capacity: int) -> Queue:
    """An empty queue for up to ``capacity`` entries."""
    return (
        np.empty(capacity, dtype=np.int64),
        np.empty(capacity, dtype=np.int64),
        np.empty(capacity, dtype=np.float64),
        np.empty(capacity, dtype=np.int64),
        np.zeros(MIN + 64, dtype=np.int64),
    )


def grow_radix(q: Queue) -> Queue:
    """The same queue with twice the capacity (slots keep their numbers)."""
    keys, pays, vals, nexts, rq = q
    return (
        np.concatenate((keys, np.empty_like(keys))),
        np.concatenate((pays, np.empty_like(pays))),
        np.concatenate((vals, np.empty_like(vals))),
        np.concatenate((nexts, np.empty_like(nexts))),
        rq,
    )


def radix_capacity(q: Queue) -> int:
    """Entries the pool can hold."""
    return int(q[0].shape[0])


@njit(**INLINE)
def _bucket(k: int, last: int) -> int:
    return 64 - int(ctlz(np.uint64(k ^ last)))  # the bit length of k ^ last: 0 when equal


@njit(**INLINE)
def _link(keys: Ids, nexts: Ids, rq: Ids, e: int, k: int, b: int) -> None:
    """Put slot ``e`` (key ``k``) at the head of bucket ``b`` and keep the bucket's minimum."""
    head = rq[b]
    nexts[e] = head
    rq[b] = e + 1
    if head == 0 or k < rq[MIN + b]:
        rq[MIN + b] = k


@njit(**INLINE)
def radix_push(q: Queue, k: int, p: int, v: float) -> None:
    """Queue payload ``p`` and value ``v`` under key ``k`` (raised to the last key popped if
    rounding put it below)."""
    keys, pays, vals, nexts, rq = q
    last = rq[LAST]
    if k < last:
        k = last
    e = rq[FREE] - 1
    if e >= 0:
        rq[FREE] = nexts[e]
    else:
        e = rq[USED]
        rq[USED] = e + 1
    keys[e], pays[e], vals[e] = k, p, v
    _link(keys, nexts, rq, e, k, _bucket(k, last))


@njit(**INLINE)
def radix_pop(q: Queue) -> tuple[int, float]:
    """Remove an entry of smallest key and return its (payload, value), or (-1, 0.0) when the
    queue is empty."""
    keys, pays, vals, nexts, rq = q
    if rq[0] == 0:
        i = 1
        while i < 64 and rq[i] == 0:
            i += 1
        if i == 64:
            return -1, 0.0
        m = rq[MIN + i]
        rq[LAST] = m
        e = rq[i] - 1
        rq[i] = 0
        while e >= 0:
            nxt = nexts[e] - 1
            k = keys[e]
            _link(keys, nexts, rq, e, k, _bucket(k, m))  # < i: k and m agree from bit i - 1 up
            e = nxt
    e = rq[0] - 1
    rq[0] = nexts[e]
    nexts[e] = rq[FREE]
    rq[FREE] = e + 1
    return pays[e], vals[e]
