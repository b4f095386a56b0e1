"""Hybrid A* on the warehouse: every start x goal heading pair of a few station pairs (the
office door, the aisles, the dock) solves with reverse, exactly free, of bounded curvature,
starting and ending on the poses asked (a subset of ``bench.planners --sweep-only``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.maps import load_map
from core.planning import plan
from core.planning.collision import GridChecker

MAPS = Path(__file__).resolve().parents[3] / "maps"
#: the robot circle and turning radius of the bench's sweep (bench/problems.py)
ROBOT_M, RADIUS_M = 0.30, 0.5
#: station pairs whose heading pairs took the most expansions before steps of r/2 (out of the
#: office through its door, from an aisle to the dock, between aisles)
PAIRS = [("dropoff_office", "dropoff_3"), ("pickup_5", "dock"), ("dropoff_2", "pickup_5")]
HEADINGS = [2 * math.pi * k / 8 for k in range(8)]


def _max_curvature(poses: np.ndarray) -> float:
    ds = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    dth = np.abs(np.angle(np.exp(1j * np.diff(poses[:, 2]))))
    moving = ds > 1e-9
    return float(np.max(2 * np.sin(dth[moving] / 2) / ds[moving]))


@pytest.mark.parametrize(("a", "b"), PAIRS)
def test_every_heading_pair_gives_a_free_path_of_bounded_curvature(a: str, b: str) -> None:
    grid = load_map(MAPS / "warehouse.yaml")
    inflated = grid.inflate(ROBOT_M)  # once, as plan(..., inflate_m=ROBOT_M) does per call
    checker = GridChecker(inflated)
    (ax, ay, _), (bx, by, _) = grid.stations[a], grid.stations[b]
    for ta in HEADINGS:
        for tb in HEADINGS:
            r = plan(
                inflated, (ax, ay, ta), (bx, by, tb), planner="hybrid_astar",
                turning_radius_m=RADIUS_M, reverse=True,
            )  # fmt: skip
            case = (a, ta, b, tb)
            assert checker.polyline_free(r.poses), case
            assert _max_curvature(r.poses) <= 1 / RADIUS_M + 1e-6, case
            assert r.poses[0, :2].tolist() == [ax, ay], case
            assert abs(math.remainder(r.poses[0, 2] - ta, 2 * math.pi)) < 1e-12, case
            assert r.poses[-1, :2] == pytest.approx([bx, by], abs=1e-9), case
            assert abs(math.remainder(r.poses[-1, 2] - tb, 2 * math.pi)) < 1e-9, case
