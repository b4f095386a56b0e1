"""``carga mission``: drive a simulated P3-DX to a goal on a map, with unmapped obstacles."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from core.catalogue import DEFAULT_CONTROLLER, DEFAULT_PLANNER, controller_names, planner_names
from core.geometry import Pose
from core.maps import OccupancyGrid, load_map, load_world
from core.nav.navigator import NavigatorConfig
from core.scenarios.mission import run_mission
from server.commands import summary
from server.commands._io import (
    add_json_flag,
    emit_json,
    log,
    pose_or_station_arg,
    resolve_station,
)
from server.commands._scenario import add_scenario_flags, scenario_localizer, scenario_plant


def resolve_pose(
    value: tuple[float, ...] | str, grid: OccupancyGrid, what: str, free: float = 0.0
) -> Pose:
    """A pose from numbers (heading ``free`` if left out) or a station of the map."""
    v = resolve_station(value, grid, what)
    return Pose(v[0], v[1], v[2] if len(v) == 3 else free)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``mission`` sub-command."""
    p = sub.add_parser(
        "mission",
        help=summary("mission"),
        description="Plan on the map, track with a controller and avoid what the map lacks "
        "(sonar only) on the simulated P3-DX in the true world: map + --world obstacles. "
        "Reached only if the TRUE pose ends within 0.15 m and 10° of the goal (position only "
        "for a goal given without a heading).",
    )
    p.add_argument("--map", required=True, type=Path, help="map file (its stations are read too)")
    p.add_argument("--world", type=Path, default=None, help="*.world.yaml: unmapped obstacles")
    p.add_argument("--start", required=True, type=pose_or_station_arg, metavar="X,Y[,TH]|STATION")
    p.add_argument("--goal", required=True, type=pose_or_station_arg, metavar="X,Y[,TH]|STATION")
    p.add_argument("--planner", default=DEFAULT_PLANNER, choices=planner_names())
    p.add_argument("--controller", default=DEFAULT_CONTROLLER, choices=controller_names())
    p.add_argument("--avoid", default="costmap", choices=("costmap", "impedance", "none"))
    p.add_argument("--seed", type=int, default=1, help="seeds the sensors, plant and RRT")
    p.add_argument("--max-speed", type=float, default=None, metavar="MPS", help="speed cap")
    p.add_argument("--rear-sonars", action="store_true", help="use all 16 sonars, not the 8 front")
    p.add_argument("--time-limit", type=float, default=None, metavar="S", help="simulated s")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="draw the mission")
    add_scenario_flags(p)
    add_json_flag(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Load, run, report."""
    grid = load_map(args.map)
    world = load_world(args.world) if args.world else None
    start = resolve_pose(args.start, grid, "start")
    goal = resolve_pose(args.goal, grid, "goal", free=math.nan)  # judged on position only
    options = {"seed": args.seed} if args.planner in ("rrt", "rrtstar") else {}
    extra = {} if args.max_speed is None else {"max_speed_mps": args.max_speed}
    config = NavigatorConfig(
        planner=args.planner, planner_options=options, controller=args.controller,
        avoid=args.avoid, **extra,
    )  # fmt: skip
    localizer = scenario_localizer(args.localization, grid, start, args.seed)
    result = run_mission(grid, start, goal, config, world=world, plant=scenario_plant(args),
                         seed=args.seed, time_limit_s=args.time_limit,
                         rear_sonars=args.rear_sonars, localizer=localizer)  # fmt: skip
    if args.plot is not None:
        from server.commands._mission_plot import plot_mission

        title = f"{args.planner}, {args.controller}, avoid={args.avoid}"
        plot_mission(grid, world, result, args.plot, title)
        log.info("wrote %s", args.plot)
    summary = result.summary()
    if args.json:
        emit_json(summary)
    else:
        state = "reached the goal" if result.reached else f"failed: {result.reason}"
        print(
            f"{state} in {summary['time_s']:.1f} s; true pose {summary['true_error_m']} m from "
            f"the goal, localization error {summary['localization_error_m']} m; "
            f"{summary['path_length_m']:.2f} m driven, "
            f"{summary['replans']} replans, {summary['collisions']} collisions, "
            f"min clearance {summary['min_clearance_m']:.2f} m, "
            f"max tracking error {summary['max_track_error_m']:.2f} m"
        )
    return 0 if result.reached else 1
