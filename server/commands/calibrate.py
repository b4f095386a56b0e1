"""``carga calibrate umbmark``: UMBmark on the simulated P3-DX, with the ARIA corrections."""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

from core.calibration.square import PoseTruth, SquareOptions, run_squares
from core.calibration.umbmark import (
    AriaCorrection,
    SquareRun,
    UMBmarkEstimate,
    aria_corrections,
    estimate_errors,
)
from core.robot import P3DX
from core.sim.plant import PLANT_PROFILES, DiffDrivePlant, plant_profile
from server.commands import summary
from server.commands._io import add_json_flag, emit_json, log
from server.commands._plant import add_plant_flags, plant_options


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``calibrate`` sub-command and its ``umbmark`` procedure."""
    p = sub.add_parser(
        "calibrate",
        help=summary("calibrate"),
        description="Odometry calibration procedures.",
    )
    procs = p.add_subparsers(dest="procedure", required=True, metavar="PROCEDURE")
    u = procs.add_parser(
        "umbmark",
        help="bidirectional square test: E_d, E_b and the DriftFactor/RevCount corrections",
        description="Drive --runs squares clockwise and as many counter-clockwise by odometry "
        "on the simulated P3-DX, compare each true return with the odometric one, and estimate "
        "the wheel-diameter ratio E_d and the track scale E_b (Borenstein & Feng's UMBmark), "
        "beside the simulator's true values, with the ARIA parameters that correct them. "
        "Progress goes to stderr.",
    )
    u.add_argument("--profile", default="uncalibrated", choices=tuple(PLANT_PROFILES),
                   help="simulated plant (default uncalibrated)")  # fmt: skip
    u.add_argument("--runs", type=int, default=5, help="squares per direction (default 5)")
    u.add_argument("--seed", type=int, default=0, help="seeds the plant's noise")
    u.add_argument("--side-m", type=float, default=4.0, help="side of the square (default 4)")
    u.add_argument("--speed-mps", type=float, default=0.3, help="speed on the legs")
    u.add_argument("--axes", default="xy", choices=("x", "xy"),
                   help="return-error axes to read (x: the paper's; default xy)")  # fmt: skip
    u.add_argument("--model", default="exact", choices=("exact", "paper"),
                   help="exact square geometry (default) or the paper's first order")  # fmt: skip
    u.add_argument("--drift-factor", type=int, default=0,
                   help="the robot's current DriftFactor (CONFIG), default 0")  # fmt: skip
    u.add_argument("--rev-count", type=int, default=None,
                   help="the robot's current RevCount (CONFIG), to print the new one")  # fmt: skip
    add_plant_flags(u)
    add_json_flag(u)
    u.set_defaults(run=run_umbmark)


def _progress(total: int) -> Any:
    def report(run: SquareRun) -> None:
        done = 2 * run.index + (1 if run.direction == "cw" else 2)
        ex, ey = run.error_m
        log.info(f"square {done}/{total} {run.direction:>3}: return error x={ex:+.3f} "
                 f"y={ey:+.3f} m")  # fmt: skip

    return report


def run_umbmark(args: argparse.Namespace) -> int:
    """Entry point of ``carga calibrate umbmark``."""
    options = dataclasses.replace(
        plant_options(args, base=plant_profile(args.profile)), seed=args.seed
    )
    square = SquareOptions(side_m=args.side_m, speed_mps=args.speed_mps)
    plant = DiffDrivePlant(P3DX, options)
    log.info(f"UMBmark on the simulated P3-DX ({args.profile}, seed {args.seed}): "
             f"{args.runs} squares each way of {args.side_m:g} m")  # fmt: skip
    truth = PoseTruth(lambda: plant.true_pose)
    runs = run_squares(plant.step, truth, args.runs, square, _progress(2 * args.runs))
    est = estimate_errors(runs, args.side_m, P3DX.track_m, args.axes, args.model)
    paper = estimate_errors(runs, args.side_m, P3DX.track_m, "x", "paper")
    fix = aria_corrections(est.e_d, est.e_b, P3DX.track_m, args.drift_factor, args.rev_count)
    true = {"e_d": options.wheel_diameter_ratio, "e_b": options.track_scale}
    if args.json:
        emit_json(
            {
                "ok": True,
                "robot": "sim",
                "profile": args.profile,
                "seed": args.seed,
                "runs": args.runs,
                "side_m": args.side_m,
                "axes": args.axes,
                "model": args.model,
                "estimate": dataclasses.asdict(est),
                "paper": {"e_d": paper.e_d, "e_b": paper.e_b},
                "true": true,
                "corrections": dataclasses.asdict(fix),
                "squares": [{**dataclasses.asdict(r), "error_m": r.error_m} for r in runs],
            }
        )
        return 0
    _print_report(est, paper, true, fix, args.drift_factor)
    return 0


def _print_report(
    est: UMBmarkEstimate,
    paper: UMBmarkEstimate,
    true: dict[str, float],
    fix: AriaCorrection,
    drift_factor: int,
) -> None:
    (xc, yc), (xa, ya) = est.centroid_cw_m, est.centroid_ccw_m
    print(f"centres of gravity: cw x={xc:+.3f} y={yc:+.3f} m, ccw x={xa:+.3f} y={ya:+.3f} m; "
          f"E_max,syst {est.e_max_syst_m:.3f} m")  # fmt: skip
    print(f"{'':6}{'estimated':>22}{'paper (x, 1st order)':>24}{'simulator':>12}")
    for name, value, se, first in (
        ("E_d", est.e_d, est.e_d_stderr, paper.e_d),
        ("E_b", est.e_b, est.e_b_stderr, paper.e_b),
    ):
        spread = f" ± {se:.5f}" if math.isfinite(se) else ""
        print(f"{name:6}{value:>13.5f}{spread:<9}{first:>24.5f}{true[name.lower()]:>12.5f}")
    print("ARIA corrections (CONFIG fields; source and sign assumption: core.calibration.umbmark):")
    print(f"  DriftFactor {drift_factor} -> {fix.drift_factor}  (left count × (1 + DF/8192))")
    rev = f"{fix.rev_count}" if fix.rev_count is not None else "pass --rev-count N for the value"
    print(f"  RevCount    × {fix.rev_count_scale:.5f}  ({rev})")
    print(f"  track for carga's kinematics: {fix.track_m:.4f} m")
