"""What one sonar Monte Carlo update costs: 500 particles, 16 sonars, the warehouse map.

A simulated P3-DX drives the warehouse's outer aisles (1 % encoder and slip noise, the
person and the low pallet of ``warehouse.world.yaml``) and its reports are recorded; then
the localizer replays them, timed per report after a JIT warm-up. Two gates: the default
(an update after 0.2 m or 5°) and an update at every SIP (the worst case). The target is
≤ 2 ms per SIP on average on this 2-core machine (the scouts of the kidnap test included;
``--scouts 0`` measures the filter without them). Each report is ``locate()`` then
``refine()``, as the console's loop runs them; the "pose" columns time ``locate()`` alone on the
reports with an update: the part the robot's command waits for (the scouts' kidnap test is in
``refine()``).

Usage: .venv/bin/python bench/localization_speed.py [--reports 1500] [--particles 500]
       [--scouts 250] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from core.geometry import Pose, angle_diff
from core.localization import MCLOptions, MonteCarloLocalizer
from core.localization.scouts import ScoutOptions
from core.maps import load_map, load_world
from core.messages import DriveCommand, Observation
from core.robot import P3DX
from core.sim.plant import PlantOptions
from core.sim.robot import MapWorld, SimulatedRobot
from core.sim.sonar import SonarOptions

MAPS = Path(__file__).resolve().parents[1] / "maps"
LOOP = ((22.0, 1.2), (22.0, 15.1), (1.1, 15.1), (1.1, 1.2))
START = Pose(1.1, 1.2, 0.0)


def record(reports: int, seed: int) -> tuple[list[Observation], list[Pose]]:
    """Drive the loop on the truth; the reports and the true poses."""
    grid = load_map(MAPS / "warehouse.yaml")
    world = MapWorld(grid, load_world(MAPS / "warehouse.world.yaml"))
    plant = PlantOptions(odom_noise_frac=0.01, slip_noise_frac=0.01)
    robot = SimulatedRobot(
        world, START, P3DX, plant, SonarOptions(poses=P3DX.sonar_poses), seed=seed
    )
    observations, truth, k = [], [], 0
    for _ in range(reports):
        t = robot.true_pose
        if math.hypot(LOOP[k % 4][0] - t.x, LOOP[k % 4][1] - t.y) < 0.3:
            k += 1
        gx, gy = LOOP[k % 4]
        e = angle_diff(math.atan2(gy - t.y, gx - t.x), t.theta)
        cmd = DriveCommand(0.5 * max(0.0, math.cos(e)) ** 4, max(-1.0, min(1.0, 1.5 * e)))
        observations.append(robot.step(cmd))
        truth.append(robot.true_pose)
    return observations, truth


def replay(
    observations: list[Observation], truth: list[Pose], options: MCLOptions
) -> dict[str, float]:
    """Time every report; split those that made a sensor update from those that did not."""
    grid = load_map(MAPS / "warehouse.yaml")
    warm = MonteCarloLocalizer(grid, P3DX, START, options, seed=0)
    for obs in observations[:50]:  # compile (or load from the numba cache) every kernel
        warm.locate(obs)
    mcl = MonteCarloLocalizer(grid, P3DX, START, options, seed=0)
    with_update, without, update_cpu, errors, cpu_ms, to_pose = [], [], [], [], [], []
    for obs, true_pose in zip(observations, truth, strict=True):
        before = mcl.updates
        c0, t0 = time.thread_time(), time.perf_counter()
        mcl.locate(obs)
        t1 = time.perf_counter()
        mcl.refine()  # what the console does once the command is out
        dt, dc = time.perf_counter() - t0, time.thread_time() - c0
        cpu_ms.append(dc * 1e3)
        if mcl.updates > before:
            with_update.append(dt * 1e3)
            update_cpu.append(dc * 1e3)
            to_pose.append((t1 - t0) * 1e3)
        else:
            without.append(dt * 1e3)
        errors.append(mcl.estimate.pose.distance_to(true_pose))
    all_ms = with_update + without
    return {
        "reports": len(all_ms),
        "updates": len(with_update),
        "update_ms_p50": float(np.median(with_update)),
        "update_ms_p95": float(np.percentile(with_update, 95)),
        "update_cpu_ms_p50": float(np.median(update_cpu)),
        "update_cpu_ms_p95": float(np.percentile(update_cpu, 95)),
        "update_to_pose_ms_p50": float(np.median(to_pose)),
        "update_to_pose_ms_p95": float(np.percentile(to_pose, 95)),
        "no_update_ms_p50": float(np.median(without)) if without else math.nan,
        "per_sip_ms_mean": float(np.mean(all_ms)),
        "per_sip_ms_p95": float(np.percentile(all_ms, 95)),
        "per_sip_cpu_ms_mean": float(np.mean(cpu_ms)),
        "error_m_p50": float(np.median(errors)),
        "error_m_p95": float(np.percentile(errors, 95)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--reports", type=int, default=1500, help="SIPs recorded (0.1 s each)")
    parser.add_argument("--particles", type=int, default=500)
    parser.add_argument("--seed", type=int, default=1, help="seed of the simulated robot")
    parser.add_argument(
        "--scouts",
        type=int,
        default=ScoutOptions().count,
        help="scouts of the kidnap test (0: off)",
    )
    parser.add_argument("--json", action="store_true", help="only JSON on stdout")
    args = parser.parse_args()
    observations, truth = record(args.reports, args.seed)
    gated = MCLOptions(particle_count=args.particles, scouts=ScoutOptions(count=args.scouts))
    every = replace(gated, update_min_d_m=0.0, update_min_a_rad=0.0)
    rows = {
        "gated": replay(observations, truth, gated),
        "every_sip": replay(observations, truth, every),
    }
    result = {
        "particles": args.particles,
        "scouts": args.scouts,
        "sonars": len(P3DX.sonar_poses),
        "gates": rows,
    }
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"{args.particles} particles, {args.scouts} scouts, {result['sonars']} sonars, "
        f"warehouse, {args.reports} SIPs"
    )
    cols = ("updates", "upd p50", "upd p95", "pose p50", "pose p95", "cpu p50", "cpu p95",
            "SIP mean", "SIP p95", "SIP cpu")  # fmt: skip
    print(f"{'gate':10s} " + " ".join(f"{c:>8s}" for c in cols) + "  err p50  err p95")
    for name, r in rows.items():
        print(
            f"{name:10s} {r['updates']:8d} {r['update_ms_p50']:6.3f}ms {r['update_ms_p95']:6.3f}ms "
            f"{r['update_to_pose_ms_p50']:6.3f}ms {r['update_to_pose_ms_p95']:6.3f}ms "
            f"{r['update_cpu_ms_p50']:6.3f}ms {r['update_cpu_ms_p95']:6.3f}ms "
            f"{r['per_sip_ms_mean']:6.3f}ms {r['per_sip_ms_p95']:6.3f}ms "
            f"{r['per_sip_cpu_ms_mean']:6.3f}ms "
            f"{r['error_m_p50']:7.3f}m {r['error_m_p95']:7.3f}m"
        )
    print(
        "(update = a report that weighed the cloud with the sonars, locate() and refine(); "
        "pose = its locate() alone, the part before the command; err = estimate vs truth)",
        file=sys.stderr,
    )


if __name__ == "__main__":
    main()
