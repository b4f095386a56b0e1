"""``carga bench shift``: consecutive transport legs on the warehouse map, judged on the truth."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from core.errors import InvalidOption
from core.maps import load_map
from core.scenarios.shift import ShiftResult, run_shift
from core.sim.plant import plant_profile
from server.commands._io import add_json_flag, emit_json, log
from server.commands._scenario import add_scenario_flags
from server.data import builtin_map

#: The warehouse map shipped with the project (its stations are the shift's).
WAREHOUSE_MAP = builtin_map("warehouse.yaml")


def register_shift(bench: argparse._SubParsersAction) -> None:
    """Add ``bench shift``."""
    p = bench.add_parser(
        "shift",
        help="N consecutive transport legs between the warehouse stations, one drive",
        description="One robot, one continuous drive (odometry never reset): pickup → drop-off "
        "→ pickup … between the map's stations, new unmapped obstacles on each leg's route (as "
        "in bench missions), 16 sonars. A leg counts only if the TRUE pose ends within 0.15 m "
        "and 10° of its station. --kidnap-at-s carries the robot 3 m while it drives.",
    )
    p.add_argument("--legs", type=int, default=20, help="number of legs")
    p.add_argument("--seed", type=int, default=1, help="draws stations, obstacles and noise")
    p.add_argument("--map", type=Path, default=WAREHOUSE_MAP, help="map with pickup_*/dropoff_*")
    p.add_argument(
        "--kidnap-at-s", type=float, default=None, metavar="S",
        help="carry the robot 3 m at this robot time (the kidnapped-robot test)",
    )  # fmt: skip
    p.add_argument(
        "--plot", type=Path, default=None, metavar="PNG",
        help="also run the other localizer and plot localization error vs distance",
    )  # fmt: skip
    add_scenario_flags(p, localization="mcl")
    add_json_flag(p)
    p.set_defaults(run=run_shift_command)


def _one(args: argparse.Namespace, localization: str) -> tuple[ShiftResult, float]:
    grid = load_map(args.map)
    t0 = time.perf_counter()

    def progress(leg: int, total: int) -> None:
        log.info("shift (%s) leg %d/%d (%.0f s)", localization, leg + 1, total,
                 time.perf_counter() - t0)  # fmt: skip

    result = run_shift(grid, args.legs, args.seed, localization,  # type: ignore[arg-type]
                       plant_profile(args.plant), kidnap_at_s=args.kidnap_at_s,
                       progress=progress)  # fmt: skip
    return result, time.perf_counter() - t0


def run_shift_command(args: argparse.Namespace) -> int:
    """Run the shift, print (or emit) the summary, optionally plot both localizers."""
    if args.legs < 1:
        raise InvalidOption(f"--legs must be at least 1; got {args.legs}")
    result, wall_s = _one(args, args.localization)
    out = result.summary(wall_s)
    if args.plot is not None:
        from server.commands._shift_plot import plot_localization_error

        other = "odometry" if args.localization == "mcl" else "mcl"
        runs = {args.localization: result, other: _one(args, other)[0]}
        title = f"{args.legs} legs, seed {args.seed}, {args.plant} plant"
        plot_localization_error(runs, args.plot, title)
        log.info("wrote %s", args.plot)
    if args.json:
        emit_json(out)
        return 0
    print(
        f"{out['legs']} legs ({args.localization}, {args.plant} plant): {out['reached']} reached "
        f"on the truth, {out['collisions']} collisions, {out['distance_m']} m driven; true error "
        f"{out['true_error_m']}; localization error {out['localization_error_m']}; "
        f"{out['wall_s']} s wall"
    )
    for f in out["failures"]:
        print(f"  leg {f['leg']} → {f['goal']}: {f['reason']}")
    if "kidnap" in out:
        print(f"  kidnap: {out['kidnap']}")
    return 0
