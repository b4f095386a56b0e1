"""``carga bench``: benchmarks, one sub-command each (``missions``, ``barn``, ``shift``).

Every navigation benchmark is judged on the simulator's true pose
(:mod:`core.scenarios.judge`) and drives the ``uncalibrated`` plant unless ``--plant ideal``.

Other benchmarks join as further sub-commands: add a ``_register_<name>(sub)`` here.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

from core.errors import InvalidOption
from core.nav.navigator import NavigatorConfig
from core.planning import PLANNERS
from core.scenarios.barn import PUBLIC_TEST_WORLDS, BarnRun, load_course, run_course
from core.scenarios.judge import LOCALIZATION_FAULT_M, error_summary, failure_cause
from core.scenarios.mission import SETTLE_CHECK_S, run_mission
from core.scenarios.missions import random_mission
from core.sim.plant import plant_profile
from server.commands._io import add_json_flag, emit_json, log
from server.commands._scenario import add_scenario_flags, scenario_localizer
from server.commands._shift import register_shift
from server.data import data_dir

#: The BARN data shipped with the project (see its README).
BARN_DATA = data_dir("bench/data") / "barn"

T = TypeVar("T")
R = TypeVar("R")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` sub-command and its benchmarks."""
    p = sub.add_parser("bench", help="run a benchmark", description=__doc__)
    bench = p.add_subparsers(dest="bench", required=True, metavar="BENCHMARK")
    _register_missions(bench)
    _register_barn(bench)
    register_shift(bench)


def _workers_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="parallel processes (default: up to 2)",
    )


def _parallel(fn: Callable[[T], R], items: Iterable[T], workers: int, what: str) -> list[R]:
    """``fn`` over ``items`` in worker processes (order kept), with progress on stderr."""
    todo = list(items)
    out: list[R] = []
    t0 = time.perf_counter()
    if workers <= 1 or len(todo) <= 1:
        for k, item in enumerate(todo, 1):
            out.append(fn(item))
            if k % 10 == 0:
                log.info("%s %d/%d (%.0f s)", what, k, len(todo), time.perf_counter() - t0)
        return out
    with ProcessPoolExecutor(workers, mp_context=get_context("fork")) as pool:
        for k, result in enumerate(pool.map(fn, todo), 1):
            out.append(result)
            if k % 10 == 0:
                log.info("%s %d/%d (%.0f s)", what, k, len(todo), time.perf_counter() - t0)
    return out


# -- missions ------------------------------------------------------------------------


def _register_missions(bench: argparse._SubParsersAction) -> None:
    p = bench.add_parser(
        "missions",
        help="randomized transport missions with unmapped obstacles",
        description="Generated floors (rooms with doors, warehouse aisles, clutter), each with "
        "an unmapped obstacle on the planned route and a few more (core.scenarios.missions); the "
        "navigator drives the simulated P3-DX with costmap avoidance.",
    )
    p.add_argument("--n", type=int, default=40, help="number of missions")
    p.add_argument("--seed", type=int, default=1, help="first seed (missions use seed..seed+n-1)")
    p.add_argument("--planner", default="astar", choices=sorted(PLANNERS),
                   help="planner (default astar: smoothed, fast replans)")  # fmt: skip
    add_scenario_flags(p)
    _workers_arg(p)
    add_json_flag(p)
    p.set_defaults(run=run_missions)


def _mission(job: tuple[int, str, str, str]) -> dict[str, Any]:
    seed, planner, plant, localization = job
    m = random_mission(seed)
    options = {"seed": seed} if planner in ("rrt", "rrtstar") else {}
    config = NavigatorConfig(planner=planner, planner_options=options)
    localizer = scenario_localizer(localization, m.grid, m.start, seed)
    r = run_mission(m.grid, m.start, m.goal, config, world=m.world, plant=plant_profile(plant),
                    seed=seed, localizer=localizer)  # fmt: skip
    return {"seed": seed, "kind": m.kind, "nav_status": r.nav_status, **r.summary()}


def _truth_fields(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The true error at each arrival the navigator claimed, and the final localization error."""
    arrived = [r["true_error_m"] for r in rows if r["nav_status"] == "arrived"]
    return {
        "true_error_m": error_summary(arrived),
        "localization_error_m": error_summary([r["localization_error_m"] for r in rows]),
    }


def _failure(row: dict[str, Any]) -> dict[str, Any]:
    """A failed mission's entry: why, how far the estimate strayed, how long it was lost."""
    strayed = row["max_localization_error_m"]
    return {
        "seed": row["seed"],
        "reason": row["reason"],
        "cause": failure_cause(math.nan if strayed is None else strayed, row["lost_s"]),
        "max_localization_error_m": strayed,
        "lost_s": row["lost_s"],
    }


def run_missions(args: argparse.Namespace) -> int:
    """Run the missions, print the summary."""
    if args.n < 1:
        raise InvalidOption(f"--n must be at least 1; got {args.n}")
    t0 = time.perf_counter()
    jobs = [(args.seed + k, args.planner, args.plant, args.localization) for k in range(args.n)]
    rows = _parallel(_mission, jobs, args.workers, "missions")
    reached = [r for r in rows if r["reached"]]
    out = {
        "n": args.n,
        "success_rate": round(len(reached) / args.n, 4),
        "collisions": sum(r["collisions"] for r in rows),
        "collided": [r["seed"] for r in rows if r["collisions"]],
        "mean_time_s": round(sum(r["time_s"] for r in reached) / len(reached), 2)
        if reached
        else None,
        "failures": [_failure(r) for r in rows if not r["reached"]],
        **_truth_fields(rows),
        "settle_error_m": error_summary([r["settle_error_m"] for r in rows]),
        "settled_off": [
            r["seed"] for r in rows if (r["settle_error_m"] or 0.0) > LOCALIZATION_FAULT_M
        ],
    }
    out["failure_causes"] = {
        cause: sum(f["cause"] == cause for f in out["failures"])
        for cause in ("localization", "navigation")
    }
    log.info("%d missions in %.1f s wall", args.n, time.perf_counter() - t0)
    if args.json:
        emit_json(out)
        return 0
    print(
        f"{args.n} missions ({args.plant} plant, {args.localization}): {out['success_rate']:.1%} "
        f"reached on the truth, {out['collisions']} collisions, mean time {out['mean_time_s']} s; "
        f"true error at arrival {out['true_error_m']}"
    )
    by_kind: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_kind.setdefault(r["kind"], []).append(r)
    for kind, rs in sorted(by_kind.items()):
        ok = sum(r["reached"] for r in rs)
        print(f"  {kind:8s} {ok}/{len(rs)} reached, {sum(r['collisions'] for r in rs)} collisions")
    causes = out["failure_causes"]
    print(
        f"  failures: {causes['localization']} with the estimate astray or lost, "
        f"{causes['navigation']} navigation; start cloud off > {LOCALIZATION_FAULT_M} m at "
        f"{SETTLE_CHECK_S:.0f} s in {len(out['settled_off'])}"
    )
    for f in out["failures"]:
        print(f"  seed {f['seed']} ({f['cause']}): {f['reason']}")
    return 0


# -- BARN ----------------------------------------------------------------------------


def _register_barn(bench: argparse._SubParsersAction) -> None:
    p = bench.add_parser(
        "barn",
        help="the BARN benchmark (ICRA BARN Challenge courses) with the P3-DX",
        description="Drive the simulated P3-DX through BARN courses under the challenge's rules "
        "(success within 1 m of the goal, end at a collision or after 100 s) and score each run "
        "success × t_opt / clip(t, 2 t_opt, 8 t_opt); the score is the mean over worlds of the "
        "per-world mean. Default: the 50 public test worlds.",
    )
    p.add_argument("--worlds", default=None, metavar="I,J,…",
                   help="world numbers (default: 0,6,…,294)")  # fmt: skip
    p.add_argument("--runs", type=int, default=1, help="runs per world (seeds 1..K)")
    p.add_argument("--mode", default="mapped", choices=("mapped", "mapless"),
                   help="mapped: the navigator has the grid; mapless: sonar only")  # fmt: skip
    p.add_argument("--data", type=Path, default=BARN_DATA, help="BARN data directory")
    add_scenario_flags(p)
    _workers_arg(p)
    add_json_flag(p)
    p.set_defaults(run=run_barn)


def _barn_job(job: tuple[Path, int, str, int, str, str]) -> BarnRun:
    data, world, mode, seed, plant, localization = job
    course = load_course(data, world)
    localizer = scenario_localizer(localization, course.grid, course.start, seed)
    return run_course(course, mode, seed=seed, plant=plant_profile(plant),  # type: ignore[arg-type]
                      localizer=localizer)  # fmt: skip


def _worlds(text: str | None, data: Path) -> list[int]:
    if text is None:
        return list(PUBLIC_TEST_WORLDS)
    try:
        worlds = [int(w) for w in text.split(",") if w.strip()]
    except ValueError:
        raise InvalidOption(f"--worlds: expected world numbers like 0,6,12; got {text!r}") from None
    for w in worlds:
        load_course(data, w)  # a clear error for a world the data lacks
    return worlds


def run_barn(args: argparse.Namespace) -> int:
    """Run the courses, print per-world results and the score."""
    if args.runs < 1:
        raise InvalidOption(f"--runs must be at least 1; got {args.runs}")
    if args.mode == "mapless" and args.localization != "odometry":
        raise InvalidOption("--mode mapless gives the robot no map to localize on; "
                            "use --localization odometry")  # fmt: skip
    worlds = _worlds(args.worlds, args.data)
    jobs = [(args.data, w, args.mode, seed, args.plant, args.localization)
            for w in worlds for seed in range(1, args.runs + 1)]  # fmt: skip
    runs = _parallel(_barn_job, jobs, args.workers, "runs")
    per_world: list[dict[str, Any]] = []
    for w in worlds:
        rs = [r for r in runs if r.world == w]
        ok = [r for r in rs if r.success]
        per_world.append(
            {
                "world": w,
                "success_rate": round(len(ok) / len(rs), 4),
                "collisions": sum(r.collided for r in rs),
                "timeouts": sum(r.timed_out for r in rs),
                "score": round(sum(r.score for r in rs) / len(rs), 4),
                "mean_time_s": round(sum(r.time_s for r in ok) / len(ok), 2) if ok else None,
                "failures": [r.reason for r in rs if not r.success],
            }
        )
    out: dict[str, Any] = {
        "worlds": len(worlds),
        "runs": args.runs,
        "success_rate": round(sum(r.success for r in runs) / len(runs), 4),
        "collisions": sum(r.collided for r in runs),
        "timeouts": sum(r.timed_out for r in runs),
        "score": round(sum(row["score"] for row in per_world) / len(per_world), 4),
        "true_error_m": error_summary([r.true_error_m for r in runs if r.success]),
        "localization_error_m": error_summary([r.localization_error_m for r in runs]),
        "per_world": per_world,
    }
    if args.json:
        emit_json(out)
        return 0
    for row in per_world:
        t = "-" if row["mean_time_s"] is None else f"{row['mean_time_s']:5.1f} s"
        why = "; ".join(row["failures"])[:70]
        print(f"world {row['world']:3d}: success {row['success_rate']:.2f}  "
              f"score {row['score']:.3f}  {t}  {why}")  # fmt: skip
    print(
        f"{out['worlds']} worlds × {out['runs']} runs ({args.mode}): success "
        f"{out['success_rate']:.3f}, collisions {out['collisions']}, timeouts "
        f"{out['timeouts']}, score {out['score']:.3f} (challenge baseline move_base + DWA: "
        "success 0.85, score 0.159)"
    )
    return 0
