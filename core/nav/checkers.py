"""The goal checker and the progress checker: parts apart from the controller, as in Nav2.

The goal checker says when a robot has arrived (position, and heading unless the goal leaves
it free); the progress checker watches that a mission gets somewhere and says when it should
replan (it went quiet away from the goal, ran out of time after its reference ended, or
stopped closing in on the goal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from core.geometry import Pose, angle_diff
from core.messages import Observation

#: The robot has arrived only once it is this slow (ARIA's "stopped" is 4 mm/s; we allow more).
ARRIVED_SPEED_MPS = 0.02
#: Turning faster than this (rad/s) counts as moving.
TURNING_RADPS = 0.05
#: A robot at rest this long after its reference ended, outside the goal tolerance, replans.
SETTLED_S = 1.0


@dataclass(frozen=True, slots=True)
class GoalChecker:
    """Arrival: the reference has ended, the robot stands within ``tolerance_m`` of the goal
    and, for a goal with a heading, within ``heading_tolerance_rad`` of it, not turning.

    A goal whose ``theta`` is NaN has a free heading: it is judged on position only.
    """

    tolerance_m: float
    heading_tolerance_rad: float = math.pi

    def in_position(self, goal: Pose, obs: Observation, reference_ended: bool) -> bool:
        """Whether the robot stands at the goal's position (its heading not asked)."""
        dist = math.hypot(goal.x - obs.pose.x, goal.y - obs.pose.y)
        return reference_ended and dist <= self.tolerance_m and abs(obs.v_mps) < ARRIVED_SPEED_MPS

    @staticmethod
    def heading_error_rad(goal: Pose, pose: Pose) -> float:
        """Signed turn (rad) from ``pose``'s heading to the goal's (0 for a free heading)."""
        return angle_diff(goal.theta, pose.theta) if math.isfinite(goal.theta) else 0.0

    def aligned(self, goal: Pose, obs: Observation) -> bool:
        """Whether the robot faces the goal's heading within the tolerance and has stopped
        turning (always, for a free heading)."""
        if not math.isfinite(goal.theta):
            return True
        error = abs(self.heading_error_rad(goal, obs.pose))
        return error <= self.heading_tolerance_rad and abs(obs.omega_radps) < TURNING_RADPS

    def arrived(self, goal: Pose, obs: Observation, reference_ended: bool) -> bool:
        """Whether the robot reporting ``obs`` has arrived at ``goal`` (position and heading)."""
        return self.in_position(goal, obs, reference_ended) and self.aligned(goal, obs)


@dataclass(frozen=True, slots=True)
class Verdict:
    """What the progress checker says about this cycle.

    ``closer``: the robot came nearer the goal (the replans in a row without progress start
    again from zero); ``ended``: the reference ended and the robot stays off the goal (or the
    settle time ran out); ``stalled``: no progress for the progress window.
    """

    kind: Literal["going", "closer", "ended", "stalled"]
    reason: str = ""


class ProgressChecker:
    """Watches one mission's progress (see the module docstring).

    Args:
        window_s: the distance to the goal must shrink within this time ...
        min_m: ... by at least this much (or the robot move this far along a detour).
        settle_s: time allowed after the reference ends to arrive.
    """

    def __init__(self, window_s: float, min_m: float, settle_s: float) -> None:
        self.window_s, self.min_m, self.settle_s = window_s, min_m, settle_s
        self._best_goal_m = math.inf
        self._best_t_s = 0.0
        self._best_along_m = 0.0
        self._moved_t_s = 0.0

    def new_path(self, t_s: float) -> None:
        """A new path is followed from ``t_s``: progress along it counts from its start."""
        self._best_t_s, self._best_along_m = t_s, 0.0

    def pause(self, duration_s: float) -> None:
        """Leave ``duration_s`` (the robot was held: lost) out of every time check."""
        self._best_t_s += duration_s
        self._moved_t_s += duration_s

    def check(
        self, obs: Observation, goal_m: float, along_m: float, ended_t_s: float | None, goal: bool
    ) -> Verdict:
        """This cycle's verdict for a robot ``goal_m`` from the goal, ``along_m`` along its
        path, whose reference ended at ``ended_t_s`` (``None``: still running); ``goal``:
        a goal mission (a formula trajectory is only timed)."""
        t = obs.t_s
        if abs(obs.v_mps) > ARRIVED_SPEED_MPS or abs(obs.omega_radps) > TURNING_RADPS:
            self._moved_t_s = t
        if ended_t_s is not None:
            settled = t - max(self._moved_t_s, ended_t_s) > SETTLED_S
            if (settled and goal) or t - ended_t_s > self.settle_s:
                return Verdict("ended", f"ended {goal_m:.2f} m from the goal")
        if goal_m < self._best_goal_m - self.min_m:
            self._best_goal_m, self._best_t_s = goal_m, t
            return Verdict("closer")
        if along_m > self._best_along_m + self.min_m:
            self._best_along_m, self._best_t_s = along_m, t  # on a detour: moving is progress
        elif goal and t - self._best_t_s > self.window_s:
            return Verdict("stalled", f"no progress for {self.window_s:.0f} s")
        return Verdict("going")
