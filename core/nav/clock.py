"""The governed reference clock of a planned path: how fast it runs this cycle.

On a planned path the clock slows to a stop as the robot falls behind by ``lag_hold_m`` and
while the robot still turns toward the reference's heading; the collision monitor's factor
(costmap avoidance) multiplies in; the controller is handed the reference replayed at that
rate, so it is never asked to chase a point that moves with full feed-forward while standing
still. The impedance method instead lets the reference run on past the obstacle, as in the
thesis, and waits only once it leads the robot by ``impedance_lead_m`` of path. Formula
trajectories keep real time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.avoidance.pathcheck import PathTracker
from core.geometry import Pose, wrap_angle
from core.trajectory import ReferenceSample
from core.trajectory.path import PathReference

#: The reference clock waits while the robot is this far (rad) off the reference's heading.
HEADING_HOLD_RAD = 0.8
#: Over this much reference time the clock slows to a stop at a deferred replan's junction.
JUNCTION_TAPER_S = 1.0
#: Over this much path beyond the allowed lead the impedance reference comes to a stop (m).
LEAD_TAPER_M = 0.5


@dataclass(frozen=True, slots=True)
class ClockView:
    """Where the robot stands against its reference this cycle.

    Args:
        error_m: distance from the reference point to the robot.
        behind_m: how far the robot lags the reference along the path (``None``: the
            reference is no planned path); a sideways error is the controller's to correct,
            and it can only do that while the reference moves.
        ahead_m: how far the reference's next knot leads the robot along the path.
        turn_rad: how far the robot's heading is off the reference's (``None``: unknown).
    """

    error_m: float
    behind_m: float | None = None
    ahead_m: float | None = None
    turn_rad: float | None = None

    @staticmethod
    def of(
        reference: object,
        tracker: PathTracker | None,
        ref_t_s: float,
        sample: ReferenceSample,
        pose: Pose,
    ) -> ClockView:
        """The view of a robot at ``pose`` on ``reference`` (sampled at ``ref_t_s``)."""
        error = math.hypot(sample.x_m - pose.x, sample.y_m - pose.y)
        turn = abs(wrap_angle(sample.theta_rad - pose.theta))
        if tracker is None or not isinstance(reference, PathReference):
            return ClockView(error, turn_rad=turn)
        k = min(int(np.searchsorted(reference.arrive, ref_t_s, side="right")), len(tracker.s) - 1)
        behind = float(tracker.s[max(k - 1, 0)]) - tracker.progress_m
        ahead = float(tracker.s[k]) - tracker.progress_m
        return ClockView(error, behind, ahead, turn)


def lag_rate(view: ClockView, hold_m: float) -> float:
    """1 while the robot keeps up, falling to 0 as it lags by ``hold_m`` (from half of it) or
    turns ``HEADING_HOLD_RAD`` off the reference's heading (a turn on the spot it lags must
    not be led off sideways by a reference that has driven on)."""
    lag = view.error_m if view.behind_m is None else view.behind_m
    rate = min(1.0, max(0.0, (hold_m - lag) / (0.5 * hold_m))) if hold_m > 0 else 1.0
    if view.turn_rad is not None:
        rate = min(rate, max(0.0, (HEADING_HOLD_RAD - view.turn_rad) / (0.5 * HEADING_HOLD_RAD)))
    return rate


def lead_rate(view: ClockView, lead_m: float) -> float:
    """1 until the reference leads the robot by ``lead_m`` of path, 0 from ``LEAD_TAPER_M``
    more (``inf``: never held)."""
    if view.ahead_m is None or math.isinf(lead_m):
        return 1.0
    return min(1.0, max(0.0, (lead_m + LEAD_TAPER_M - view.ahead_m) / LEAD_TAPER_M))


def junction_rate(ref_t_s: float, junction_t_s: float) -> float:
    """The clock tapering to a stop at a deferred replan's junction (reference time)."""
    return max(0.0, (junction_t_s - ref_t_s) / JUNCTION_TAPER_S)
