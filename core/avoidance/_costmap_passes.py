"""The compiled passes of one obstacle-layer update (:mod:`core.avoidance.costmap`).

They allocate nothing (see :mod:`core.planning._jit`). Each does per cell exactly the
arithmetic of the numpy expression it replaced, in the same order, so a layer's log-odds do
not depend on which implementation folded them in.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning._jit import KERNEL


@njit(**KERNEL)
def fade(
    logodds: NDArray[np.float64],
    marked: NDArray[np.bool_],
    row_span: NDArray[np.intp],
    factor: float,
    occupied_logodds: float,
) -> None:
    """Scale the evidence by ``factor`` and set ``marked`` to the threshold's verdict (flat
    arrays), in each row only between ``row_span[y]`` and ``row_span[ny + y]``: the cells
    outside hold no evidence (0 × factor is 0) and are not marked but for pins."""
    ny = row_span.shape[0] // 2
    nx = logodds.shape[0] // ny
    for y in range(ny):
        for i in range(y * nx + row_span[y], y * nx + row_span[ny + y]):
            v = logodds[i] * factor
            logodds[i] = v
            marked[i] = v >= occupied_logodds


@njit(**KERNEL)
def see(
    sonar: NDArray[np.float64],
    ranges: NDArray[np.float64],
    expected: NDArray[np.float64],
    offsets: NDArray[np.float64],
    geometry: NDArray[np.float64],
    grid: NDArray[np.float64],
    seen: NDArray[np.bool_],
    seen_cells: NDArray[np.intp],
    beams: NDArray[np.float64],
    unpins: NDArray[np.bool_],
) -> int:
    """The free-space half of :meth:`core.avoidance.costmap.ObstacleLayer.update`, the numpy
    expressions it replaced element by element: set ``seen`` at the in-map cells under every
    sonar's rays (the beam axis plus ``offsets``) sampled every ``step`` from 0 up to its echo (or
    ``reach``) less the margin; the newly seen flat indices go to ``seen_cells``, their count is
    returned. ``unpins`` is set at the seen cells a ray passes near enough and sees far enough past
    to let go of a pin. ``beams`` receives per sonar its origin x, y, heading, whether its echo
    marks (1.0) and how far its cone is clear. ``geometry``: pose x, y, cos θ, sin θ, θ, max range,
    reach, margin, step, mark range, explain tolerance, unpin range, unpin beyond. ``grid``: origin
    x, y, resolution, columns, rows."""
    x, y, c, s, theta = geometry[0], geometry[1], geometry[2], geometry[3], geometry[4]
    max_range, reach, margin, step = geometry[5], geometry[6], geometry[7], geometry[8]
    mark_range, tol = geometry[9], geometry[10]
    unpin_range, unpin_beyond = geometry[11], geometry[12]
    x0, y0, res = grid[0], grid[1], grid[2]
    nx, ny = int(grid[3]), int(grid[4])
    n = sonar.shape[0]
    farthest = -math.inf
    for k in range(n):
        r = ranges[k]
        beams[k, 0] = x + c * sonar[k, 0] - s * sonar[k, 1]
        beams[k, 1] = y + s * sonar[k, 0] + c * sonar[k, 1]
        beams[k, 2] = theta + sonar[k, 2]
        beams[k, 3] = math.isfinite(r) and r <= mark_range and r < expected[k] - tol
        beams[k, 4] = min(r if math.isfinite(r) else max_range, reach) - margin  # clear to
        farthest = max(farthest, beams[k, 4])
    # np.arange(0, max(farthest, 0) + step, step) holds exactly j * step, j < this
    samples = math.ceil((max(farthest, 0.0) + step) / step)
    count = 0
    for k in range(n):
        for a in offsets:
            ray = beams[k, 2] + a
            cr, sr = math.cos(ray), math.sin(ray)
            for j in range(samples):
                d = j * step
                if d > beams[k, 4]:
                    break
                ix = int(math.floor((beams[k, 0] + cr * d - x0) / res))
                iy = int(math.floor((beams[k, 1] + sr * d - y0) / res))
                if 0 <= ix < nx and 0 <= iy < ny:
                    i = iy * nx + ix
                    if not seen[i]:
                        seen[i] = True
                        seen_cells[count] = i
                        count += 1
                    if d <= unpin_range and beams[k, 4] - d >= unpin_beyond:
                        unpins[i] = True
    return count


@njit(**KERNEL)
def fold(
    logodds: NDArray[np.float64],
    pinned_until: NDArray[np.float64],
    marked: NDArray[np.bool_],
    seen: NDArray[np.bool_],
    unpins: NDArray[np.bool_],
    seen_cells: NDArray[np.intp],
    n_seen: int,
    occ_cells: NDArray[np.intp],
    occ_add: NDArray[np.float64],
    rule: NDArray[np.float64],
    row_span: NDArray[np.intp],
) -> bool:
    """Add the free evidence to the seen cells (unpinning those in ``unpins``, clearing
    ``seen`` and ``unpins``) and
    ``occ_add`` to ``occ_cells`` (disjoint from them), clamp, update ``marked`` and widen
    ``row_span`` (see :func:`fade`) over them; whether any cell's mark changed. ``rule``:
    free log-odds, clamp, occupied threshold, time."""
    free, clamp, occupied, t_s = rule[0], rule[1], rule[2], rule[3]
    ny = row_span.shape[0] // 2
    nx = logodds.shape[0] // ny
    changed = False
    for j in range(n_seen + occ_cells.shape[0]):
        i = seen_cells[j] if j < n_seen else occ_cells[j - n_seen]
        y, x = i // nx, i % nx
        row_span[y] = min(row_span[y], x)
        row_span[ny + y] = max(row_span[ny + y], x + 1)
    for j in range(n_seen):
        i = seen_cells[j]
        v = min(max(logodds[i] + free, -clamp), clamp)
        logodds[i] = v
        if unpins[i]:
            pinned_until[i] = -math.inf
            unpins[i] = False
        seen[i] = False
        m = v >= occupied or pinned_until[i] > t_s
        if m != marked[i]:
            marked[i] = m
            changed = True
    for j in range(occ_cells.shape[0]):
        i = occ_cells[j]
        v = min(max(logodds[i] + occ_add[j], -clamp), clamp)
        logodds[i] = v
        m = v >= occupied or pinned_until[i] > t_s
        if m != marked[i]:
            marked[i] = m
            changed = True
    return changed
