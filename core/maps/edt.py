"""The exact Euclidean distance transform of a grid, in numba.

Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions" (Theory of Computing
8, 2012): squared distances along each column by two scans, then along each row the lower
envelope of the parabolas ``g(q) + (p - q)²``; linear in the cells. Squared distances are
whole numbers held exactly in float64, so the result equals SciPy's
``ndimage.distance_transform_edt`` to the last bit (checked in the tests) in about a quarter
of its time: 1.8–1.9 ms against 7.8–8.4 ms on the 408 × 608 warehouse map, which every plan
inflates (``bench.plan_latency``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Mask = NDArray[np.bool_]
Field = NDArray[np.float64]


@njit(cache=True)
def _columns(targets: Mask, out: Field) -> None:
    """Per column, the squared distance in cells to the nearest target cell (inf if none).

    Row by row with a running "row of the last target" per column, so both scans read and
    write memory in order."""
    ny, nx = targets.shape
    last = np.full(nx, -1, dtype=np.int64)
    for y in range(ny):
        src, dst = targets[y], out[y]
        for x in range(nx):
            if src[x]:
                last[x] = y
            d = y - last[x]
            dst[x] = math.inf if last[x] < 0 else float(d * d)
    last[:] = -1
    for y in range(ny - 1, -1, -1):
        src, dst = targets[y], out[y]
        for x in range(nx):
            if src[x]:
                last[x] = y
            if last[x] >= 0:
                d = last[x] - y
                dst[x] = min(dst[x], float(d * d))


@njit(cache=True)
def _rows(g: Field) -> None:
    """Per row, the lower envelope of the columns' parabolas: ``g`` (squared column distances)
    becomes the distances (cells), in place."""
    ny, nx = g.shape
    v = np.empty(nx, dtype=np.int64)  # the envelope's parabolas (their apex columns)
    z = np.empty(nx + 1, dtype=np.float64)  # where each one takes over
    row = np.empty(nx, dtype=np.float64)
    for y in range(ny):
        out = g[y]
        row[:] = out
        k = -1
        for q in range(nx):
            fq = row[q]
            if math.isinf(fq):
                continue
            s = -math.inf  # where parabola q takes over from the envelope's last one
            while k >= 0:
                p = v[k]
                s = ((fq + q * q) - (row[p] + p * p)) / (2.0 * (q - p))
                if s > z[k]:
                    break
                k -= 1
                s = -math.inf
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = math.inf
        if k < 0:
            out[:] = math.inf
            continue
        j = 0
        for x in range(nx):
            while z[j + 1] < x:
                j += 1
            p = v[j]
            out[x] = math.sqrt((x - p) * (x - p) + row[p])


def distance_cells(targets: NDArray[np.bool_]) -> Field:
    """Per cell, the distance (cells, centre to centre) to the nearest ``True`` cell of
    ``targets``: 0 on them, ``inf`` everywhere when there is none.

    SciPy's ``distance_transform_edt(~targets)``, which measures from a cell off the grid
    instead when ``targets`` is all ``False`` (so depths inside a mask that covers the whole
    grid, ``distance_cells(~mask)``, are all inf here: nothing is near its edge).
    """
    mask = np.ascontiguousarray(targets, dtype=np.bool_)
    if mask.ndim != 2:
        raise ValueError(f"the distance transform takes a 2-D mask; got shape {mask.shape}")
    out = np.empty(mask.shape, dtype=np.float64)
    if mask.size:
        _columns(mask, out)
        _rows(out)
    return out
