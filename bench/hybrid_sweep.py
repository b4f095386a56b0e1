"""Hybrid A* over every station pair x 8 x 8 headings of the courtyard and the warehouse
(issue 14's sweep), run by ``bench.planners --sweep-only`` or with the whole table.

Each plan goes through ``plan()`` with reverse allowed (a P3-DX backs up), the robot circle
``HYBRID_ROBOT_M`` and r = 0.5 m, and its returned samples are checked exactly against the
inflated grid.
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

from bench.problems import HYBRID_ROBOT_M, rectangles_map
from core.errors import NoPath, PlanningTimeout
from core.planning import plan
from core.planning.collision import GridChecker

ROOT = Path(__file__).resolve().parents[1]
err = Console(stderr=True)


#: each sweep plan's budget: the warehouse's 7,040 plans then finish in minutes even where
#: some burn it (a console would fall back to A* after it)
SWEEP_BUDGET_S = 0.25


def _warm_hybrid() -> None:
    """Load Hybrid A*'s compiled kernels on a small map of its own, so the first plan of a sweep
    times planning, not numba's cache (its 2-D heuristic cache is keyed by map: untouched)."""
    grid = rectangles_map(0.1)
    plan(grid, (1.0, 1.0, 0.0), (2.5, 1.0, math.pi), planner="hybrid_astar", reverse=True)


def _percentiles(xs: list[float]) -> dict[str, float]:
    if not xs:
        return {"median": math.nan, "p95": math.nan, "worst": math.nan}
    return {
        "median": statistics.median(xs),
        "p95": float(np.percentile(xs, 95)),
        "worst": max(xs),
    }


def bench_hybrid_sweep(
    map_path: Path, headings: int = 8, reverse: bool = True, budget_s: float = SWEEP_BUDGET_S
) -> dict[str, Any]:
    """Every ordered pair of the map's stations × ``headings`` start × ``headings`` goal
    headings, planned with Hybrid A* (robot circle 0.30 m, r = 0.5 m, reverse allowed as a
    P3-DX can back up, ``budget_s`` each) through ``plan()`` (its inflation included): how many
    run out of the budget or find no path (a mission would fall back to A*) and how many
    return samples whose polyline touches an inflated cell (exact segment check), and median,
    p95 and worst time of the solved ones, wall and CPU (the first plan to each goal builds
    its 2-D heuristic, as the console's first plan to a station does)."""
    from core.maps import load_map

    grid = load_map(map_path)
    names = sorted(grid.stations)
    angles = [2 * math.pi * k / headings for k in range(headings)]
    times, cpus, fails = [], [], []
    kinds = {"out_of_budget": 0, "no_path": 0, "not_free": 0}
    worst = ("", -1.0)
    err.log(
        f"Hybrid A* sweep: {map_path.name}, {len(names)} stations x {headings} headings, "
        f"reverse={reverse}, budget {budget_s:g} s"
    )
    _warm_hybrid()
    checker = GridChecker(grid.inflate(HYBRID_ROBOT_M))
    c_all, t_all = time.process_time(), time.perf_counter()
    for a in names:
        for b in names:
            if a == b:
                continue
            (ax, ay, _), (bx, by, _) = grid.stations[a], grid.stations[b]
            for ta in angles:
                for tb in angles:
                    case = f"{a}@{ta:.2f} -> {b}@{tb:.2f}"
                    c0, t0 = time.process_time(), time.perf_counter()
                    try:
                        r = plan(
                            grid, (ax, ay, ta), (bx, by, tb), planner="hybrid_astar",
                            inflate_m=HYBRID_ROBOT_M, time_limit_s=budget_s, reverse=reverse,
                        )  # fmt: skip
                    except (NoPath, PlanningTimeout) as e:
                        timeout = isinstance(e, PlanningTimeout)
                        kinds["out_of_budget" if timeout else "no_path"] += 1
                        fails.append(f"{case}: {type(e).__name__}")
                        continue
                    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                    if not checker.polyline_free(r.poses):  # a failure, not a solved plan
                        kinds["not_free"] += 1
                        fails.append(f"{case}: path not free")
                        continue
                    times.append(wall)
                    cpus.append(cpu)
                    worst = max(worst, (case, wall), key=lambda w: w[1])
    wall_p, cpu_p = _percentiles(times), _percentiles(cpus)
    return {
        "map": map_path.name,
        "reverse": reverse,
        "budget_s": budget_s,
        "plans": len(times) + len(fails),
        "solved": len(times),
        "fallbacks": len(fails),
        **kinds,
        "failed": fails[:20],
        "worst_s": wall_p["worst"],
        "worst_cpu_s": cpu_p["worst"],
        "worst_case": worst[0],
        "median_s": wall_p["median"],
        "median_cpu_s": cpu_p["median"],
        "p95_s": wall_p["p95"],
        "p95_cpu_s": cpu_p["p95"],
        "total_s": time.perf_counter() - t_all,
        "total_cpu_s": time.process_time() - c_all,
        "loadavg": Path("/proc/loadavg").read_text().split()[:3],
    }


def sweeps(budget_s: float = SWEEP_BUDGET_S) -> dict[str, Any]:
    """The courtyard and warehouse sweeps, each logged as it ends (the warehouse takes
    minutes)."""
    out: dict[str, Any] = {}
    for m in ("courtyard", "warehouse"):
        path = ROOT / "maps" / f"{m}.yaml"
        if path.is_file():
            out[m] = bench_hybrid_sweep(path, budget_s=budget_s)
            err.log({k: v for k, v in out[m].items() if k != "failed"})
    return out
