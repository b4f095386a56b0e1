"""Run one navigation mission offline: a navigator driving a simulated robot in a true world.

Shared by ``carga mission``, ``carga experiment courtyard``, the mission benchmarks and tests;
the driving is :func:`core.scenarios.episode.run_episode` with one goal, judged on the truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose
from core.localization.base import Localizer
from core.maps.grid import OccupancyGrid
from core.maps.world import World
from core.nav.navigator import NavigatorConfig
from core.robot import P3DX, RobotModel
from core.scenarios.episode import EpisodeResult, EpisodeSetup, run_episode
from core.scenarios.judge import StationTolerance, json_number
from core.sim.plant import PlantOptions
from core.sim.sonar import SonarOptions

#: Robot time into a mission at which the start's cloud is judged settled: the filter starts
#: from the start pose with the operator's spread (0.25 m, 15°) and converges during the first
#: turn on the spot and metre of driving, within 2-6 s in the randomized missions; a cloud
#: that settled on a wrong pose is still off at this time.
SETTLE_CHECK_S = 10.0


@dataclass(frozen=True)
class MissionResult:
    """The outcome of a mission and what is needed to plot it.

    Args:
        reached: the navigator arrived and the true pose is within the station tolerance.
        reason: why it failed ('' when reached).
        time_s: simulated time until arrival (or the end).
        path_length_m: length of the path the robot really drove.
        planned_length_m: length of the first plan.
        collisions: contacts with the true world.
        min_clearance_m: closest the footprint came to any true obstacle.
        max_track_error_m: largest reference-to-estimate distance while moving.
        replans: how often the navigator replanned.
        true_path: (n, 3) true poses; odom_path: (n, 3) odometric poses.
        plans: every path the navigator followed, first one first.
        sonar_hits: (m, 2) world points of the sonar echoes.
        events: (t_s, kind, detail) of every navigator event.
        marked: the obstacle layer's cells at the end (costmap avoidance).
        true_error_m: true position to the goal at the end.
        true_heading_error_rad: |true heading − goal heading| at the end (NaN: free heading).
        localization_error_m: the navigator's estimate to the true position at the end.
        nav_status: what the navigator said at the end (``arrived`` even when the truth
            says the goal was missed).
        est_path: (n, 3) the localized poses.
        max_localization_error_m: the estimate's largest distance to the true position.
        settle_error_m: the estimate to the true position :data:`SETTLE_CHECK_S` into the
            mission (at the end of a shorter one): how well the start's cloud settled.
        lost_s: robot time the localizer said ``lost``.
    """

    reached: bool
    reason: str
    time_s: float
    path_length_m: float
    planned_length_m: float
    collisions: int
    min_clearance_m: float
    max_track_error_m: float
    replans: int
    true_path: NDArray[np.float64] = field(repr=False)
    odom_path: NDArray[np.float64] = field(repr=False)
    plans: list[NDArray[np.float64]] = field(repr=False, default_factory=list)
    sonar_hits: NDArray[np.float64] = field(repr=False, default_factory=lambda: np.zeros((0, 2)))
    events: list[tuple[float, str, str]] = field(default_factory=list)
    marked: NDArray[np.bool_] | None = field(repr=False, default=None)
    true_error_m: float = math.nan
    true_heading_error_rad: float = math.nan
    localization_error_m: float = math.nan
    nav_status: str = ""
    est_path: NDArray[np.float64] | None = field(repr=False, default=None)
    max_localization_error_m: float = math.nan
    settle_error_m: float = math.nan
    lost_s: float = 0.0

    def summary(self) -> dict[str, Any]:
        """The JSON fields of ``carga mission --json``."""
        truth = {
            "true_error_m": self.true_error_m,
            "true_heading_error_rad": self.true_heading_error_rad,
            "localization_error_m": self.localization_error_m,
            "max_localization_error_m": self.max_localization_error_m,
            "settle_error_m": self.settle_error_m,
        }
        return {
            "reached": self.reached,
            "reason": self.reason,
            "time_s": round(self.time_s, 2),
            "path_length_m": round(self.path_length_m, 3),
            "collisions": self.collisions,
            "min_clearance_m": round(self.min_clearance_m, 3),
            "max_track_error_m": round(self.max_track_error_m, 3),
            "replans": self.replans,
            **{k: json_number(v) for k, v in truth.items()},
            "lost_s": round(self.lost_s, 1),
        }


def mission_result(episode: EpisodeResult) -> MissionResult:
    """The first goal of an episode as a mission."""
    leg = episode.legs[0]
    tp = episode.true_path
    errors, t_s = episode.localization_error_m, episode.t_s
    settle_k = min(int(np.searchsorted(t_s, SETTLE_CHECK_S)), len(t_s) - 1)
    cycle_s = np.diff(t_s, prepend=t_s[0]) if len(t_s) else np.zeros(0)
    lost = np.array([s == "lost" for s in episode.status], dtype=bool)
    return MissionResult(
        reached=leg.verdict.reached,
        reason=leg.verdict.reason,
        time_s=leg.t_end_s,
        path_length_m=float(episode.distance_m[-1]),
        planned_length_m=leg.planned_length_m,
        collisions=episode.collisions,
        min_clearance_m=episode.min_clearance_m,
        max_track_error_m=leg.max_track_error_m,
        replans=leg.replans,
        true_path=tp,
        odom_path=episode.odom_path,
        plans=episode.plans,
        sonar_hits=episode.sonar_hits,
        events=episode.events,
        marked=episode.marked,
        true_error_m=leg.verdict.error_xy_m,
        true_heading_error_rad=leg.verdict.error_theta_rad,
        localization_error_m=leg.localization_error_m,
        nav_status=leg.nav_status,
        est_path=episode.est_path,
        max_localization_error_m=float(errors.max()) if len(errors) else math.nan,
        settle_error_m=float(errors[settle_k]) if len(errors) else math.nan,
        lost_s=float(cycle_s[lost].sum()),
    )


def run_mission(
    grid: OccupancyGrid,
    start: Pose,
    goal: Pose,
    config: NavigatorConfig | None = None,
    world: World | None = None,
    model: RobotModel = P3DX,
    plant: PlantOptions | None = None,
    seed: int = 0,
    time_limit_s: float | None = None,
    rear_sonars: bool = False,
    localizer: Localizer | None = None,
    tolerance: StationTolerance | None = None,
) -> MissionResult:
    """Drive from ``start`` to ``goal`` with the navigator on the map, the robot in the world.

    The time limit defaults to three times the longer of the first plan's duration and that of
    the plan on the true floor, plus a minute (:data:`core.scenarios.episode.TIME_LIMIT_FACTOR`).
    With ``rear_sonars`` the robot reports all 16 sonars (ARIA's p3dx has a rear ring; the
    thesis' robot used the 8 front ones). The mission counts as reached only if the true
    pose ends within ``tolerance`` (default :class:`StationTolerance`).
    """
    setup = EpisodeSetup(
        grid, start, (goal,), config=config, world=world, model=model, plant=plant,
        sonar=SonarOptions(poses=model.sonar_poses) if rear_sonars else None, seed=seed,
        time_limit_s=time_limit_s, tolerance=tolerance or StationTolerance(),
    )  # fmt: skip
    return mission_result(run_episode(setup, localizer))
