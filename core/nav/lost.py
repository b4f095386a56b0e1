"""What a lost robot does: turn slowly on the spot, so the localizer sees new ranges, then wait.

A robot that stands still gathers no new evidence: its sonars keep reporting the same few
ranges, and a particle filter does not even update until the robot has moved or turned
(SONARNL's ``TriggerAngle``, 5° in :mod:`core.localization.mcl`). So while the localizer calls
the robot ``lost`` during a mission, :class:`LostTurn` turns it on the spot, slowly and in one
direction, through at most one full turn (once it stands; a robot lost at speed brakes
first): every 5° the filter weighs a new set of ranges, and over a turn each sonar has swept
the whole room. Then the robot stops and waits, for the
localizer or for an operator to set its pose; the navigator says so in an event.

Safety: a turn on the spot sweeps no new floor with the circular footprint the navigator
plans with (and the simulator collides with), and nothing here reads the map pose, which the
filter is moving about while lost. The turn is still held (slewed to rest) while any echo lies
within the footprint plus ``TOUCH_MARGIN_M``, something touching or leaning into the robot,
and the navigator passes the command through its avoidance strategy's filter like any other.
The turned angle is integrated from the odometric heading, which the localizer does not move.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from core.avoidance.monitor import SpeedLimits, echo_points
from core.geometry import Pose, angle_diff
from core.localization.base import PoseEstimate
from core.messages import DriveCommand, Observation
from core.nav.arrival import TURN_ACCEL_FRACTION, TURN_GAIN_PER_S, TurnLaw
from core.nav.checkers import ARRIVED_SPEED_MPS
from core.robot import RobotModel

#: The lost turn's rate (rad/s, 20°/s): the filter updates every 5° of turn, so about four
#: times a second, and a full turn takes about 20 s; slow enough for a person nearby to see it
#: coming, and for the 16 sonars' ring (one full cycle in 100 ms here) to blur nothing.
LOST_TURN_RATE_RADPS = math.radians(20.0)
#: The turn is over once less than this is left of it (the law slows to it smoothly).
DONE_RAD = math.radians(2.0)
#: An echo this close to the footprint (m) holds the turn: something touches the robot.
TOUCH_MARGIN_M = 0.05
#: A turn held this much longer than it takes at its rate is given up (s).
HOLD_ALLOWANCE_S = 20.0

#: A lost robot whose estimate comes back ``uncertain`` this near (m) where the odometry
#: carries its last pose before the spell drives on (the kidnap benchmark carries 3 m).
RESUME_NEAR_M = 0.5

LostKind = Literal["turning", "held", "done"]


def may_resume(estimate: PoseEstimate, odom: Pose, before: tuple[Pose, Pose] | None) -> bool:
    """Whether a lost robot may drive again: its localizer says ``localized``, or
    ``uncertain`` within ``RESUME_NEAR_M`` of where the odometry (now ``odom``) carries the
    last map pose before the spell (``before``: that pose and its odometric pose), a false
    alarm. An ``uncertain`` estimate anywhere else may be a look-alike: driving on it at the
    uncertain speed has hit things and "arrived" at the wrong station, so the robot waits for
    ``localized`` or an operator's set pose (issue 11)."""
    if estimate.status == "localized":
        return True
    if estimate.status != "uncertain" or before is None:
        return False
    pose, at = before
    return estimate.pose.distance_to(pose.carried(at, odom)) <= RESUME_NEAR_M


@dataclass(frozen=True, slots=True)
class LostStep:
    """This cycle's command and where the turn stands.

    ``turning``: send ``command``; ``held``: the robot is still rolling (``command`` stops it
    first) or an echo touches the footprint (``command`` slows the turn to rest); ``done``: the
    turn is over (or gave up), ``command`` is zero and the robot waits.
    """

    command: DriveCommand
    kind: LostKind


def touching(
    ranges_m: Sequence[float],
    sonar: Sequence[tuple[float, float, float]],
    reach_m: float,
    limits: SpeedLimits,
) -> bool:
    """Whether any echo (anywhere on its cone's arc as the collision monitor models it, robot
    frame) lies within ``reach_m`` of the centre of rotation."""
    points = echo_points(ranges_m, sonar, limits.cone_rad, limits.arc_points)
    return bool(len(points)) and bool((points[:, 0] ** 2 + points[:, 1] ** 2 < reach_m**2).any())


class LostTurn:
    """One lost spell's turn on the spot (see the module docstring).

    Args:
        model: the robot (footprint radius and rotational acceleration).
        odom: the robot's odometric report when it became lost.
        limits: the collision monitor's model (its sonar cone).
        total_rad: how far to turn (one full turn: ``2π``).
        rate_radps: the turn rate cap.
    """

    def __init__(
        self,
        model: RobotModel,
        odom: Observation,
        limits: SpeedLimits,
        total_rad: float = 2.0 * math.pi,
        rate_radps: float = LOST_TURN_RATE_RADPS,
    ) -> None:
        rate = min(rate_radps, model.max_rot_speed_radps)
        self.law = TurnLaw(TURN_GAIN_PER_S, rate, TURN_ACCEL_FRACTION * model.rot_accel_radps2)
        self.total_rad = total_rad
        self.reach_m = model.radius_m + TOUCH_MARGIN_M
        self.limits = limits
        self.turned_rad = 0.0
        self.since_s = odom.t_s
        self.limit_s = total_rad / rate + HOLD_ALLOWANCE_S
        self._theta = odom.pose.theta
        self._rate_radps = 0.0

    def describe(self) -> str:
        """What the robot does about it, for the ``lost`` event."""
        return (
            f"turning on the spot ({math.degrees(self.total_rad):.0f}° at "
            f"{math.degrees(self.law.max_rate_radps):.0f}°/s) for the sonars to see more of "
            "the map"
        )

    def gave_up(self) -> str:
        """The ``lost`` event once the turn is over and the robot still lost."""
        return (
            f"not localized after turning {math.degrees(self.turned_rad):.0f}° on the spot: "
            "the robot waits for the localizer or an operator's set pose"
        )

    def step(
        self, odom: Observation, sonar: Sequence[tuple[float, float, float]], dt_s: float
    ) -> LostStep:
        """The command for this cycle, for a robot reporting ``odom`` (its odometric pose)
        from sonars at ``sonar`` (robot frame)."""
        self.turned_rad += abs(angle_diff(odom.pose.theta, self._theta))
        self._theta = odom.pose.theta
        left = self.total_rad - self.turned_rad
        if left <= DONE_RAD or odom.t_s - self.since_s > self.limit_s:
            self._rate_radps = 0.0
            return LostStep(DriveCommand(), "done")
        if abs(odom.v_mps) >= ARRIVED_SPEED_MPS:  # first stop (a lost robot met at speed)
            self._rate_radps = 0.0
            return LostStep(DriveCommand(), "held")
        if touching(odom.sonar_ranges_m, sonar, self.reach_m, self.limits):
            self._rate_radps = self.law.rate_radps(0.0, self._rate_radps, dt_s)
            return LostStep(DriveCommand(0.0, self._rate_radps), "held")
        self._rate_radps = self.law.rate_radps(left, self._rate_radps, dt_s)
        return LostStep(DriveCommand(0.0, self._rate_radps), "turning")


class LostSpell:
    """The navigator's part for a lost robot: when the spell began, the turn on the spot, and
    the last pose before it (for :func:`may_resume`)."""

    def __init__(self) -> None:
        self.since_s: float | None = None  # robot time the localizer became lost
        self.turn: LostTurn | None = None
        #: the map and odometric poses of the last report before a spell
        self.before: tuple[Pose, Pose] | None = None

    def holds(self, estimate: PoseEstimate, odom: Pose) -> bool:
        """Whether the robot is (still) lost this cycle."""
        if estimate.status == "lost":
            return True
        return self.since_s is not None and not may_resume(estimate, odom, self.before)

    def begin(
        self,
        estimate: PoseEstimate,
        odom: Observation,
        model: RobotModel,
        limits: SpeedLimits,
        turn_rad: float,
        turn_rate_radps: float,
        why: str | None = None,
    ) -> str | None:
        """Note a new spell (``None`` if one is under way) and begin the turn on the spot
        unless ``turn_rad`` is 0; the ``lost`` event's text (``why``: the navigator's own
        reason, when the localizer did not say ``lost``)."""
        if self.since_s is not None:
            return None
        self.since_s = estimate.t_s
        said = why if why is not None else f"score {estimate.score:.2f}"
        detail = f"localization lost ({said}): robot stopped"
        if turn_rad > 0:
            self.turn = LostTurn(model, odom, limits, turn_rad, turn_rate_radps)
            detail += f"; {self.turn.describe()}"
        return detail

    def end(self, t_s: float) -> float:
        """End the spell at ``t_s``; how long it lasted (s)."""
        since, self.since_s, self.turn = self.since_s, None, None
        return t_s - since if since is not None else 0.0
