"""A simulated P3-DX driven around waypoints by its true pose, with a localizer riding along.

The driver steers on the simulator's truth so that the route does not depend on the
localizer under test; the localizer sees only the observations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from core.geometry import Pose, angle_diff
from core.localization.base import Localizer, PoseEstimate
from core.maps import load_map, load_world
from core.maps.grid import OccupancyGrid
from core.maps.world import Obstacle, World
from core.messages import DriveCommand
from core.robot import P3DX
from core.sim.plant import PlantOptions
from core.sim.robot import MapWorld, SimulatedRobot
from core.sim.sonar import SonarOptions

MAPS_DIR = Path(__file__).resolve().parents[3] / "maps"

#: A loop of the warehouse's outer aisles (clear of racks and pillars by ≥ 0.8 m).
WAREHOUSE_LOOP = ((22.0, 1.2), (22.0, 15.1), (1.1, 15.1), (1.1, 1.2))
WAREHOUSE_START = Pose(1.1, 1.2, 0.0)
#: A loop of the courtyard passing beside the three unmapped obstacles.
COURTYARD_LOOP = ((7.9, 3.7), (7.9, 0.6), (0.4, 0.6), (0.4, 3.7))
COURTYARD_START = Pose(0.4, 3.7, 0.0)
#: Unmapped boxes 0.75 m beside the warehouse loop (as a shift leaves them about the aisles):
#: their echoes are short of every mapped surface, and they stand near look-alike aisles.
WAREHOUSE_BOXES = (
    (5.0, 0.45), (12.0, 0.45), (18.0, 0.45),  # south aisle, against the wall
    (22.75, 5.0), (22.75, 10.5),  # east aisle
    (16.0, 15.85), (8.0, 15.85),  # north aisle
    (0.35, 10.0), (0.35, 5.0),  # west aisle
)  # fmt: skip
#: Encoder and slip noise of the plant (1 % per cycle each, the issue's drifting robot).
NOISY_PLANT = PlantOptions(odom_noise_frac=0.01, slip_noise_frac=0.01)


@dataclass
class Trace:
    """Per report: the true pose, the localizer's estimate and the odometric pose."""

    truth: list[Pose] = field(default_factory=list)
    estimates: list[PoseEstimate] = field(default_factory=list)
    odometry: list[Pose] = field(default_factory=list)
    collisions: int = 0

    def errors_m(self) -> list[float]:
        """Distance between estimate and truth at each report."""
        return [e.pose.distance_to(t) for e, t in zip(self.estimates, self.truth, strict=True)]


def load(name: str, with_world: bool) -> tuple[OccupancyGrid, MapWorld]:
    """The map of ``maps/<name>.yaml`` and a true world (with its unmapped obstacles or not)."""
    grid = load_map(MAPS_DIR / f"{name}.yaml")
    world = load_world(MAPS_DIR / f"{name}.world.yaml") if with_world else None
    return grid, MapWorld(grid, world)


def warehouse_with_boxes() -> tuple[OccupancyGrid, MapWorld]:
    """The warehouse map and a true world: its world file plus :data:`WAREHOUSE_BOXES`."""
    grid, base = load("warehouse", with_world=True)
    assert base.world is not None
    boxes = tuple(
        Obstacle(f"box_{k}", "box", x, y, height_m=0.5, size_m=(0.4, 0.4))
        for k, (x, y) in enumerate(WAREHOUSE_BOXES)
    )
    return grid, MapWorld(grid, World(base.world.obstacles + boxes, name="warehouse-boxes"))


def drive(
    world: MapWorld,
    start: Pose,
    waypoints: tuple[tuple[float, float], ...],
    localizer: Localizer,
    steps: int,
    seed: int = 1,
    kidnap_at: int | None = None,
    kidnap_shift_m: tuple[float, float] = (0.0, 0.0),
) -> Trace:
    """Drive the loop for ``steps`` cycles of 0.1 s at up to 0.5 m/s.

    At cycle ``kidnap_at`` the robot is carried by ``kidnap_shift_m`` (x, y) without its
    odometry noticing.
    """
    robot = SimulatedRobot(
        world, start, P3DX, NOISY_PLANT, SonarOptions(poses=P3DX.sonar_poses), seed=seed
    )
    trace = Trace()
    k = 0
    for step in range(steps):
        t = robot.true_pose
        if step == kidnap_at:
            t = Pose(t.x + kidnap_shift_m[0], t.y + kidnap_shift_m[1], t.theta)
            robot.plant.set_true_pose(t)
        gx, gy = waypoints[k % len(waypoints)]
        if math.hypot(gx - t.x, gy - t.y) < 0.3:
            k += 1
            gx, gy = waypoints[k % len(waypoints)]
        e = angle_diff(math.atan2(gy - t.y, gx - t.x), t.theta)
        obs = robot.step(
            DriveCommand(0.5 * max(0.0, math.cos(e)) ** 4, max(-1.0, min(1.0, 1.5 * e)))
        )
        localizer.locate(obs)
        trace.truth.append(robot.true_pose)
        trace.estimates.append(localizer.estimate)
        trace.odometry.append(obs.pose)
    trace.collisions = robot.collisions.count
    return trace
