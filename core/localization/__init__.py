"""Where the robot is on the map: the localizer protocol, dead reckoning and sonar Monte Carlo
localization.

``make_localizer(name, grid, model, initial_pose, seed)`` builds one by name (``odometry`` or
``mcl``); ``base`` holds the protocol and the value types.
"""

from core.localization.base import (
    LocalizationStatus,
    Localizer,
    OdometryLocalizer,
    PoseEstimate,
    PoseSpread,
    diagonal_covariance,
)
from core.localization.mcl import MonteCarloLocalizer
from core.localization.mcl_options import MCLOptions
from core.localization.registry import LOCALIZERS, LocalizerName, make_localizer

__all__ = [
    "LOCALIZERS",
    "LocalizationStatus",
    "Localizer",
    "LocalizerName",
    "MCLOptions",
    "MonteCarloLocalizer",
    "OdometryLocalizer",
    "PoseEstimate",
    "PoseSpread",
    "diagonal_covariance",
    "make_localizer",
]
