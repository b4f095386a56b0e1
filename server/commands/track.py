"""``carga track``: run one reference with one controller on the simulated P3-DX."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

import numpy as np

from core.control.registry import CONTROLLERS, make_controller
from core.errors import InvalidParameter
from core.robot import P3DX
from core.scenarios.thesis import plant_description
from core.scenarios.tracking import COLUMNS, TrackingRun, run_tracking
from core.sim.plant import DiffDrivePlant
from core.trajectory import SHAPES, Reference, make_shape
from server.commands import summary
from server.commands._io import add_json_flag, emit_json, log, parse_floats
from server.commands._plant import add_plant_flags, plant_options, split_pairs


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``track`` sub-command."""
    p = sub.add_parser(
        "track",
        help=summary("track"),
        description="Track a line, circle, snail (limaçon) or rose on the simulated P3-DX "
        f"and report the tracking error. CSV columns: {', '.join(COLUMNS)}.",
    )
    p.add_argument("--shape", required=True, choices=SHAPES)
    size = p.add_mutually_exclusive_group()
    size.add_argument("--radius", type=float, default=None, help="size R of a formula shape (m)")
    size.add_argument(
        "--to",
        type=lambda s: parse_floats(s, (2,), "--to"),
        default=None,
        metavar="X,Y",
        help="end point of a line (m), default 3,0",
    )
    p.add_argument("--duration", type=float, required=True, help="duration T (s)")
    p.add_argument("--controller", default="pid", choices=sorted(CONTROLLERS))
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="controller parameter (repeatable)",
    )
    add_plant_flags(p)
    p.add_argument("--plot", default=None, metavar="PNG", help="write the three-panel plot")
    p.add_argument("--csv", default=None, metavar="CSV", help="write the run, one row a cycle")
    add_json_flag(p)
    p.set_defaults(run=run)


def reference_from_args(args: argparse.Namespace) -> Reference:
    """The reference the flags describe."""
    if args.shape == "line" and args.radius is not None:
        raise InvalidParameter("a line takes --to X,Y, not --radius")
    if args.shape != "line" and args.to is not None:
        raise InvalidParameter(f"a {args.shape} takes --radius R, not --to")
    try:
        return make_shape(
            args.shape,
            args.duration,
            1.0 if args.radius is None else args.radius,
            (3.0, 0.0) if args.to is None else args.to,
        )
    except ValueError as err:
        raise InvalidParameter(str(err)) from None


def write_csv(run: TrackingRun, path: str) -> None:
    """The run as CSV with the :data:`~core.scenarios.tracking.COLUMNS` header."""
    np.savetxt(path, run.table(), delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.6g")


def run(args: argparse.Namespace) -> int:
    ref = reference_from_args(args)
    options = plant_options(args)
    params = split_pairs(args.param, "--param")
    plant = DiffDrivePlant(P3DX, options)
    ctl = make_controller(args.controller, P3DX, options.cycle_s, params)
    log.debug("tracking %s for %.1f s with %s", args.shape, args.duration, args.controller)
    result = run_tracking(ref, ctl, plant)
    metrics = dataclasses.asdict(result.metrics())
    if args.csv:
        write_csv(result, args.csv)
    if args.plot:
        from server.commands._plot import plot_run

        plot_run(result, args.plot, f"{args.shape} T={args.duration:g} s, {args.controller}")
    out: dict[str, Any] = {
        "ok": True,
        "shape": args.shape,
        "duration_s": args.duration,
        "controller": args.controller,
        "params": params,
        "plant": plant_description(options),
        "metrics": metrics,
        "csv": args.csv,
        "plot": args.plot,
    }
    if args.json:
        emit_json(out)
        return 0
    print(f"{args.shape} T={args.duration:g} s with {args.controller} (odometric error):")
    for key, value in metrics.items():
        print(f"  {key:22s} {value:.4f}")
    for what in ("csv", "plot"):
        if out[what]:
            print(f"  wrote {out[what]}")
    return 0
