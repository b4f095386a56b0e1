"""An indexed binary min-heap on flat arrays, for the numba grid searches (A*, JPS).

Slot i holds node ``hn[i]`` with keys ``hf[i]`` (f) and ``hg[i]`` (g) stored inline, so sifting
reads contiguous memory instead of scattered per-node arrays; ``pos[node]`` is a queued node's
slot (the caller tracks which nodes are queued), so a key can decrease in place. The arrays may
start uninitialised. Order: smaller f first; within 1e-9, larger g first (deeper nodes, fewer
expansions on plateaus).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Ids = NDArray[np.int64]
Keys = NDArray[np.float64]


@njit(cache=True)
def _less(fa: float, ga: float, fb: float, gb: float) -> bool:
    if fa < fb - 1e-9:
        return True
    return fa <= fb + 1e-9 and ga > gb


@njit(cache=True)
def heap_push(
    hf: Keys, hg: Keys, hn: Ids, pos: Ids, size: int, node: int, new: bool, f: float, g: float
) -> int:
    """Queue ``node`` (``new``) or lower its keys in place; returns the new size."""
    if new:
        i = size
        size += 1
    else:
        i = pos[node]
    while i > 0:
        parent = (i - 1) >> 1
        if not _less(f, g, hf[parent], hg[parent]):
            break
        hf[i], hg[i], hn[i] = hf[parent], hg[parent], hn[parent]
        pos[hn[i]] = i
        i = parent
    hf[i], hg[i], hn[i] = f, g, node
    pos[node] = i
    return size


@njit(cache=True)
def heap_pop(hf: Keys, hg: Keys, hn: Ids, pos: Ids, size: int) -> int:
    """Remove the minimum (the caller reads ``hn[0]`` first); returns the new size."""
    size -= 1
    if size == 0:
        return 0
    f, g, node = hf[size], hg[size], hn[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and _less(hf[c + 1], hg[c + 1], hf[c], hg[c]):
            c += 1
        if not _less(hf[c], hg[c], f, g):
            break
        hf[i], hg[i], hn[i] = hf[c], hg[c], hn[c]
        pos[hn[i]] = i
        i = c
    hf[i], hg[i], hn[i] = f, g, node
    pos[node] = i
    return size
