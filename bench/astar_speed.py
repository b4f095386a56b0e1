"""A* 8-connected against pyastar2d on the issue's two problems, in one process, interleaved.

    .venv/bin/python -m bench.astar_speed [--reps 9] [--json]

Each repetition times, back to back on the same grid: our ``plan()`` call (what the issue
compares), our search alone (``jps_search`` on the ready boolean grid, so the difference is
the overhead of ``plan()``: validation, the grid copy, the path to poses) and
``pyastar2d.astar_path`` (which solves an easier problem: diagonal cost 1, corner cutting).
Interleaving keeps both sides under the same load on the shared cores. Reported: medians of
wall time and of CPU time (``time.thread_time``, which other processes on the machine
disturb far less), and the median of the per-repetition ratios. Optimality is checked against
scipy's Dijkstra on the same graph (independent code). :func:`bench_astar` is also the A*
part of ``bench.planners``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from bench.problems import random_obstacles, rooms
from core.maps.grid import OccupancyGrid
from core.planning import plan
from core.planning.jps import jps_search


def octile_reference(occ: NDArray[np.bool_]) -> float:
    """Corner-to-corner optimum by scipy's Dijkstra on the Moving AI graph (independent code)."""
    ny, nx = occ.shape
    free = ~occ
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, w = [], [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dx == dy == 0:
                continue
            ys, xs = slice(max(0, -dy), ny - max(0, dy)), slice(max(0, -dx), nx - max(0, dx))
            yd, xd = slice(max(0, dy), ny - max(0, -dy)), slice(max(0, dx), nx - max(0, -dx))
            ok = free[ys, xs] & free[yd, xd]
            if dx and dy:  # both side cells free: no corner cutting
                ok &= free[ys, xd] & free[yd, xs]
            rows.append(idx[ys, xs][ok])
            cols.append(idx[yd, xd][ok])
            w.append(np.full(int(ok.sum()), math.sqrt(2.0) if dx and dy else 1.0))
    graph = coo_matrix(
        (np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), (ny * nx, ny * nx)
    ).tocsr()
    return float(dijkstra(graph, indices=0, min_only=True)[ny * nx - 1])


def _interleaved(fns: dict[str, Callable[[], Any]], reps: int) -> dict[str, dict[str, list[float]]]:
    """Wall and CPU seconds of each function, ``reps`` rounds of one call each, after a
    warm-up call (numba cache load, allocator)."""
    for fn in fns.values():
        fn()
    out: dict[str, dict[str, list[float]]] = {k: {"wall": [], "cpu": []} for k in fns}
    for _ in range(reps):
        for key, fn in fns.items():
            c0, t0 = time.thread_time(), time.perf_counter()
            fn()
            out[key]["wall"].append(time.perf_counter() - t0)
            out[key]["cpu"].append(time.thread_time() - c0)
    return out


def bench_astar(occ: NDArray[np.bool_], reps: int) -> dict[str, Any]:
    """Our ``plan()`` (and bare search) against pyastar2d, corner to corner, interleaved."""
    import pyastar2d

    ny, nx = occ.shape
    grid = OccupancyGrid.from_array(occ, 1.0)
    weights = np.where(occ, np.inf, 1.0).astype(np.float32)
    goal_xy = (nx - 0.5, ny - 0.5)
    times = _interleaved(
        {
            "plan": lambda: plan(grid, (0.5, 0.5), goal_xy),
            "search": lambda: jps_search(occ, 0, ny * nx - 1, math.inf, 1 << 40),
            "pyastar2d": lambda: pyastar2d.astar_path(
                weights, (0, 0), (ny - 1, nx - 1), allow_diagonal=True
            ),
        },
        reps,
    )
    med = {k: {c: statistics.median(v[c]) for c in v} for k, v in times.items()}
    per_rep = [
        a / b for a, b in zip(times["plan"]["wall"], times["pyastar2d"]["wall"], strict=True)
    ]
    result = plan(grid, (0.5, 0.5), goal_xy)
    steps = len(pyastar2d.astar_path(weights, (0, 0), (ny - 1, nx - 1), allow_diagonal=True))
    ref = octile_reference(occ)
    return {
        "ours_s": med["plan"]["wall"],
        "ours_cpu_s": med["plan"]["cpu"],
        "search_s": med["search"]["wall"],
        "plan_overhead_s": med["plan"]["wall"] - med["search"]["wall"],
        "pyastar2d_s": med["pyastar2d"]["wall"],
        "pyastar2d_cpu_s": med["pyastar2d"]["cpu"],
        "ratio_to_pyastar2d": med["plan"]["wall"] / med["pyastar2d"]["wall"],
        "ratio_cpu": med["plan"]["cpu"] / med["pyastar2d"]["cpu"],
        "ratio_per_rep_median": statistics.median(per_rep),
        "ours_length": result.length_m,
        "ours_expansions": result.stats["expansions"],
        "optimum": ref,
        "optimal": abs(result.length_m - ref) < 1e-6,
        "pyastar2d_steps": steps - 1,
        "reps": reps,
    }


PROBLEMS: dict[str, Callable[[], NDArray[np.bool_]]] = {
    "random-1000-20pct": lambda: random_obstacles(1000, 0.2, 0),
    "rooms-2000": lambda: rooms(2000, 40, 3, 0),
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--reps", type=int, default=9, help="timed repetitions (median)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = parser.parse_args()
    out = {name: bench_astar(make(), args.reps) for name, make in PROBLEMS.items()}
    for name, r in out.items():
        print(
            f"{name:18s} plan {r['ours_s'] * 1e3:6.1f} ms (search {r['search_s'] * 1e3:5.1f}, "
            f"plan() overhead {r['plan_overhead_s'] * 1e3:4.1f})  pyastar2d "
            f"{r['pyastar2d_s'] * 1e3:6.1f} ms  ratio {r['ratio_to_pyastar2d']:.2f} "
            f"(per-rep {r['ratio_per_rep_median']:.2f}, CPU {r['ratio_cpu']:.2f})  "
            f"length {r['ours_length']:.4f} optimal {r['optimal']}  "
            f"expansions {r['ours_expansions']}",
            file=sys.stderr,
        )
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
