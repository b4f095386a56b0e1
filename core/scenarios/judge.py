"""Results judged on the simulator's true pose, not on what the navigator believes.

A navigator that says "arrived" has only reached its *estimate* of the goal; with drifting
odometry or a wrong localization the robot may stand far from the station. Every offline
runner therefore hands the true pose at the end of a goal to :func:`judge`, which counts the
goal as reached only if the navigator arrived *and* the true pose lies within the
:class:`StationTolerance`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.geometry import Pose, angle_diff


@dataclass(frozen=True)
class StationTolerance:
    """How close the true pose must come to a station for the goal to count as reached.

    The defaults are issue 11's transport tolerance (a pallet station accepts 0.15 m and 10°).

    Args:
        xy_m: largest distance (m) from the true position to the goal.
        theta_rad: largest heading error (rad); goals with a free heading (``theta`` NaN)
            are judged on position only.
    """

    xy_m: float = 0.15
    theta_rad: float = math.radians(10.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.xy_m) and self.xy_m > 0):
            raise ValueError(f"station tolerance xy_m must be a positive number; got {self.xy_m}")
        if not (0 < self.theta_rad <= math.pi):
            raise ValueError(
                f"station tolerance theta_rad must be in (0, π]; got {self.theta_rad} "
                "(use π to accept any heading)"
            )


@dataclass(frozen=True)
class Verdict:
    """The judgement of one goal.

    Args:
        reached: the navigator arrived and the true pose is within the tolerance.
        reason: why not ('' when reached).
        error_xy_m: true position to goal (m).
        error_theta_rad: |true heading − goal heading| (rad); NaN for a free heading.
    """

    reached: bool
    reason: str
    error_xy_m: float
    error_theta_rad: float


def true_errors(goal: Pose, true_pose: Pose) -> tuple[float, float]:
    """(distance m, |heading error| rad or NaN for a free heading) of ``true_pose`` to ``goal``."""
    dxy = math.hypot(true_pose.x - goal.x, true_pose.y - goal.y)
    dth = abs(angle_diff(true_pose.theta, goal.theta)) if math.isfinite(goal.theta) else math.nan
    return dxy, dth


def judge(
    goal: Pose,
    true_pose: Pose,
    arrived: bool,
    nav_reason: str,
    tolerance: StationTolerance = StationTolerance(),
) -> Verdict:
    """Whether a goal was reached, on the truth.

    Args:
        goal: the station (``theta`` NaN: any heading).
        true_pose: where the robot really ended.
        arrived: the navigator reported arrival.
        nav_reason: the navigator's reason when it did not arrive.
        tolerance: the station tolerance.
    """
    dxy, dth = true_errors(goal, true_pose)
    if not arrived:
        return Verdict(False, nav_reason or "the navigator did not arrive", dxy, dth)
    off_xy = dxy > tolerance.xy_m
    off_theta = math.isfinite(dth) and dth > tolerance.theta_rad
    if not (off_xy or off_theta):
        return Verdict(True, "", dxy, dth)
    heading = "" if math.isnan(dth) else f", heading {math.degrees(dth):.0f}° off"
    limit = f"{tolerance.xy_m:.2f} m" + (
        "" if math.isnan(dth) else f", {math.degrees(tolerance.theta_rad):.0f}°"
    )
    reason = (
        f"the navigator said arrived but the robot is {dxy:.2f} m from the goal{heading} "
        f"(tolerance {limit})"
    )
    return Verdict(False, reason, dxy, dth)


def error_summary(values_m: Sequence[float | None]) -> dict[str, Any]:
    """``{"p50", "p95", "max"}`` of errors in metres, rounded to the millimetre (None if empty);
    NaN and None (a JSON summary's NaN) are left out."""
    v = np.asarray([x for x in values_m if x is not None and math.isfinite(x)], dtype=np.float64)
    if len(v) == 0:
        return {"p50": None, "p95": None, "max": None}
    return {
        "p50": round(float(np.percentile(v, 50)), 3),
        "p95": round(float(np.percentile(v, 95)), 3),
        "max": round(float(v.max()), 3),
    }


#: An estimate farther than this from the true position faults the localization: twice the
#: station tolerance, so that an estimate off by that much cannot place the robot at a station
#: (the tracking and the avoidance then work on a pose the sonars contradict).
LOCALIZATION_FAULT_M = 0.3


def failure_cause(max_localization_error_m: float, lost_s: float) -> str:
    """Why a failed goal most likely failed: ``localization`` when the estimate strayed more
    than :data:`LOCALIZATION_FAULT_M` from the truth or the localizer said ``lost``, else
    ``navigation`` (the robot knew where it was and still did not get there). A heuristic for
    sorting the failures of a benchmark, not a proof: a navigation failure that ends in a
    crowd may lose the estimate too."""
    strayed = math.isfinite(max_localization_error_m) and (
        max_localization_error_m > LOCALIZATION_FAULT_M
    )
    return "localization" if strayed or lost_s > 0 else "navigation"


def json_number(value: float, digits: int = 3) -> float | None:
    """``value`` rounded for JSON; NaN and infinities (which JSON lacks) become None."""
    return round(value, digits) if math.isfinite(value) else None
