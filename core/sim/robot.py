"""The whole simulated robot: drive plant, sonar ring and a true world to collide with.

The true world may hold obstacles the navigation map lacks; only the sonars (and a collision)
reveal them. A collision stops the robot where it was, counts, and shows as a stall.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Protocol

from core.errors import InvalidParameter
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.maps.world import World
from core.messages import DriveCommand, Observation, WheelCommand
from core.robot import P3DX, RobotModel
from core.sim.plant import DiffDrivePlant, PlantOptions, profile_name
from core.sim.sonar import SONAR_MIN_VISIBLE_HEIGHT_M, SonarOptions, SonarRing

#: How far a robot must back off from an obstacle before touching it again is a new collision.
CONTACT_MARGIN_M = 0.03


class TrueWorld(Protocol):
    """What the simulated robot moves in, possibly changing with time."""

    def blocking(self, t_s: float) -> OccupancyGrid:
        """Cells that stop the robot at time ``t_s`` (every obstacle, whatever its height)."""
        ...

    def visible(self, t_s: float) -> OccupancyGrid:
        """Cells the sonars can see at time ``t_s`` (obstacles at least as tall as the ring)."""
        ...


@dataclass(frozen=True)
class StaticWorld:
    """A world that is one grid, seen and felt alike."""

    grid: OccupancyGrid

    def blocking(self, t_s: float) -> OccupancyGrid:
        """The grid."""
        return self.grid

    def visible(self, t_s: float) -> OccupancyGrid:
        """The grid."""
        return self.grid


class MapWorld:
    """A map plus the obstacles of a world file: what blocks and what the sonars see.

    Static obstacles are drawn once; moving ones are redrawn at each new time asked for.

    Args:
        grid: the navigation map (walls and mapped obstacles).
        world: obstacles the map may lack (``None``: the map is the whole truth).
    """

    def __init__(self, grid: OccupancyGrid, world: World | None = None) -> None:
        self.grid = grid
        self.world = world
        self._moving = world is not None and any(o.moving for o in world.obstacles)
        self._cache: dict[tuple[str, float], OccupancyGrid] = {}

    def _drawn(self, kind: str, t_s: float, min_height_m: float) -> OccupancyGrid:
        if self.world is None:
            return self.grid
        key = (kind, t_s if self._moving else 0.0)
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = self.world.rasterise(self.grid, key[1], min_height_m)
        return self._cache[key]

    def blocking(self, t_s: float) -> OccupancyGrid:
        """Every obstacle, whatever its height."""
        return self._drawn("blocking", t_s, 0.0)

    def visible(self, t_s: float) -> OccupancyGrid:
        """Obstacles tall enough for the sonar ring."""
        return self._drawn("visible", t_s, SONAR_MIN_VISIBLE_HEIGHT_M)


@dataclass
class CollisionLog:
    """Collisions so far: how many distinct contacts, where and when each began."""

    count: int = 0
    in_contact: bool = False
    first_pose: Pose | None = None
    poses: list[Pose] = field(default_factory=list)
    times_s: list[float] = field(default_factory=list)


class SimulatedRobot:
    """A P3-DX in a true world: one :meth:`step` is one 100 ms ARCOS cycle.

    Args:
        world: what the robot moves in.
        start: initial true and odometric pose.
        model: robot geometry and limits.
        plant: drive plant options.
        sonar: sonar ring options (``None``: the model's front ring with default flaws).
        seed: seeds the plant and the sonar (overrides ``plant.seed``).
    """

    def __init__(
        self,
        world: TrueWorld,
        start: Pose = Pose(),
        model: RobotModel = P3DX,
        plant: PlantOptions | None = None,
        sonar: SonarOptions | None = None,
        seed: int = 0,
    ) -> None:
        self.world = world
        self.model = model
        self.plant = DiffDrivePlant(model, replace(plant or PlantOptions(), seed=seed), start)
        self.sonar = SonarRing(sonar, seed=seed + 1)
        self.collisions = CollisionLog()

    @property
    def true_pose(self) -> Pose:
        """Where the robot really is (the observations carry odometry, never this)."""
        return self.plant.true_pose

    @property
    def plant_options(self) -> PlantOptions:
        """The drive plant's options (with the seed this robot was given)."""
        return self.plant.options

    @property
    def profile(self) -> str:
        """The plant profile the options match (``"ideal"``, ``"uncalibrated"``, ``"custom"``)."""
        return profile_name(self.plant.options)

    def kidnap(self, pose: Pose) -> None:
        """Carry the robot to ``pose``: the true pose jumps, the odometry does not.

        This is the kidnapped-robot test: the wheels keep their speed (it is moved while it
        drives) and the next observations continue the old odometric chain.

        Raises:
            InvalidParameter: ``pose`` puts the footprint into an obstacle of the true world.
        """
        if self.in_collision(pose, self.plant.t_s):
            raise InvalidParameter(
                f"cannot kidnap the robot to ({pose.x:.2f}, {pose.y:.2f}) m: its "
                f"{self.model.radius_m} m footprint would overlap an obstacle; pick a free pose"
            )
        self.plant.set_true_pose(pose)
        self.collisions.in_contact = False

    def in_collision(self, pose: Pose, t_s: float, margin_m: float = 0.0) -> bool:
        """Whether the footprint at ``pose``, grown by ``margin_m``, overlaps the true world."""
        radius_m = self.model.radius_m + margin_m
        return self.world.blocking(t_s).collides_circle(pose.x, pose.y, radius_m)

    def reset(self, pose: Pose) -> None:
        """Put the robot at rest at ``pose`` and forget collisions."""
        self.plant.reset(pose)
        self.collisions = CollisionLog()

    def step(self, cmd: DriveCommand | WheelCommand) -> Observation:
        """Send ``cmd`` and advance one cycle; the SIP with sonar ranges."""
        before = self.plant.true_pose
        obs = self.plant.step(cmd)
        t = obs.t_s
        after = self.plant.true_pose
        # a robot placed in contact may drive out; otherwise it stops where it touched
        hit = self.in_collision(after, t) and not self.in_collision(before, t)
        if hit:
            self.plant.set_true_pose(before)
            self.plant.stop_dead()
            if not self.collisions.in_contact:
                self.collisions.count += 1
                self.collisions.poses.append(after)
                self.collisions.times_s.append(t)
                self.collisions.first_pose = self.collisions.first_pose or after
        # one contact lasts until the robot has backed off a little (pushing is one collision)
        grid = self.world.blocking(t)
        near = grid.collides_circle(after.x, after.y, self.model.radius_m + CONTACT_MARGIN_M)
        self.collisions.in_contact = hit or (self.collisions.in_contact and near)
        ranges = self.sonar.measure(self.world.visible(t), self.plant.true_pose)
        return replace(obs, sonar_ranges_m=ranges, stalled=hit)
