"""``carga plan``: plan a path on a map file with one of the planners."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from core.maps import OccupancyGrid, load_map
from core.planning import PLANNERS, PlanResult, plan
from core.robot import P3DX
from server.commands import summary
from server.commands._io import (
    add_json_flag,
    emit_json,
    log,
    pose_or_station_arg,
    resolve_station,
)
from server.commands._numba import start_numba_without_scipy_blas


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plan`` sub-command."""
    p = sub.add_parser(
        "plan",
        help=summary("plan"),
        description="Plan a collision-free path on a map file (ROS YAML, image, MobileSim or "
        "Moving AI .map). The map is inflated by --inflate (default: the P3-DX radius).",
    )
    p.add_argument("--map", required=True, type=Path, help="map file")
    p.add_argument("--resolution", type=_finite, default=None, help="m/pixel for a bare image")
    p.add_argument("--start", required=True, type=pose_or_station_arg, metavar="X,Y[,TH]|STATION")
    p.add_argument("--goal", required=True, type=pose_or_station_arg, metavar="X,Y[,TH]|STATION")
    p.add_argument("--planner", default="astar", choices=sorted(PLANNERS))
    p.add_argument("--connect", type=int, choices=(1, 2, 3), default=None, help="A*: 8/16/32")
    p.add_argument(
        "--inflate", type=_finite, default=P3DX.radius_m, metavar="M", help="obstacle growth (m)"
    )
    p.add_argument("--seed", type=int, default=None, help="RNG seed (RRT, RRT*)")
    p.add_argument("--time-limit", type=_finite, default=None, metavar="S", help="budget (s)")
    p.add_argument(
        "--turning-radius", type=_finite, default=None, metavar="M", help="Hybrid A*, Dubins RRT"
    )
    p.add_argument("--dubins", action="store_true", help="RRT/RRT*: Dubins edges")
    p.add_argument("--reverse", action="store_true", help="Hybrid A*: allow reversing")
    p.add_argument("--smooth", action="store_true", help="shortcut a polyline path")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="draw map and path")
    add_json_flag(p)
    p.set_defaults(run=run)


def _options(args: argparse.Namespace) -> dict[str, Any]:
    opts: dict[str, Any] = {"inflate_m": args.inflate}
    for key, value in (
        ("connect", args.connect),
        ("seed", args.seed),
        ("time_limit_s", args.time_limit),
        ("turning_radius_m", args.turning_radius),
    ):
        if value is not None:
            opts[key] = value
    if args.dubins:
        opts["steering"] = "dubins"
    if args.reverse:
        opts["reverse"] = True
    if args.smooth:
        opts["smooth"] = True
    return opts


def plot_plan(grid: OccupancyGrid, result: PlanResult, inflate_m: float, path: Path) -> None:
    """Write a PNG of the map (inflation shaded) with the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x0, y0 = grid.origin_xy
    extent = (x0, x0 + grid.width_m, y0, y0 + grid.height_m)
    shade = grid.occupied().astype(float)
    if inflate_m > 0:
        shade = 0.35 * grid.inflate(inflate_m).occupied() + 0.65 * shade
    fig, ax = plt.subplots(figsize=(7, 7 * grid.height_m / max(grid.width_m, 1e-9) + 0.5))
    ax.imshow(shade, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1)
    ax.plot(result.poses[:, 0], result.poses[:, 1], "tab:red", lw=1.5)
    ax.plot(*result.poses[0, :2], "go")
    ax.plot(*result.poses[-1, :2], "bx")
    ax.set(
        xlabel="x (m)",
        ylabel="y (m)",
        title=f"{result.planner}: {result.length_m:.2f} m in {result.time_s * 1e3:.0f} ms",
    )
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Load the map, plan, print the result."""
    start_numba_without_scipy_blas()  # a plan needs no SciPy (see server.commands._numba)
    grid = load_map(args.map, resolution_m=args.resolution)
    start = resolve_station(args.start, grid, "start")
    goal = resolve_station(args.goal, grid, "goal")
    result = plan(grid, start, goal, planner=args.planner, **_options(args))
    if args.plot is not None:
        plot_plan(grid, result, args.inflate, args.plot)
        log.info("wrote %s", args.plot)
    if args.json:
        emit_json(
            {
                "ok": True,
                "planner": result.planner,
                "length_m": result.length_m,
                "poses": result.poses,
                "time_s": result.time_s,
                "stats": result.stats,
            }
        )
    else:
        print(
            f"{result.planner}: {result.length_m:.3f} m, {len(result.poses)} poses, "
            f"{result.time_s * 1e3:.1f} ms"
        )
    return 0
