"""``carga ident``: fit the thesis' process models to a logged run (e.g. ``carga track --csv``)."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

import numpy as np

from core.control.design import MODEL_KINDS
from core.control.ident import fit_model
from core.errors import InvalidParameter
from server.commands import summary
from server.commands._io import add_json_flag, emit_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``ident`` sub-command."""
    p = sub.add_parser(
        "ident",
        help=summary("ident"),
        description="Fit process models (lag, integrator_lag, second_order, each with a dead "
        "time) to one input and one output column of a CSV with a header row, sampled "
        "uniformly; a 't_s' column gives the sample time. The CSV of 'carga track' is valid "
        "input: by default the commanded world velocity cmd_vx_mps in and the odometric "
        "odom_x_m out, as the thesis identified its plant (ch. 4.1).",
    )
    p.add_argument("--csv", required=True, help="the log")
    p.add_argument("--input", default="cmd_vx_mps", help="input column (default cmd_vx_mps)")
    p.add_argument("--output", default="odom_x_m", help="output column (default odom_x_m)")
    p.add_argument("--dt", type=float, default=None, help="sample time (s) if no t_s column")
    p.add_argument(
        "--model",
        action="append",
        choices=MODEL_KINDS,
        help="model kind (repeatable; default integrator_lag and second_order, the thesis')",
    )
    p.add_argument("--no-delay", action="store_true", help="fit without a dead time")
    add_json_flag(p)
    p.set_defaults(run=run)


def _load(path: str, columns: tuple[str, ...]) -> dict[str, np.ndarray]:
    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
    except OSError as err:
        raise InvalidParameter(f"cannot read {path}: {err}") from None
    names = data.dtype.names or ()
    missing = [c for c in columns if c and c not in names]
    if missing:
        raise InvalidParameter(
            f"{path} has no column(s) {', '.join(missing)}; it has {', '.join(names)}"
        )
    return {c: np.atleast_1d(data[c]) for c in names}


def run(args: argparse.Namespace) -> int:
    cols = _load(args.csv, (args.input, args.output))
    dt = args.dt
    if dt is None:
        if "t_s" not in cols:
            raise InvalidParameter("the log has no t_s column: give the sample time with --dt")
        dt = float(np.median(np.diff(cols["t_s"])))
    kinds = args.model or ["integrator_lag", "second_order"]
    fits: list[dict[str, Any]] = []
    for kind in kinds:
        try:
            res = fit_model(cols[args.input], cols[args.output], dt, kind, not args.no_delay)
        except ValueError as err:
            raise InvalidParameter(str(err)) from None
        fits.append(
            {**dataclasses.asdict(res.model), "fit_percent": res.fit_percent, "rms": res.rms_error}
        )
    if args.json:
        emit_json({"ok": True, "input": args.input, "output": args.output, "dt_s": dt,
                   "models": fits})  # fmt: skip
        return 0
    print(f"{args.output} from {args.input}, dt = {dt:g} s:")
    for f in fits:
        extra = f" tau2={f['tau2_s']:.4g} s" if f["kind"] == "second_order" else ""
        print(
            f"  {f['kind']:15s} K={f['gain']:.4g} tau={f['tau_s']:.4g} s{extra} "
            f"delay={f['delay_s']:.3f} s  fit {f['fit_percent']:.2f} %"
        )
    return 0
