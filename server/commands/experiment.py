"""``carga experiment thesis|courtyard``: the thesis' experiments beside its values.

``thesis``: the nine tracking tests for every controller. ``courtyard``: the planning scenario
(digest §9), four planners × costmap and impedance avoidance
(:mod:`core.scenarios.courtyard`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from core.control.registry import CONTROLLERS
from core.errors import InvalidParameter
from core.scenarios.thesis import (
    TESTS_BY_NAME,
    THESIS_TESTS,
    plant_description,
    result_row,
    run_test,
)
from core.sim.plant import PLANT_PROFILES, with_profile
from server.commands import summary
from server.commands._io import add_json_flag, emit_json, log
from server.commands._plant import add_plant_flags, plant_options
from server.commands._scenario import DEFAULT_PLANT
from server.data import data_dir


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``experiment`` sub-command."""
    p = sub.add_parser(
        "experiment",
        help=summary("experiment"),
        description="thesis: the 9 tracking tests (digest §8) for every registered controller "
        "on the simulated P3-DX, beside the thesis' errors (odometric; 'steady' is 5 s ≤ t ≤ T). "
        "courtyard: the planning scenario (digest §9), every planner with costmap and with "
        "impedance avoidance, beside the thesis' tracking errors while avoiding.",
    )
    p.add_argument("suite", choices=["thesis", "courtyard"], help="the experiment")
    p.add_argument(
        "--controller",
        action="append",
        choices=sorted(CONTROLLERS),
        help="run only these controllers (repeatable; default all)",
    )
    p.add_argument(
        "--test",
        action="append",
        metavar="NAME",
        help=f"run only these tests (repeatable): {', '.join(TESTS_BY_NAME)}",
    )
    p.add_argument("--plot-dir", default=None, help="write one three-panel PNG per run here")
    p.add_argument(
        "--plant", default=None, choices=sorted(PLANT_PROFILES),
        help="plant profile (default: ideal for thesis, whose table measures reference vs "
        "odometry as the thesis did; uncalibrated for courtyard, judged on the true pose)",
    )  # fmt: skip
    add_plant_flags(p)
    add_json_flag(p)
    p.set_defaults(run=run)


def _fmt(value: float) -> str:
    return f"{value:7.4f}"


def print_table(rows: list[dict[str, Any]]) -> None:
    """A human table, one line per run, with the thesis' value and our/thesis ratio."""
    head = f"{'test':15s} {'controller':14s} {'steady':>7s} {'max':>7s} {'rms':>7s} "
    print(head + f"{'final':>7s} {'wheel':>6s}  thesis")
    for r in rows:
        thesis = r["thesis_error_m"]
        ref = "" if thesis is None else "-".join(f"{v:g}" for v in sorted(set(thesis)))
        print(
            f"{r['test']:15s} {r['controller']:14s} {_fmt(r['steady_max_error_m'])} "
            f"{_fmt(r['max_error_m'])} {_fmt(r['rms_error_m'])} {_fmt(r['final_error_m'])} "
            f"{r['max_wheel_speed_mps']:6.3f}  {ref}"
        )


def run(args: argparse.Namespace) -> int:
    if args.suite == "courtyard":
        return run_courtyard_suite(args)
    options = plant_options(args)
    if args.plant is not None:
        options = with_profile(options, args.plant)
    controllers = args.controller or list(CONTROLLERS)
    names = args.test or list(TESTS_BY_NAME)
    unknown = [n for n in names if n not in TESTS_BY_NAME]
    if unknown:
        raise InvalidParameter(
            f"unknown test(s) {', '.join(unknown)}; choose from {', '.join(TESTS_BY_NAME)}"
        )
    tests = [t for t in THESIS_TESTS if t.name in names]
    plot_dir = Path(args.plot_dir) if args.plot_dir else None
    if plot_dir:
        plot_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for test in tests:
        for name in controllers:
            result = run_test(test, name, options)
            rows.append(result_row(test, name, result))
            if plot_dir:
                from server.commands._plot import plot_run

                plot_run(result, plot_dir / f"{test.name}-{name}.png", f"{test.name}, {name}")
        log.debug("ran %s", test.name)
    if args.json:
        emit_json({"plant": plant_description(options), "rows": rows})
        return 0
    print_table(rows)
    return 0


def run_courtyard_suite(args: argparse.Namespace) -> int:
    """Four planners × two avoidance methods in the courtyard, beside the thesis."""
    from core.scenarios.courtyard import run_courtyard

    if args.test:
        raise InvalidParameter("--test selects thesis tracking tests; courtyard has none")
    if args.controller and len(args.controller) > 1:
        raise InvalidParameter("courtyard runs one controller for both methods; give one")
    maps = data_dir("maps")
    plant = with_profile(plant_options(args), args.plant or DEFAULT_PLANT)
    controller = args.controller[0] if args.controller else None
    runs = run_courtyard(maps, controller=controller, plant=plant)
    rows = [r.row() for r in runs]
    if args.plot_dir:
        from core.maps import load_map, load_world
        from server.commands._mission_plot import plot_mission

        plot_dir = Path(args.plot_dir)
        plot_dir.mkdir(parents=True, exist_ok=True)
        grid = load_map(maps / "courtyard.yaml")
        world = load_world(maps / "courtyard.world.yaml")
        for run_ in runs:
            name = f"courtyard-{run_.planner}-{run_.avoid}.png"
            title = f"courtyard: {run_.planner}, {run_.avoid}, {run_.controller}"
            plot_mission(grid, world, run_.result, plot_dir / name, title)
        log.info("wrote %d plots to %s", len(runs), plot_dir)
    if args.json:
        emit_json({"scenario": "courtyard", "plant": plant_description(plant), "rows": rows})
        return 0
    head = f"{'planner':13s} {'avoid':9s} {'controller':13s} {'reached':7s} {'time':>6s} "
    print(head + f"{'path':>6s} {'replans':>7s} {'coll':>4s} {'clear':>6s} {'max err':>7s}  thesis")
    for r in rows:
        thesis = r["thesis_max_error"] if r["avoid"] == "impedance" else ""
        print(
            f"{r['planner']:13s} {r['avoid']:9s} {r['controller']:13s} "
            f"{'yes' if r['reached'] else 'NO':7s} {r['time_s']:6.1f} {r['path_length_m']:6.2f} "
            f"{r['replans']:7d} {r['collisions']:4d} {r['min_clearance_m']:6.2f} "
            f"{r['max_track_error_m']:7.2f}  {thesis}"
        )
    return 0
