"""The BARN benchmark with a simulated P3-DX: courses, a run, the challenge's score.

A course is read from the derived map (``bench/data/barn``, see its README): every occupied
0.15 m cell is a cylinder of 0.075 m radius, drawn at 0.05 m into the true world. ``mapped``
hands the navigator that grid; ``mapless`` an empty one of the same extent (sonar and odometry
only, as the challenge's laser-only stacks). A run follows the challenge's rules: success
within 1 m of the goal, the end at the first collision or after 100 s.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from core.errors import CargaError
from core.geometry import Pose
from core.localization.base import Localizer
from core.maps.grid import OccupancyGrid
from core.maps.io import load_map
from core.maps.world import Obstacle, World
from core.nav.navigator import NavigatorConfig
from core.planning.base import check_reachable
from core.robot import P3DX, RobotModel
from core.scenarios.episode import EpisodeSetup, StepView, Stop, run_episode
from core.scenarios.judge import StationTolerance, json_number
from core.sim.plant import PlantOptions

Mode = Literal["mapped", "mapless"]
#: The challenge's public test worlds.
PUBLIC_TEST_WORLDS: tuple[int, ...] = tuple(range(0, 300, 6))
CYLINDER_RADIUS_M = 0.075
CELL_M = 0.15
RESOLUTION_M = 0.05
SUCCESS_RADIUS_M = 1.0
TIME_LIMIT_S = 100.0
#: The challenge judges the position only (any heading).
BARN_TOLERANCE = StationTolerance(xy_m=SUCCESS_RADIUS_M, theta_rad=math.pi)
#: The challenge's reference speed for the optimal time (m/s).
REFERENCE_SPEED_MPS = 2.0


@dataclass(frozen=True)
class BarnCourse:
    """One BARN world.

    Args:
        index: the world number (0-299).
        grid: the true course at 0.05 m (cylinders drawn as discs).
        world: the cylinders as obstacles.
        start, goal: the challenge's start (heading +y) and goal.
        optimal_time_s: the challenge's optimal time.
        path: (N, 2) the official path in world metres.
    """

    index: int
    grid: OccupancyGrid
    world: World
    start: Pose
    goal: Pose
    optimal_time_s: float
    path: NDArray[np.float64]


def load_course(data_dir: Path | str, index: int) -> BarnCourse:
    """Read world ``index`` from a BARN data directory (maps/, path_files/, barn_index.json)."""
    root = Path(data_dir)
    meta = json.loads((root / "barn_index.json").read_text(encoding="utf-8"))
    facts = {w["world"]: w for w in meta["worlds"]}
    if index not in facts:
        raise CargaError(
            f"BARN world {index} is not in {root}; it holds {', '.join(map(str, sorted(facts)))}"
        )
    coarse = load_map(root / "maps" / f"barn_{index:03d}.yaml")
    iy, ix = np.nonzero(coarse.occupied())
    cx = coarse.origin_xy[0] + (ix + 0.5) * coarse.resolution_m
    cy = coarse.origin_xy[1] + (iy + 0.5) * coarse.resolution_m
    cylinders = tuple(
        Obstacle(f"c{k}", "circle", float(x), float(y), 1.0, radius_m=CYLINDER_RADIUS_M)
        for k, (x, y) in enumerate(zip(cx, cy, strict=True))
    )
    world = World(cylinders, name=f"barn_{index:03d}")
    ny = round(coarse.height_m / RESOLUTION_M)
    nx = round(coarse.width_m / RESOLUTION_M)
    empty = OccupancyGrid.from_array(
        np.zeros((ny, nx), dtype=bool), RESOLUTION_M, coarse.origin_xy, name=world.name
    )
    cells = np.load(root / "path_files" / f"path_{index}.npy")
    path = np.stack([-4.425 + CELL_M * cells[:, 0], 5.175 + CELL_M * cells[:, 1]], axis=1)
    (sx, sy), (gx, gy) = meta["start_xy"], meta["goal_xy"]
    return BarnCourse(
        index=index,
        grid=world.rasterise(empty),
        world=world,
        start=Pose(sx, sy, math.pi / 2),
        goal=Pose(gx, gy, math.pi / 2),
        optimal_time_s=float(facts[index]["challenge_optimal_time_s"]),
        path=path.astype(np.float64),
    )


def score(success: bool, time_s: float, optimal_time_s: float) -> float:
    """The challenge's score of one run: success × t_opt / clip(t, 2 t_opt, 8 t_opt)."""
    if not success:
        return 0.0
    t = min(max(time_s, 2.0 * optimal_time_s), 8.0 * optimal_time_s)
    return optimal_time_s / t


def bottleneck_m(grid: OccupancyGrid, start: Pose, goal: Pose) -> float:
    """The widest way through: the largest clearance (m, centre of a disc to the nearest
    obstacle cell's edge) with which a disc can still get from ``start`` to ``goal``."""
    lo, hi = 0.0, 1.0
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        grown = grid.inflate(mid + 0.5 * grid.resolution_m)  # centre distances; edge = −½ cell
        try:
            if not (grown.is_free(start.x, start.y) and grown.is_free(goal.x, goal.y)):
                raise CargaError("start or goal blocked")
            check_reachable(grown, start, goal)
            lo = mid
        except CargaError:
            hi = mid
    return lo


@dataclass(frozen=True)
class BarnRun:
    """The outcome of one run.

    Args:
        world: the world number.
        success: came within 1 m of the goal.
        collided: touched a cylinder (the run ended there).
        timed_out: 100 s passed.
        time_s: time of success, collision or the end.
        score: the challenge's score of the run.
        reason: why it failed ('' on success).
        replans: the navigator's replans.
        true_path: (n, 2) true positions.
        true_error_m: true position to the goal at the end.
        localization_error_m: the navigator's estimate to the true position at the end.
    """

    world: int
    success: bool
    collided: bool
    timed_out: bool
    time_s: float
    score: float
    reason: str
    replans: int
    true_path: NDArray[np.float64]
    true_error_m: float = math.nan
    localization_error_m: float = math.nan

    def row(self) -> dict[str, Any]:
        """The per-world JSON entry."""
        return {
            "world": self.world,
            "success": self.success,
            "collided": self.collided,
            "timed_out": self.timed_out,
            "time_s": round(self.time_s, 2),
            "score": round(self.score, 4),
            "replans": self.replans,
            "reason": self.reason,
            "true_error_m": json_number(self.true_error_m),
            "localization_error_m": json_number(self.localization_error_m),
        }


def barn_config(mode: Mode, base: NavigatorConfig | None = None) -> NavigatorConfig:
    """The navigator settings for a BARN run: the defaults (A*), the goal counting within 1 m.

    The narrowest way through any of the 50 public worlds leaves 0.375 m from its centre line
    to the cylinders (measured with :func:`bottleneck_m`; it is the generator's 5 × 5 free
    window), so the P3-DX's 0.25 m radius plus the default inflation fits everywhere.
    """
    cfg = base or NavigatorConfig(planner="astar")
    return replace(cfg, goal_tolerance_m=SUCCESS_RADIUS_M)


def run_course(
    course: BarnCourse,
    mode: Mode,
    config: NavigatorConfig | None = None,
    seed: int = 0,
    model: RobotModel = P3DX,
    plant: PlantOptions | None = None,
    localizer: Localizer | None = None,
) -> BarnRun:
    """One run of the course under the challenge's rules, judged on the true pose."""
    known = course.grid if mode == "mapped" else course.grid.with_cells(
        np.zeros_like(course.grid.cells)
    )  # fmt: skip
    goal = course.goal

    def rules(view: StepView) -> Stop | None:
        p = view.true_pose
        if view.robot.collisions.count:
            return Stop(False, f"collision at ({p.x:.2f}, {p.y:.2f})")
        if math.hypot(p.x - goal.x, p.y - goal.y) <= SUCCESS_RADIUS_M:
            return Stop(True, "")
        return None

    setup = EpisodeSetup(
        known, course.start, (goal,), config=barn_config(mode, config), true_grid=course.grid,
        model=model, plant=plant, seed=seed, time_limit_s=TIME_LIMIT_S, record_hits=False,
        tolerance=BARN_TOLERANCE,
    )  # fmt: skip
    ep = run_episode(setup, localizer, rules)
    leg = ep.legs[0]
    success = leg.verdict.reached
    collided = ep.stop is not None and not ep.stop.reached
    timed_out = not success and not collided and leg.verdict.reason.startswith("time limit")
    t = leg.t_end_s
    reason = leg.verdict.reason
    if not success and not collided and not timed_out and leg.t_end_s == 0.0:
        reason = f"no plan: {reason}"
    path = np.vstack([[course.start.x, course.start.y], ep.true_path[:, :2]])
    if leg.t_end_s == 0.0:
        path = path[:1]
    return BarnRun(
        course.index, success, collided, timed_out, t, score(success, t, course.optimal_time_s),
        reason, leg.replans, path, leg.verdict.error_xy_m, leg.localization_error_m,
    )  # fmt: skip
