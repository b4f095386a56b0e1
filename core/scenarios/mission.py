"""Run one navigation mission offline: a navigator driving a simulated robot in a true world.

Shared by ``carga mission``, ``carga experiment courtyard``, the mission benchmarks and tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import CargaError
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.maps.world import World
from core.messages import DriveCommand
from core.navigator import Navigator, NavigatorConfig
from core.robot import P3DX, RobotModel
from core.sim.plant import PlantOptions
from core.sim.robot import MapWorld, SimulatedRobot
from core.sim.sonar import SonarOptions


@dataclass(frozen=True)
class MissionResult:
    """The outcome of a mission and what is needed to plot it.

    Args:
        reached: the navigator arrived at the goal.
        reason: why it failed ('' when reached).
        time_s: simulated time until arrival (or the end).
        path_length_m: length of the path the robot really drove.
        planned_length_m: length of the first plan.
        collisions: contacts with the true world.
        min_clearance_m: closest the footprint came to any true obstacle.
        max_track_error_m: largest reference-to-odometry distance while moving.
        replans: how often the navigator replanned.
        true_path: (n, 3) true poses; odom_path: (n, 3) odometric poses.
        plans: every path the navigator followed, first one first.
        sonar_hits: (m, 2) world points of the sonar echoes.
        events: (t_s, kind, detail) of every navigator event.
        marked: the obstacle layer's cells at the end (costmap avoidance).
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

    def summary(self) -> dict[str, Any]:
        """The JSON fields of ``carga mission --json``."""
        return {
            "reached": self.reached,
            "reason": self.reason,
            "time_s": round(self.time_s, 2),
            "path_length_m": round(self.path_length_m, 3),
            "collisions": self.collisions,
            "min_clearance_m": round(self.min_clearance_m, 3),
            "max_track_error_m": round(self.max_track_error_m, 3),
            "replans": self.replans,
        }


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
) -> MissionResult:
    """Drive from ``start`` to ``goal`` with the navigator on the map, the robot in the world.

    The time limit defaults to three times the first plan's duration plus a minute. With
    ``rear_sonars`` the robot reports all 16 sonars (ARIA's p3dx has a rear ring; the
    thesis' robot used the 8 front ones).
    """
    truth = MapWorld(grid, world)
    sonar = SonarOptions(poses=model.sonar_poses) if rear_sonars else None
    robot = SimulatedRobot(truth, start=start, model=model, plant=plant, sonar=sonar, seed=seed)
    nav = Navigator(grid, model, config)
    wall_distance = grid.distance_to_obstacle_m()
    plans: list[NDArray[np.float64]] = []
    try:
        first = nav.go_to(start, goal)
    except CargaError as err:
        empty = np.array([[start.x, start.y, start.theta]])
        return MissionResult(False, str(err), 0.0, 0.0, 0.0, 0, math.inf, 0.0, 0, empty, empty)
    limit = time_limit_s or 3.0 * (nav.reference.duration_s if nav.reference else 60.0) + 60.0
    obs = robot.step(DriveCommand())
    true_path, odom_path, hits = [], [], []
    max_err, min_clear = 0.0, math.inf
    path_seen = None
    while obs.t_s < limit and nav.status in ("moving", "planning"):
        if nav.path is not None and nav.path is not path_seen:
            plans.append(nav.path)
            path_seen = nav.path
        cmd = nav.step(obs)
        if nav.status == "moving":
            max_err = max(max_err, nav.state().error_m)
        obs = robot.step(cmd)
        p = robot.true_pose
        true_path.append((p.x, p.y, p.theta))
        odom_path.append((obs.pose.x, obs.pose.y, obs.pose.theta))
        min_clear = min(min_clear, _clearance(grid, wall_distance, world, obs.t_s, p, model))
        hits.extend(_echo_points(robot, obs.sonar_ranges_m, p))
    if nav.status in ("moving", "planning"):
        nav.fail(f"time limit of {limit:.0f} s reached")
    tp = np.array(true_path) if true_path else np.array([[start.x, start.y, start.theta]])
    return MissionResult(
        reached=nav.status == "arrived",
        reason=nav.reason,
        time_s=obs.t_s,
        path_length_m=float(np.hypot(np.diff(tp[:, 0]), np.diff(tp[:, 1])).sum()),
        planned_length_m=first.length_m,
        collisions=robot.collisions.count,
        min_clearance_m=min_clear,
        max_track_error_m=max_err,
        replans=nav.replans,
        true_path=tp,
        odom_path=np.array(odom_path) if odom_path else tp,
        plans=plans,
        sonar_hits=np.array(hits) if hits else np.zeros((0, 2)),
        events=[(e.t_s, e.kind, e.detail) for e in nav.drain_events()],
        marked=nav.layer.marked(),
    )


def _clearance(
    grid: OccupancyGrid,
    wall_distance: NDArray[np.float64],
    world: World | None,
    t_s: float,
    pose: Pose,
    model: RobotModel,
) -> float:
    """Gap in metres between the footprint and the nearest true obstacle (walls or world)."""
    ix, iy = grid.world_to_cell(pose.x, pose.y)
    walls = float(wall_distance[iy, ix]) if grid.in_bounds(ix, iy) else 0.0
    walls -= 0.5 * grid.resolution_m  # centre-to-centre distance to the cell's near face
    nearest = walls
    if world is not None:
        for ob in world.obstacles:
            nearest = min(nearest, ob.at(t_s).distance_to(pose.x, pose.y))
    return max(0.0, nearest - model.radius_m)


def _echo_points(
    robot: SimulatedRobot, ranges_m: tuple[float, ...], pose: Pose
) -> list[tuple[float, float]]:
    """World points of this cycle's echoes (for plots)."""
    origins = robot.sonar.sensor_origins(pose)
    return [
        (ox + r * math.cos(th), oy + r * math.sin(th))
        for (ox, oy, th), r in zip(origins, ranges_m, strict=False)
        if math.isfinite(r)
    ]
