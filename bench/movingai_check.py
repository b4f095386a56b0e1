"""Check A* (8 directions, no corner cutting) on every Moving AI scenario in bench/data/movingai.

Moving AI's optimum: cardinal moves cost 1, diagonals √2, no corner cutting, 8-connected, which
is exactly ``plan(grid, start, goal, planner="astar", connect=1)`` on a 1 m grid. A scenario
passes when our length is within 1e-4 of the file's optimum (5e-4 for ``8room_000``, whose file
rounds to 6 digits).

    .venv/bin/python -m bench.movingai_check [--json] [--data DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from core.maps.movingai import load_movingai_map, load_scenarios, scenario_points
from core.planning import plan

DATA = Path(__file__).parent / "data" / "movingai"
#: √2 rounded to float32: 8room_000's file values are exactly (cardinal + diagonal · this)
#: rounded to 6 significant digits, so they sit up to 5.02e-4 below the true optimum.
SQRT2_FLOAT32 = float(np.float32(math.sqrt(2.0)))


def file_value(poses: np.ndarray) -> float:
    """Our path's length as the 8room file's generator would print it (see SQRT2_FLOAT32)."""
    d = np.abs(np.diff(poses[:, :2], axis=0))
    diagonal = int(((d[:, 0] > 0) & (d[:, 1] > 0)).sum())
    return float(f"{len(d) - diagonal + diagonal * SQRT2_FLOAT32:.6g}")


def tolerance(map_stem: str) -> float:
    """The allowed error for a map's scenarios."""
    return 5e-4 if map_stem == "8room_000" else 1e-4


def check(data: Path) -> dict[str, dict[str, float]]:
    """Per map: scenarios, failures, worst error, total planning time."""
    out: dict[str, dict[str, float]] = {}
    scen_files = sorted(data.glob("*.scen"))
    if not scen_files:
        raise SystemExit(f"no .scen files in {data}")
    for scen in scen_files:
        stem = scen.name.split("-even")[0].removesuffix(".map.scen").removesuffix(".scen")
        grid = load_movingai_map(data / f"{stem}.map")
        scenarios = load_scenarios(scen)
        tol = tolerance(stem)
        worst, failed, explained, t_plan = 0.0, 0, 0, 0.0
        bar = tqdm(scenarios, desc=stem, file=sys.stderr, leave=False, mininterval=1.0)
        for s in bar:
            a, b = scenario_points(s, grid)
            t0 = time.perf_counter()
            r = plan(grid, a, b, planner="astar", connect=1)
            t_plan += time.perf_counter() - t0
            err = abs(r.length_m - s.optimal_length)
            worst = max(worst, err)
            if err > tol:
                failed += 1
                explained += file_value(r.poses) == s.optimal_length
        out[stem] = {
            "scenarios": len(scenarios),
            "failed": failed,
            "failed_but_equal_with_float32_sqrt2": explained,
            "worst_error": worst,
            "tolerance": tol,
            "plan_time_s": t_plan,
        }
        print(
            f"{stem:28s} {len(scenarios):5d} scenarios  failed {failed:3d}  "
            f"worst |error| {worst:.2e} (tol {tol:g}; {explained} of the failures equal the file "
            f"with float32 √2)  {t_plan:.2f} s",
            file=sys.stderr,
        )
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--data", type=Path, default=DATA, help="folder of .map and .scen files")
    args = parser.parse_args()
    per_map = check(args.data)
    total = sum(int(m["scenarios"]) for m in per_map.values())
    failed = sum(int(m["failed"]) for m in per_map.values())
    unexplained = failed - sum(
        int(m["failed_but_equal_with_float32_sqrt2"]) for m in per_map.values()
    )
    summary = {
        "ok": unexplained == 0,
        "scenarios": total,
        "failed": failed,
        "failed_unexplained": unexplained,
        "maps": per_map,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{total} scenarios, {failed} beyond tolerance, {unexplained} not explained")
    return 0 if unexplained == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
