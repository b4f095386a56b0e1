"""The warm-up compiles every kernel the navigation loop calls (none compiles in the loop)."""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = r"""
import json, sys
import numba.core.registry
from numba.core.dispatcher import Dispatcher

from core.nav.config import NavigatorConfig
from core.nav.warmup import warm_up_navigation
from core.robot import P3DX

def compiled():
    out = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith("core."):
            continue
        for attr, value in vars(module).items():
            if isinstance(value, Dispatcher):
                out[f"{name}.{attr}"] = len(value.signatures)
    return out

warm_up_navigation(P3DX, NavigatorConfig(), 0.1)
after_warm_up = compiled()

# a real mission on the shipped warehouse map, as the console drives it
from core.geometry import Pose
from core.localization.registry import make_localizer
from core.maps import load_map
from core.maps.world import load_world
from core.messages import DriveCommand
from core.nav.navigator import Navigator
from core.sim.robot import MapWorld, SimulatedRobot
from server.data import builtin_map

grid = load_map(builtin_map("warehouse.yaml"))
world = load_world(builtin_map("warehouse.world.yaml"))
start = Pose(*grid.stations["pickup_1"])
goal = Pose(*grid.stations["dropoff_1"])
robot = SimulatedRobot(MapWorld(grid, world), start=start, seed=1)
nav = Navigator(grid, P3DX, NavigatorConfig(), 0.1,
                localizer=make_localizer("mcl", grid, P3DX, start, seed=1))
nav.go_to(start, goal)
obs = robot.step(DriveCommand())
for _ in range(300):
    obs = robot.step(nav.step(obs))
after_mission = compiled()
print(json.dumps({"warm": after_warm_up, "mission": after_mission}))
"""


def test_a_mission_after_the_warm_up_compiles_nothing_new() -> None:
    out = subprocess.run(
        [sys.executable, "-c", PROBE], check=True, capture_output=True, text=True, timeout=600
    )
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    warm, mission = seen["warm"], seen["mission"]
    used = {k for k, n in mission.items() if n}
    assert len(used) >= 8, used  # costmap, monitor, sonar, raycast, MCL, planner kernels ...
    grown = {k: (warm.get(k, 0), n) for k, n in mission.items() if n > warm.get(k, 0)}
    assert not grown, f"compiled during the mission, not by the warm-up: {grown}"
