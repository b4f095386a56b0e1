"""How long an operator's Go waits for its plan on the warehouse map, and what a replan costs
the control loop.

    .venv/bin/python -m bench.plan_latency [--reps 7] [--json]

* ``compute_plan``: what the console's planning worker runs for a goal: the map inflated by
  the robot's radius and by the extra clearance, the planner on each, the roomier path kept
  (:func:`core.nav.planning.compute_plan`); A* and Hybrid A* between three station pairs.
  Hybrid A* keeps its 2-D heuristic per map and goal, so it is timed twice: to a goal it has
  planned to before (``_again``) and to one it has not (``_new_goal``: the cache emptied
  first), which is what an operator's new goal, or a replan among fresh echoes, costs.
* ``plan_request``: what the control loop builds before handing a replan to the worker: the
  map with the live echoes grown for hysteresis, as they are and shrunk
  (:meth:`core.nav.parts.NavigatorParts.plan_request`), here with two patches of echoes.
* ``distance transform``: the map's exact Euclidean distance transform, ours
  (:mod:`core.maps.edt`) against SciPy's ``distance_transform_edt``, on the same mask.

The script runs on commits before :mod:`core.maps.edt` too (copy it into such a checkout):
it then times SciPy's transform alone, which those commits inflated with.

Medians over ``--reps`` rounds (each round every pair once); wall time, one process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from core.geometry import Pose
from core.maps.io import load_map
from core.nav.navigator import Navigator, NavigatorConfig, ReplanRequest
from core.nav.planning import compute_plan
from core.planning.hybrid_astar import _heuristic_cache
from core.robot import P3DX

MAP = Path(__file__).resolve().parents[1] / "maps" / "warehouse.yaml"
PAIRS = [("dock", "pickup_1"), ("pickup_2", "dropoff_1"), ("pickup_5", "dock")]


def _median_ms(fns: list[Callable[[], object]], reps: int) -> dict[str, float]:
    """Median and max wall time (ms) over every call of ``fns`` pooled (``reps`` rounds of
    each, after one warm-up call of each)."""
    for fn in fns:
        fn()
    times = []
    for _ in range(reps):
        for fn in fns:
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
    return {"median_ms": 1e3 * statistics.median(times), "max_ms": 1e3 * max(times)}


def run(reps: int) -> dict[str, Any]:
    grid = load_map(MAP)
    stations = {k: Pose(*v) for k, v in grid.stations.items()}
    out: dict[str, Any] = {"map": MAP.name, "shape": list(grid.shape), "reps": reps}
    for planner in ("astar", "hybrid_astar"):
        nav = Navigator(grid, P3DX, NavigatorConfig(planner=planner))
        requests = [nav.start_goal(stations[b], stations[a]) for a, b in PAIRS]
        print(f"compute_plan, {planner} ...", file=sys.stderr)
        again = "_again" if planner == "hybrid_astar" else ""
        out[f"compute_plan_{planner}{again}"] = _median_ms(
            [lambda r=r: compute_plan(r) for r in requests], reps
        )
        if planner == "hybrid_astar":

            def new_goal(r: ReplanRequest) -> None:
                _heuristic_cache.clear()
                compute_plan(r)

            out["compute_plan_hybrid_astar_new_goal"] = _median_ms(
                [lambda r=r: new_goal(r) for r in requests], reps
            )
    nav = Navigator(grid, P3DX, NavigatorConfig(planner="astar"))
    echoes = np.zeros(grid.shape, dtype=bool)
    echoes[200:210, 300:310] = echoes[100:104, 50:60] = True
    nav.avoidance.layer._marked = echoes  # two patches of live echoes (the layer's own mask)
    start, goal = stations["dock"], stations["pickup_1"]
    print("plan_request ...", file=sys.stderr)
    out["plan_request"] = _median_ms([lambda: nav.plan_request(start, goal)], reps)
    blocked = grid.occupied()
    try:
        from core.maps.edt import distance_cells
    except ImportError:  # a commit from before it
        pass
    else:
        out["distance_transform_ours"] = _median_ms([lambda: distance_cells(blocked)], reps)
    out["distance_transform_scipy"] = _median_ms(
        [lambda: ndimage.distance_transform_edt(~blocked)], reps
    )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=7, help="rounds (each pair once per round)")
    ap.add_argument("--json", action="store_true", help="stdout holds only the JSON")
    args = ap.parse_args()
    result = run(args.reps)
    if args.json:
        print(json.dumps(result))
        return 0
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key:28s} median {value['median_ms']:6.1f} ms   max {value['max_ms']:6.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
