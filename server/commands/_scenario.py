"""Flags shared by the scenario commands: the plant profile and the navigator's localizer."""

from __future__ import annotations

import argparse

from core.geometry import Pose
from core.localization.base import Localizer
from core.localization.registry import LOCALIZERS, make_localizer
from core.maps.grid import OccupancyGrid
from core.robot import P3DX, RobotModel
from core.sim.plant import PLANT_PROFILES, PlantOptions, plant_profile

#: The plant the scenario commands drive by default (issue 11: odometry that drifts).
DEFAULT_PLANT = "uncalibrated"


def add_scenario_flags(p: argparse.ArgumentParser, localization: str = "mcl") -> None:
    """Add ``--plant`` and ``--localization``."""
    p.add_argument("--plant", default=DEFAULT_PLANT, choices=sorted(PLANT_PROFILES),
                   help=f"simulated drive plant (default {DEFAULT_PLANT}: drifting odometry; "
                   "ideal: perfect odometry, the figures before issue 11)")  # fmt: skip
    p.add_argument("--localization", default=localization, choices=sorted(LOCALIZERS),
                   help=f"the navigator's localizer (default {localization})")  # fmt: skip


def scenario_plant(args: argparse.Namespace) -> PlantOptions:
    """The plant options ``--plant`` names."""
    return plant_profile(args.plant)


def scenario_localizer(
    name: str, grid: OccupancyGrid, start: Pose, seed: int, model: RobotModel = P3DX
) -> Localizer:
    """The localizer ``--localization`` names, starting at ``start`` on ``grid``."""
    return make_localizer(name, grid, model, start, seed)  # type: ignore[arg-type]
