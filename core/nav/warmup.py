"""Compile the navigation loop's kernels before the loop runs.

numba compiles a kernel on its first call (seconds in a fresh install, before its on-disk
cache exists). A console whose first ticks paid for that would stall its control loop past
the watchdog; so the runtime drives a throwaway robot through a short mission on a small
room first, off the loop, with the same parts (costmap, collision monitor, controller,
planner, Monte Carlo localizer) the real navigator uses.
"""

from __future__ import annotations

import numpy as np

from core.geometry import Pose
from core.localization.registry import make_localizer
from core.maps.grid import OccupancyGrid
from core.maps.world import Obstacle, World
from core.messages import DriveCommand
from core.nav.config import NavigatorConfig
from core.nav.navigator import Navigator
from core.robot import RobotModel
from core.sim.robot import MapWorld, SimulatedRobot

#: Cycles of the throwaway mission: enough to plan, sense, track and localize a few times.
WARM_UP_CYCLES = 40


def warm_up_navigation(model: RobotModel, config: NavigatorConfig, cycle_s: float) -> None:
    """Run ``config``'s navigator with a sonar Monte Carlo localizer for a few cycles in a
    4 x 3 m room with one unmapped box (every kernel of the loop is then compiled)."""
    res = 0.05
    occ = np.zeros((round(3.0 / res), round(4.0 / res)), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    grid = OccupancyGrid.from_array(occ, res)
    start, goal = Pose(0.8, 1.5, 0.0), Pose(3.2, 1.5, 0.0)
    box = Obstacle("warm-up box", "box", 2.0, 2.4, height_m=0.5, size_m=(0.3, 0.3))
    robot = SimulatedRobot(MapWorld(grid, World((box,))), start=start, model=model, seed=0)
    localizer = make_localizer("mcl", grid, model, start, seed=0)
    nav = Navigator(grid, model, config, cycle_s, localizer=localizer)
    nav.go_to(start, goal)
    obs = robot.step(DriveCommand())
    for _ in range(WARM_UP_CYCLES):
        obs = robot.step(nav.step(obs))
