"""The thesis' courtyard scenario (digest §9): four planners, two ways of avoiding what the map
lacks, beside the thesis' measured tracking errors.

The courtyard map (``maps/courtyard.yaml``) holds the two obstacles the thesis drew on its map;
``maps/courtyard.world.yaml`` the three it placed in the room but not on the map, on or near the
straight line from ``home`` (0.35, 3.05) to ``goal`` (7.87, 2.98). The thesis avoided them with
its impedance method only (with the PID); the costmap runs are ours.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from core.catalogue import DEFAULT_CONTROLLER as NAVIGATOR_CONTROLLER
from core.catalogue import planner_names
from core.geometry import Pose
from core.localization.registry import LocalizerName, make_localizer
from core.maps import load_map, load_world
from core.nav.navigator import Avoidance, NavigatorConfig
from core.planning.astar import SPEC as ASTAR
from core.planning.hybrid_astar import SPEC as HYBRID_ASTAR
from core.planning.rrt import RRT_SPEC, RRTSTAR_SPEC
from core.robot import P3DX
from core.scenarios.mission import MissionResult, run_mission
from core.sim.plant import PlantOptions

PLANNERS: tuple[str, ...] = planner_names()
AVOIDANCE: tuple[Avoidance, ...] = ("costmap", "impedance")
#: The controller each method is run with by default: the thesis paired its impedance method
#: with its PID; costmap navigation uses the navigator's default tracking law.
DEFAULT_CONTROLLER: dict[str, str] = {"costmap": NAVIGATOR_CONTROLLER, "impedance": "pid"}
#: The thesis' maximum tracking errors while avoiding (impedance, PID, MobileSim), digest §9.
THESIS_MAX_ERROR: dict[str, str] = {
    ASTAR.name: "0.1 m steady, 0.4-0.8 m bumps",
    RRT_SPEC.name: "0.9 m",
    RRTSTAR_SPEC.name: "0.2 m steady, 0.6 m bump",
    HYBRID_ASTAR.name: "0.2-0.5 m",
}


@dataclass(frozen=True)
class CourtyardRun:
    """One planner × avoidance run."""

    planner: str
    avoid: Avoidance
    controller: str
    result: MissionResult

    def row(self) -> dict[str, Any]:
        """The table/JSON row."""
        return {
            "planner": self.planner,
            "avoid": self.avoid,
            "controller": self.controller,
            **self.result.summary(),
            "thesis_max_error": THESIS_MAX_ERROR[self.planner],
        }


def run_courtyard(
    maps_dir: Path | str,
    planners: tuple[str, ...] = PLANNERS,
    avoidance: tuple[Avoidance, ...] = AVOIDANCE,
    controller: str | None = None,
    seed: int = 1,
    plant: PlantOptions | None = None,
    localization: LocalizerName = "mcl",
) -> list[CourtyardRun]:
    """Every planner with every avoidance method, home → goal, on one seed.

    ``plant`` ``None`` is the ideal plant; the CLI passes the ``uncalibrated`` profile. The
    navigator localizes with ``localization`` (sonar Monte Carlo by default). Each run is
    judged on the true pose (:func:`core.scenarios.mission.run_mission`).
    """
    root = Path(maps_dir)
    grid = load_map(root / "courtyard.yaml")
    world = load_world(root / "courtyard.world.yaml")
    start, goal = Pose(*grid.stations["home"]), Pose(*grid.stations["goal"])
    runs = []
    for avoid in avoidance:
        ctrl = controller or DEFAULT_CONTROLLER[avoid]
        for planner in planners:
            options = {"seed": seed} if planner in ("rrt", "rrtstar") else {}
            config = NavigatorConfig(
                planner=planner, planner_options=options, controller=ctrl, avoid=avoid
            )
            localizer = make_localizer(localization, grid, P3DX, start, seed)
            result = run_mission(
                grid, start, goal, config, world=world, plant=plant, seed=seed, localizer=localizer
            )
            runs.append(CourtyardRun(planner, avoid, ctrl, result))
    return runs
