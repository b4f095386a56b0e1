"""The end of a goal mission: in position, turn on the spot to the goal's heading, let the pose
source settle, then arrive.

The tracking controllers cannot turn a robot at rest: their corrections scale with the
reference's speed, which is zero at the goal, so a robot used to end where its path brought it,
facing the way it came (42-135° off the station's heading on the ideal plant). Once the goal
checker says the robot stands in position, :class:`Arrival` takes the drive over and turns it
with a small law of its own (:class:`TurnLaw`), then stops it and decides.

Arrival also waits for the pose source:

* the map → odom correction must be at rest: Monte Carlo localization moves the reported pose
  toward its mean by a few centimetres and a degree per report (:mod:`core.localization.mcl`),
  so right after a turn the pose may still be moving; an arrival taken meanwhile would stand
  on a pose that is about to change (the turn law keeps correcting the heading meanwhile);
* the localizer's verdict must be ``localized``. The filter does not update a robot standing
  still (it waits for 0.2 m or 5° of motion) and needs a streak over metres to call itself
  localized again, so a long wait at the goal would not change the verdict: after
  ``LOCALIZATION_WAIT_S`` the robot arrives with a reason that says its pose was uncertain
  (the operator sees it; the offline runners judge the arrival on the truth). Replanning
  instead would drive the same doubtful pose the same way.

A robot whose estimate leaves the position tolerance meanwhile (a correction moved it) is
handed back to the navigator, which replans from where it stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from core.geometry import Pose, angle_diff
from core.localization.base import PoseEstimate
from core.messages import DriveCommand, Observation
from core.nav.checkers import ARRIVED_SPEED_MPS, GoalChecker
from core.nav.guards import REACTION_S
from core.robot import RobotModel

#: The turn law's gain (rad/s per rad of heading error). With the drive's reaction time
#: (``REACTION_S``, about 0.35 s) the loop gain × delay stays under 1/e, the bound under which a
#: proportional loop on an integrator with a dead time does not overshoot.
TURN_GAIN_PER_S = 1.0
#: The final turn's rate cap (rad/s, about 57°/s): brisk, and gentle on a payload.
TURN_MAX_RADPS = 1.0
#: The final turn uses this part of the robot's rotational acceleration limit (as the planned
#: references do, :data:`core.nav.parts.LIMIT_FRACTION`).
TURN_ACCEL_FRACTION = 0.8
#: A final turn (with the wait for the pose source) not over after this long fails the mission.
ARRIVAL_LIMIT_S = 20.0
#: In position and aligned, the robot waits at most this long for a ``localized`` verdict.
LOCALIZATION_WAIT_S = 3.0
#: The map → odom frame counts as at rest once it moves less than this in a cycle ...
FRAME_STILL_M = 0.002
#: ... and turns less than this.
FRAME_STILL_RAD = math.radians(0.1)

ArrivalKind = Literal["turning", "arrived", "off", "failed"]


@dataclass(frozen=True, slots=True)
class TurnLaw:
    """Turning on the spot to a heading: P on the heading error, at most the rate from which
    the robot still stops within the error (through its reaction time, at ``accel_radps2``),
    slewed at ``accel_radps2``.

    Args:
        gain_per_s: rad/s of turn rate per rad of heading error.
        max_rate_radps: turn rate cap.
        accel_radps2: rotational acceleration and deceleration used.
        reaction_s: time from a command to the wheels following it (latency plus lag).
    """

    gain_per_s: float
    max_rate_radps: float
    accel_radps2: float
    reaction_s: float = REACTION_S

    @classmethod
    def for_robot(cls, model: RobotModel) -> TurnLaw:
        """The law within ``model``'s turn-rate and rotational acceleration limits."""
        return cls(
            TURN_GAIN_PER_S,
            min(TURN_MAX_RADPS, model.max_rot_speed_radps),
            TURN_ACCEL_FRACTION * model.rot_accel_radps2,
        )

    def rate_radps(self, error_rad: float, last_rate_radps: float, dt_s: float) -> float:
        """The turn rate to command for a heading ``error_rad`` (signed: goal − robot), given
        the rate commanded ``dt_s`` ago."""
        e, a, tau = abs(error_rad), self.accel_radps2, self.reaction_s
        # the fastest rate ω from which the robot stops within e: ω τ + ω² / (2 a) = e
        stoppable = a * (math.sqrt(tau * tau + 2.0 * e / a) - tau)
        target = math.copysign(min(self.gain_per_s * e, stoppable, self.max_rate_radps), error_rad)
        step = a * dt_s
        return max(last_rate_radps - step, min(last_rate_radps + step, target))


@dataclass(frozen=True, slots=True)
class ArrivalStep:
    """This cycle's command and what the arrival says.

    ``turning``: still turning or waiting (send ``command``); ``arrived``: done (``reason``
    notes an uncertain pose); ``off``: the estimate left the position tolerance (replan;
    ``reason`` says how far); ``failed``: the turn did not end within ``ARRIVAL_LIMIT_S``.
    """

    command: DriveCommand
    kind: ArrivalKind
    reason: str = ""


def frame_still(before: Pose, after: Pose) -> bool:
    """Whether the map → odom frame moved less than ``FRAME_STILL_M`` / ``FRAME_STILL_RAD``."""
    moved = math.hypot(after.x - before.x, after.y - before.y)
    return moved < FRAME_STILL_M and abs(angle_diff(after.theta, before.theta)) < FRAME_STILL_RAD


class Arrival:
    """The final phase of one goal, from the cycle the robot stood in position.

    Args:
        checker: the mission's goal checker (its tolerances).
        law: the turn law.
        obs: the report the robot stood in position with.
        estimate: the localizer's estimate then.
    """

    def __init__(
        self, checker: GoalChecker, law: TurnLaw, obs: Observation, estimate: PoseEstimate
    ) -> None:
        self.checker, self.law = checker, law
        self.since_s = obs.t_s
        self._rate_radps = obs.omega_radps
        self._frame = estimate.map_from_odom
        self._waiting_since_s: float | None = None

    def step(
        self, goal: Pose, obs: Observation, estimate: PoseEstimate, dt_s: float
    ) -> ArrivalStep:
        """The command for this cycle and the verdict, for a robot reporting ``obs`` (its pose
        on the map) with the localizer's ``estimate``."""
        still = frame_still(self._frame, estimate.map_from_odom)
        self._frame = estimate.map_from_odom
        dist = math.hypot(goal.x - obs.pose.x, goal.y - obs.pose.y)
        if dist > self.checker.tolerance_m:
            return ArrivalStep(DriveCommand(), "off", f"{dist:.2f} m off the goal once there")
        error = self.checker.heading_error_rad(goal, obs.pose)
        self._rate_radps = self.law.rate_radps(error, self._rate_radps, dt_s)
        turn = DriveCommand(0.0, self._rate_radps)
        settled = still and abs(obs.v_mps) < ARRIVED_SPEED_MPS and self.checker.aligned(goal, obs)
        if settled and estimate.status == "localized":
            return ArrivalStep(DriveCommand(), "arrived")
        if settled:
            if self._waiting_since_s is None:
                self._waiting_since_s = obs.t_s
            if obs.t_s - self._waiting_since_s >= LOCALIZATION_WAIT_S:
                why = (
                    f"arrived with localization {estimate.status} (waited "
                    f"{LOCALIZATION_WAIT_S:.0f} s at the goal for it to settle)"
                )
                return ArrivalStep(DriveCommand(), "arrived", why)
        else:
            self._waiting_since_s = None
        if obs.t_s - self.since_s > ARRIVAL_LIMIT_S:
            why = (
                f"did not settle on the goal's heading within {ARRIVAL_LIMIT_S:.0f} s "
                f"({math.degrees(abs(error)):.0f}° off)"
            )
            return ArrivalStep(DriveCommand(), "failed", why)
        return ArrivalStep(turn, "turning")
