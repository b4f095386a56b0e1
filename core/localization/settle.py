"""The operator's set pose as a prior while the cloud settles (see :class:`SetPosePrior`).

A set pose says where the robot is, give or take its spread; carried on by the odometry it
still says so, widened by the drift, for the first metres. The near scouts' redraw
(:mod:`core.localization.scouts`) may move the cloud only within that: in an aisle, a
look-alike a few tens of centimetres along it, where an unmapped box fits the echoes better
than the truth does, passes the near test but not this gate (randomized mission 118).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.geometry import Pose
from core.localization.base import PoseSpread

#: The set pose's drift allowance per metre driven: the ``uncalibrated`` plant's 0.3 %
#: wheel-diameter error curves a straight path 0.5°/m (:mod:`core.localization.motion`),
#: about 2 cm/m after 5 m; the spread's heading adds its own.
SET_POSE_DRIFT_FRAC = 0.02


@dataclass(frozen=True, slots=True)
class SetPosePrior:
    """A set pose on the map, the odometric pose it was set at (``None``: the next report's)
    and its spread."""

    pose: Pose
    spread: PoseSpread
    at: Pose | None = None

    def anchored(self, odom: Pose) -> SetPosePrior:
        """This prior set at the odometric pose ``odom`` (the first report's)."""
        return SetPosePrior(self.pose, self.spread, odom)

    def carried(self, odom: Pose) -> Pose:
        """Where the set pose, carried on by the odometry to ``odom``, puts the robot."""
        return self.pose if self.at is None else self.pose.carried(self.at, odom)

    def gate_m(self, floor_m: float, travel_m: float) -> float:
        """How far from :meth:`carried` the robot may be after ``travel_m`` of driving:
        ``floor_m`` or twice the spread, whichever is wider, plus per metre the drift
        allowance and the spread's heading error."""
        per_m = SET_POSE_DRIFT_FRAC + math.sin(min(self.spread.theta_rad, math.pi / 2))
        return max(floor_m, 2.0 * self.spread.xy_m) + per_m * travel_m

    def admits(self, x_m: float, y_m: float, odom: Pose, floor_m: float, travel_m: float) -> bool:
        """Whether the point lies within :meth:`gate_m` of :meth:`carried`."""
        here = self.carried(odom)
        return math.hypot(x_m - here.x, y_m - here.y) <= self.gate_m(floor_m, travel_m)
