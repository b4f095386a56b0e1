"""``carga design``: pole-placement PID and 2-DOF (PI-PD) gains from a process model."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from core.control.design import (
    MODEL_KINDS,
    ProcessModel,
    design_pid,
    design_two_dof,
    thesis_pid,
    thesis_two_dof,
)
from core.errors import InvalidParameter
from server.commands import summary
from server.commands._io import add_json_flag, emit_json

#: What the thesis printed (eq. 66, 80-84), to print beside the reproduction.
THESIS_PRINTED = {
    "pid": {"kp": 0.64, "ti_s": 2.42, "td_s": 0.65},
    "pid2dof": {"kp": 2.99, "ti_s": 1.25, "td_s": 0.20, "beta": 0.21, "gamma": 0.0},
}


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``design`` sub-command."""
    p = sub.add_parser(
        "design",
        help=summary("design"),
        description="Pole placement for a process model (ζ and 2 % settling time give the "
        "dominant pair; a third pole for third-order loops). '--model thesis' replays the "
        "thesis' own arithmetic on its model 48.82/(τs+1).",
    )
    p.add_argument("--model", required=True, choices=("thesis", *MODEL_KINDS))
    p.add_argument("--gain", type=float, default=1.0, help="K (default 1)")
    p.add_argument("--tau", type=float, default=0.25, help="τ (s, default 0.25)")
    p.add_argument("--tau2", type=float, default=0.0, help="τ₂ of a second-order model (s)")
    p.add_argument("--delay", type=float, default=0.0, help="dead time (s), lumped into τ")
    p.add_argument("--zeta", type=float, default=1.0, help="damping ratio (default 1)")
    p.add_argument("--settling-s", type=float, default=5.0, help="settling time (default 5)")
    p.add_argument("--pole", type=float, default=None, help="third pole (1/s)")
    add_json_flag(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out: dict[str, Any]
    try:
        if args.model == "thesis":
            out = {
                "model": "thesis",
                "pid": dataclasses.asdict(thesis_pid(zeta=args.zeta, settling_s=args.settling_s)),
                "pid2dof": dataclasses.asdict(
                    thesis_two_dof(zeta=args.zeta, settling_s=args.settling_s)
                ),
                "thesis_printed": THESIS_PRINTED,
            }
        else:
            model = ProcessModel(args.model, args.gain, args.tau, args.tau2, args.delay)
            spec = (model, args.zeta, args.settling_s, args.pole)
            out = {
                "model": dataclasses.asdict(model),
                "pid": dataclasses.asdict(design_pid(*spec)),
                "pid2dof": dataclasses.asdict(design_two_dof(*spec)),
            }
    except ValueError as err:
        raise InvalidParameter(str(err)) from None
    if args.json:
        emit_json({"ok": True, **out})
        return 0
    print(f"model: {out['model']}")
    for name in ("pid", "pid2dof"):
        gains = "  ".join(f"{k}={v:.2f}" for k, v in out[name].items())
        print(f"  {name:8s} {gains}")
        if args.model == "thesis":
            printed = "  ".join(f"{k}={v:.2f}" for k, v in THESIS_PRINTED[name].items())
            print(f"  {'printed':8s} {printed}")
    return 0
