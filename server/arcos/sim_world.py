"""What the simulator serves: a map (or an empty room), the world's extra obstacles, a start.

Without a map the world is an empty 20 × 20 m room (walls one cell thick) with the robot at
its centre, facing +x. With a map the robot starts at its ``home`` station, else at a ``dock``,
else at the map's centre if that is free.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import MapFormatError
from core.geometry import Pose
from core.maps import OccupancyGrid, load_map, load_world
from core.robot import P3DX, RobotModel
from core.sim.plant import PlantOptions
from core.sim.robot import MapWorld, SimulatedRobot
from core.sim.sonar import SonarOptions

ROOM_SIDE_M = 20.0
ROOM_RESOLUTION_M = 0.05


def empty_room(
    side_m: float = ROOM_SIDE_M, resolution_m: float = ROOM_RESOLUTION_M
) -> OccupancyGrid:
    """A square room of ``side_m`` with its lower-left corner at (0, 0)."""
    n = round(side_m / resolution_m)
    walls = np.zeros((n, n), dtype=bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return OccupancyGrid.from_array(walls, resolution_m, name="empty-room")


def start_pose(grid: OccupancyGrid, model: RobotModel = P3DX) -> Pose:
    """The ``home`` station, else a ``dock`` (a transport robot waits at its charger), else the
    map's centre; a clear error if that is blocked."""
    for wanted in ("home", "dock"):
        for name, kind in grid.station_kinds.items():
            if kind == wanted and name in grid.stations:
                return Pose(*grid.stations[name])
    x = grid.origin_xy[0] + 0.5 * grid.width_m
    y = grid.origin_xy[1] + 0.5 * grid.height_m
    if grid.collides_circle(x, y, model.radius_m):
        raise MapFormatError(
            f"map {grid.name!r}: no 'home' station and its centre ({x:.2f}, {y:.2f}) is blocked; "
            "add a home station in <map>.stations.yaml"
        )
    return Pose(x, y, 0.0)


def build_simulated_robot(
    map_path: Path | str | None = None,
    world_path: Path | str | None = None,
    plant: PlantOptions | None = None,
    seed: int = 0,
    model: RobotModel = P3DX,
) -> tuple[SimulatedRobot, Pose]:
    """The simulated robot in its world, and its true start pose."""
    world = load_world(world_path) if world_path is not None else None
    if map_path is not None:
        grid = load_map(map_path)
    elif world is not None and world.map_path is not None:
        grid = world.load_map()
    else:
        grid = empty_room()
    start = start_pose(grid, model)
    robot = SimulatedRobot(
        MapWorld(grid, world),
        start=start,
        model=model,
        plant=plant,
        sonar=SonarOptions(poses=model.sonar_poses),
        seed=seed,
    )
    return robot, start
