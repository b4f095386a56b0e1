"""The localizers by name: the name is the setting, the REST field and the CLI choice."""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

from core.errors import InvalidParameter
from core.geometry import Pose
from core.localization.base import Localizer, OdometryLocalizer
from core.localization.mcl import MonteCarloLocalizer
from core.maps.grid import OccupancyGrid
from core.robot import RobotModel

LocalizerName = Literal["odometry", "mcl"]

#: name → factory(grid, model, initial_pose, seed).
LOCALIZERS: dict[str, Callable[[OccupancyGrid, RobotModel, Pose, int], Localizer]] = {
    "odometry": lambda grid, model, pose, seed: OdometryLocalizer(
        pose, anchor_on_first_report=True
    ),
    "mcl": lambda grid, model, pose, seed: MonteCarloLocalizer(grid, model, pose, seed=seed),
}


def make_localizer(
    name: LocalizerName,
    grid: OccupancyGrid,
    model: RobotModel,
    initial_pose: Pose,
    seed: int = 0,
) -> Localizer:
    """A localizer by name.

    Args:
        name: ``odometry`` (dead reckoning, the baseline) or ``mcl`` (sonar Monte Carlo).
        grid: the map the robot localizes on.
        model: the robot (its sonar poses).
        initial_pose: the robot's map pose at its first report (both localizers anchor their
            map → odom frame on that report, whatever the odometry reads then).
        seed: seed of the filter's random draws.

    Raises:
        InvalidParameter: an unknown name (the message lists the known ones).
    """
    factory = LOCALIZERS.get(name)
    if factory is None:
        raise InvalidParameter(f"unknown localizer {name!r}; choose one of {sorted(LOCALIZERS)}")
    return factory(grid, model, initial_pose, seed)
