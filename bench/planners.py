"""Time carga's planners against pyastar2d, OMPL (RRT, RRT*) and python-motion-planning.

    .venv/bin/python -m bench.planners [--json] [--quick] [--sweep-only] [--sweep-budget-s 0.25]
    .venv/bin/python -m bench.planners --dubins-only [--json]

Problems (bench/problems.py, all seeded): A* 8-connected corner to corner on a 1000 × 1000
grid with 20 % random obstacles and on a 2000 × 2000 rooms map (40-cell rooms, 3-cell doors);
RRT / RRT* 3000 iterations, 0.9 m edges, on the 20 × 20 m rectangles map at 0.1 m inflated by
0.25 m, and with Dubins edges beside straight ones on the same seeds (``--dubins-only``: just
that); Hybrid A* r = 0.5 m on the same map and on the courtyard, the issue's problem, and
every station pair x 8 x 8 headings of the courtyard and the warehouse (reverse allowed,
``SWEEP_BUDGET_S`` each, bench/hybrid_sweep.py); a fresh ``carga plan``.
Optimality of our A* is checked against an independent Dijkstra (scipy.sparse.csgraph) on the
same graph. pyastar2d solves an easier problem (diagonal cost 1, corner cutting allowed); the
A* rows time both interleaved, wall and CPU (bench/astar_speed.py).
Needs the ``bench`` extra (pip install -e .[bench]). Progress and the table go to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rich.console import Console
from rich.table import Table

from bench import astar_speed
from bench.hybrid_sweep import SWEEP_BUDGET_S, sweeps
from bench.problems import (
    HYBRID_GOAL,
    HYBRID_ROBOT_M,
    HYBRID_START,
    RECTANGLES_GOAL,
    RECTANGLES_START,
    random_obstacles,
    rectangles_map,
    rooms,
)
from core.maps.grid import OccupancyGrid
from core.planning import plan
from core.planning.collision import GridChecker

ROOT = Path(__file__).resolve().parents[1]
err = Console(stderr=True)


def _median_time(fn: Callable[[], Any], reps: int) -> tuple[float, Any]:
    fn()  # warm-up (numba cache load, allocator)
    times, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def bench_astar(name: str, occ: NDArray[np.bool_], reps: int, with_pmp: bool) -> dict[str, Any]:
    err.log(f"A* {name}: ours and pyastar2d, interleaved; reference Dijkstra (scipy)")
    out = astar_speed.bench_astar(occ, reps)
    if with_pmp:
        import python_motion_planning as pmp
        from python_motion_planning.common import TYPES

        n = occ.shape[1]
        err.log(f"A* {name}: python-motion-planning (one run)")
        m = pmp.Grid(bounds=[[0, n], [0, occ.shape[0]]], resolution=1.0)
        m.type_map[occ.T] = TYPES.OBSTACLE
        planner = pmp.AStar(map_=m, start=(0, 0), goal=(n - 1, n - 1))
        t0 = time.perf_counter()
        _, info = planner.plan()
        out["pmp_s"] = time.perf_counter() - t0
        out["pmp_length"] = float(info["length"])
    return out


def _ompl_run(
    kind: str, blocked: NDArray[np.bool_], res: float, iterations: int, seed: int
) -> tuple[float, int, NDArray[np.float64]]:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.RNG.setSeed(seed)
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ny, nx = blocked.shape

    def valid(state: Any) -> bool:
        i, j = int(state[0] / res), int(state[1] / res)
        return 0 <= i < nx and 0 <= j < ny and not blocked[j, i]

    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(nx * res)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(valid)
    # motion checks every half cell (a fraction of the space's extent in OMPL's convention)
    si.setStateValidityCheckingResolution(0.5 * res / (nx * res * math.sqrt(2.0)))
    si.setup()
    start, goal = space.allocState(), space.allocState()
    start[0], start[1] = RECTANGLES_START[:2]
    goal[0], goal[1] = RECTANGLES_GOAL[:2]
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal)
    planner = getattr(og, kind)(si)
    planner.setRange(0.9)
    planner.setProblemDefinition(pdef)
    planner.setup()
    count = [0]

    def stop() -> bool:
        count[0] += 1
        return count[0] > iterations

    t0 = time.perf_counter()
    planner.solve(ob.PlannerTerminationCondition(stop))
    dt = time.perf_counter() - t0
    if not pdef.hasExactSolution():
        return dt, min(count[0], iterations), np.zeros((0, 2))
    states = pdef.getSolutionPath().getStates()
    return dt, min(count[0], iterations), np.array([[s[0], s[1]] for s in states])


def bench_rrt(seeds: int, iterations: int, with_pmp: bool) -> dict[str, Any]:
    grid = rectangles_map(0.1)
    inflated = grid.inflate(0.25)
    checker = GridChecker(inflated)
    blocked = inflated.occupied()
    out: dict[str, Any] = {}
    for ours, ompl_kind in (("rrt", "RRT"), ("rrtstar", "RRTstar")):
        rows: dict[str, list[float]] = {k: [] for k in ("t", "it", "len", "bad")}
        orows: dict[str, list[float]] = {k: [] for k in ("t", "it", "len", "bad")}
        plan(grid, (1.0, 1.0), (2.0, 2.0), planner=ours, seed=0, iterations=50)  # warm-up
        for seed in range(seeds):
            err.log(f"{ours} seed {seed}: ours, OMPL {ompl_kind}")
            r = plan(
                grid, RECTANGLES_START[:2], RECTANGLES_GOAL[:2], planner=ours, seed=seed,
                inflate_m=0.25, iterations=iterations, max_connection_m=0.9,
            )  # fmt: skip
            rows["t"].append(r.time_s)
            rows["it"].append(r.stats["iterations"])
            rows["len"].append(r.length_m)
            rows["bad"].append(not checker.polyline_free(r.poses))
            dt, it, pts = _ompl_run(ompl_kind, blocked, 0.1, iterations, seed)
            orows["t"].append(dt)
            orows["it"].append(it)
            solved = len(pts) > 1
            length = float(np.hypot(*np.diff(pts, axis=0).T).sum()) if solved else math.nan
            orows["len"].append(length)
            orows["bad"].append(solved and not checker.polyline_free(pts))
        for who, d in (("ours", rows), ("ompl", orows)):
            per_it = [t / max(i, 1) for t, i in zip(d["t"], d["it"], strict=True)]
            out[f"{ours}_{who}"] = {
                "per_iteration_us": 1e6 * statistics.median(per_it),
                "median_time_s": statistics.median(d["t"]),
                "median_length_m": statistics.median([x for x in d["len"] if x == x] or [math.nan]),
                "solved": sum(1 for x in d["len"] if x == x),
                "runs": seeds,
                "paths_with_an_edge_through_an_obstacle": int(sum(d["bad"])),
            }
    out.update(_bench_dubins_rrt(grid, checker, seeds, iterations))
    if with_pmp:
        out["rrtstar_pmp"] = _pmp_rrtstar(inflated, iterations, checker)
    return out


def _bench_dubins_rrt(
    grid: OccupancyGrid, checker: GridChecker, seeds: int, iterations: int
) -> dict[str, Any]:
    """Dubins edges (turning radius 0.5 m) from (2, 2, 0) to (18, 18, π/2), against straight
    edges on the same problem and seeds: the per-iteration cost ratio the issue bounds (10×).
    RRT gets 20× the iterations, since it stops at its first path anyway."""
    out: dict[str, Any] = {}
    for kind in ("rrt", "rrtstar"):
        per_it: dict[str, list[float]] = {"straight": [], "dubins": []}
        lengths, bad = [], 0
        for steering in per_it:
            plan(grid, (1.0, 1.0, 0.0), (2.0, 2.0, 0.0), planner=kind, seed=0, iterations=50,
                 steering=steering)  # fmt: skip
        for seed in range(seeds):
            err.log(f"{kind} seed {seed}: straight and Dubins edges")
            for steering in per_it:
                r = plan(
                    grid, RECTANGLES_START, RECTANGLES_GOAL, planner=kind, seed=seed,
                    inflate_m=0.25, max_connection_m=0.9, steering=steering,
                    turning_radius_m=0.5, iterations=iterations * (1 if kind == "rrtstar" else 20),
                )  # fmt: skip
                per_it[steering].append(r.time_s / max(r.stats["iterations"], 1))
                if steering == "dubins":
                    lengths.append(r.length_m)
                    bad += not checker.polyline_free(r.poses)
        straight, curved = (1e6 * statistics.median(per_it[k]) for k in ("straight", "dubins"))
        out[f"{kind}_dubins_ours"] = {
            "per_iteration_us": curved,
            "straight_per_iteration_us": straight,
            "cost_ratio_to_straight": curved / straight,
            "median_length_m": statistics.median(lengths),
            "runs": seeds,
            "paths_with_an_edge_through_an_obstacle": bad,
        }
    return out


def _pmp_rrtstar(inflated: OccupancyGrid, iterations: int, checker: GridChecker) -> dict[str, Any]:
    import random

    import python_motion_planning as pmp
    from python_motion_planning.common import TYPES

    err.log("rrtstar: python-motion-planning (one run)")
    random.seed(0)
    np.random.seed(0)  # noqa: NPY002 - pmp draws from the global legacy RNG
    m = pmp.Grid(bounds=[[0, 20], [0, 20]], resolution=0.1)
    m.type_map[inflated.occupied().T] = TYPES.OBSTACLE
    planner = pmp.RRTStar(
        map_=m,
        start=(10, 10),
        goal=(190, 190),
        max_dist=9.0,
        max_sample_step=iterations,
        stop_func=lambda step, first, most: step >= most,
    )  # fmt: skip  (pmp works in cell units: 0.9 m = 9 cells)
    t0 = time.perf_counter()
    path, info = planner.plan()
    dt = time.perf_counter() - t0
    pts = np.array(path, dtype=float) * 0.1 + 0.05 if info["success"] else np.zeros((0, 2))
    return {
        "per_iteration_us": 1e6 * dt / iterations,
        "median_time_s": dt,
        "median_length_m": float(info["length"]) * 0.1 if info["success"] else math.nan,
        "solved": int(bool(info["success"])),
        "runs": 1,
        "paths_with_an_edge_through_an_obstacle": int(
            len(pts) > 1 and not checker.polyline_free(pts)
        ),
    }


def bench_hybrid(reps: int) -> dict[str, Any]:
    grid = rectangles_map(0.1)
    err.log("Hybrid A*: 20 × 20 m at 0.1 m, r = 0.5 m")
    t, r = _median_time(
        lambda: plan(
            grid, RECTANGLES_START, RECTANGLES_GOAL, planner="hybrid_astar", inflate_m=0.25,
            turning_radius_m=0.5,
        ),
        reps,
    )  # fmt: skip
    out: dict[str, Any] = {"rectangles_s": t, "rectangles_length_m": r.length_m}
    court = ROOT / "maps" / "courtyard.yaml"
    if court.is_file():
        from core.maps import load_map

        cg = load_map(court)
        home, goal = cg.stations["home"], cg.stations["goal"]
        err.log("Hybrid A*: courtyard")
        t, r = _median_time(
            lambda: plan(cg, home, goal, planner="hybrid_astar", inflate_m=0.25), reps
        )
        out |= {"courtyard_s": t, "courtyard_length_m": r.length_m}
    return out


def bench_hybrid_issue(reps: int) -> dict[str, Any]:
    """The issue's Hybrid A* problem: rectangles at 0.1 m, r = 0.5 m, robot circle 0.30 m,
    (2, 2, 0) to (18, 18, π/2); wall and CPU time of ``plan()`` (median, p95) and the path."""
    grid = rectangles_map(0.1)
    err.log("Hybrid A*: issue problem (2, 2, 0) -> (18, 18, pi/2), inflate 0.30 m")

    def run() -> Any:
        return plan(
            grid, HYBRID_START, HYBRID_GOAL, planner="hybrid_astar", inflate_m=HYBRID_ROBOT_M,
            turning_radius_m=0.5,
        )  # fmt: skip

    run()
    wall, cpu, r = [], [], None
    for _ in range(reps):
        c0, t0 = time.process_time(), time.perf_counter()
        r = run()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    assert r is not None
    return {
        "median_s": statistics.median(wall),
        "p95_s": float(np.percentile(wall, 95)),
        "median_cpu_s": statistics.median(cpu),
        "length_m": r.length_m,
        "expansions": r.stats["expansions"],
        "reps": reps,
    }


def bench_cli(reps: int) -> dict[str, Any]:
    carga = Path(sys.executable).with_name("carga")
    court = ROOT / "maps" / "courtyard.yaml"
    cmd = [str(carga), "plan", "--map", str(court), "--start", "home", "--goal", "goal", "--json"]
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        times.append(time.perf_counter() - t0)
        if done.returncode != 0:
            return {"error": done.stderr.strip()}
    return {"fresh_process_s": statistics.median(times), "command": " ".join(cmd[1:])}


def _table(results: dict[str, Any]) -> Table:
    t = Table(title="carga planners")
    for col in ("problem", "carga", "other", "notes"):
        t.add_column(col)
    for name, a in results["astar"].items():
        t.add_row(
            f"A* {name}",
            f"{a['ours_s'] * 1e3:.1f} ms, {a['ours_length']:.4f} (optimum {a['optimum']:.4f})",
            f"pyastar2d {a['pyastar2d_s'] * 1e3:.1f} ms"
            + (f"; pmp {a['pmp_s']:.1f} s, {a['pmp_length']:.2f}" if "pmp_s" in a else ""),
            f"ratio {a['ratio_to_pyastar2d']:.2f}× (CPU {a['ratio_cpu']:.2f}×), "
            f"optimal {a['optimal']}",
        )
    rr = results["rrt"]
    for kind in ("rrt", "rrtstar"):
        o, m = rr[f"{kind}_ours"], rr[f"{kind}_ompl"]
        t.add_row(
            kind,
            f"{o['per_iteration_us']:.0f} µs/it, median {o['median_length_m']:.2f} m",
            f"OMPL {m['per_iteration_us']:.0f} µs/it, median {m['median_length_m']:.2f} m",
            f"bad edges: ours {o['paths_with_an_edge_through_an_obstacle']}/{o['runs']}, "
            f"OMPL {m['paths_with_an_edge_through_an_obstacle']}/{m['runs']}",
        )
    for kind in ("rrt", "rrtstar"):
        d = rr[f"{kind}_dubins_ours"]
        t.add_row(
            f"{kind} Dubins r 0.5 m",
            f"{d['per_iteration_us']:.1f} µs/it, median {d['median_length_m']:.2f} m",
            "",
            f"{d['cost_ratio_to_straight']:.1f}× straight edges "
            f"({d['straight_per_iteration_us']:.1f} µs/it); bad edges "
            f"{d['paths_with_an_edge_through_an_obstacle']}/{d['runs']}",
        )
    if "rrtstar_pmp" in rr:
        p = rr["rrtstar_pmp"]
        t.add_row(
            "rrtstar pmp",
            "",
            f"{p['per_iteration_us']:.0f} µs/it, {p['median_length_m']:.2f} m",
            "",
        )
    h = results["hybrid"]
    t.add_row(
        "hybrid A* 20 m",
        f"{h['rectangles_s'] * 1e3:.1f} ms",
        "",
        f"{h['rectangles_length_m']:.2f} m",
    )
    if "courtyard_s" in h:
        t.add_row("hybrid A* courtyard", f"{h['courtyard_s'] * 1e3:.1f} ms", "", "")
    hi = results["hybrid_issue"]
    t.add_row(
        "hybrid A* issue (2,2,0)->(18,18,π/2)",
        f"{hi['median_s'] * 1e3:.1f} ms (CPU {hi['median_cpu_s'] * 1e3:.1f})",
        "",
        f"{hi['length_m']:.2f} m, {hi['expansions']} expansions",
    )
    for sw in results["hybrid_sweep"].values():
        t.add_row(
            f"hybrid A* sweep {sw['map']}",
            f"{sw['solved']}/{sw['plans']} solved, median {sw['median_s'] * 1e3:.0f} ms "
            f"(CPU {sw['median_cpu_s'] * 1e3:.0f}), worst {sw['worst_s'] * 1e3:.0f} ms "
            f"(CPU {sw['worst_cpu_s'] * 1e3:.0f})",
            "",
            f"{sw['out_of_budget']} out of budget {sw['budget_s']:g} s, {sw['no_path']} no path, "
            f"{sw['not_free']} not free (reverse {sw['reverse']})",
        )
    c = results["cli"]
    t.add_row("carga plan (fresh)", f"{c.get('fresh_process_s', math.nan):.2f} s", "", "")
    return t


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and seeds")
    parser.add_argument("--no-pmp", action="store_true", help="skip python-motion-planning")
    parser.add_argument(
        "--sweep-budget-s", type=float, default=SWEEP_BUDGET_S, help="budget of each sweep plan"
    )
    parser.add_argument(
        "--sweep-only", action="store_true", help="only the Hybrid A* station x heading sweeps"
    )
    parser.add_argument(
        "--dubins-only",
        action="store_true",
        help="only RRT / RRT* with Dubins against straight edges",
    )
    args = parser.parse_args()
    if args.dubins_only:
        grid = rectangles_map(0.1)
        dubins = _bench_dubins_rrt(grid, GridChecker(grid.inflate(0.25)), 10, 3000)
        for kind, d in dubins.items():
            err.log(
                f"{kind}: {d['per_iteration_us']:.1f} µs/it, {d['cost_ratio_to_straight']:.2f}× "
                f"straight ({d['straight_per_iteration_us']:.1f} µs/it), median "
                f"{d['median_length_m']:.2f} m, bad edges "
                f"{d['paths_with_an_edge_through_an_obstacle']}/{d['runs']}"
            )
        if args.json:
            print(json.dumps(dubins))
        return 0
    if args.sweep_only:
        if args.json:
            print(json.dumps({"hybrid_sweep": sweeps(args.sweep_budget_s)}))
        else:
            sweeps(args.sweep_budget_s)
        return 0
    reps, seeds = (3, 3) if args.quick else (7, 10)
    results = {
        "astar": {
            "random-1000-20pct": bench_astar(
                "random-1000-20pct", random_obstacles(1000, 0.2, 0), reps, not args.no_pmp
            ),
            "rooms-2000": bench_astar("rooms-2000", rooms(2000, 40, 3, 0), reps, False),
        },
        "rrt": bench_rrt(seeds, 3000, not args.no_pmp),
        "hybrid": bench_hybrid(reps),
        "hybrid_issue": bench_hybrid_issue(reps),
        "hybrid_sweep": sweeps(args.sweep_budget_s),
        "cli": bench_cli(3),
    }
    err.print(_table(results))
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
