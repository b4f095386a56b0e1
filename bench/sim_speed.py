"""How many times faster than real time the headless drive plant runs.

Usage: .venv/bin/python bench/sim_speed.py [--seconds 600] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from core.messages import DriveCommand
from core.sim import DiffDrivePlant, PlantOptions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=600.0, help="simulated seconds")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    plant = DiffDrivePlant(options=PlantOptions(odom_noise_frac=0.01, slip_noise_frac=0.01))
    cycles = round(args.seconds / plant.options.cycle_s)
    start = time.perf_counter()
    for i in range(cycles):
        plant.step(DriveCommand(0.4, 0.3 if (i // 50) % 2 else -0.3))
    wall = time.perf_counter() - start
    result = {
        "sim_s": args.seconds,
        "wall_s": wall,
        "realtime_factor": args.seconds / wall,
        "us_per_cycle": wall / cycles * 1e6,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{args.seconds:.0f} s simulated in {wall:.3f} s: {result['realtime_factor']:.0f}x "
            f"real time ({result['us_per_cycle']:.1f} us per 100 ms cycle)",
            file=sys.stderr,
        )


if __name__ == "__main__":
    main()
