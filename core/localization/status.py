"""The localizer's verdict (``localized`` / ``uncertain`` / ``lost``) with hysteresis.

The verdict is made at each sensor update from the cloud's spread and from how well the
sonars agree with the map (the score: the fraction of beams the map explains, after
SONARNL's ``PassThreshold`` idea). Entering ``localized`` asks for more than staying in it,
so a robot on the edge does not flicker; ``lost`` needs a wide cloud or poor agreement for
several updates in a row (one bad sweep past a crowd is not a lost robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.errors import InvalidParameter
from core.localization.base import LocalizationStatus


@dataclass(frozen=True, slots=True)
class StatusOptions:
    """Thresholds of the verdict (all assumptions, checked in the simulator).

    Args:
        enter_std_xy_m: position σ at or below which the cloud may become ``localized``.
        enter_std_theta_rad: heading σ at or below which it may become ``localized``.
        enter_score: smoothed score at or above which it may become ``localized``.
        exit_std_xy_m: position σ above which a ``localized`` cloud becomes ``uncertain``.
        exit_std_theta_rad: heading σ above which it becomes ``uncertain``.
        exit_score: smoothed score below which it becomes ``uncertain``.
        lost_std_xy_m: position σ above which the robot is ``lost``.
        lost_score: a score below this is a poor update.
        lost_after_updates: this many poor updates in a row make the robot ``lost``.
        recover_std_xy_m: a ``lost`` robot is only ``uncertain`` again once its σ is below this.
        score_smoothing: weight of the newest score in the smoothed score (0–1].
    """

    enter_std_xy_m: float = 0.15
    enter_std_theta_rad: float = math.radians(8.0)
    enter_score: float = 0.55
    exit_std_xy_m: float = 0.25
    exit_std_theta_rad: float = math.radians(12.0)
    exit_score: float = 0.4
    lost_std_xy_m: float = 1.0
    lost_score: float = 0.3
    lost_after_updates: int = 6
    recover_std_xy_m: float = 0.5
    score_smoothing: float = 0.3

    def __post_init__(self) -> None:
        if not self.enter_std_xy_m <= self.exit_std_xy_m <= self.lost_std_xy_m:
            raise InvalidParameter(
                "status thresholds must satisfy enter_std_xy_m ≤ exit_std_xy_m ≤ lost_std_xy_m; "
                f"got {self.enter_std_xy_m}, {self.exit_std_xy_m}, {self.lost_std_xy_m}"
            )
        if not self.enter_std_theta_rad <= self.exit_std_theta_rad:
            raise InvalidParameter("enter_std_theta_rad must be ≤ exit_std_theta_rad")
        if not 0.0 <= self.lost_score <= self.exit_score <= self.enter_score <= 1.0:
            raise InvalidParameter(
                "scores must satisfy 0 ≤ lost_score ≤ exit_score ≤ enter_score ≤ 1; got "
                f"{self.lost_score}, {self.exit_score}, {self.enter_score}"
            )
        if self.lost_after_updates < 1:
            raise InvalidParameter(f"lost_after_updates must be ≥ 1; got {self.lost_after_updates}")
        if not 0.0 < self.score_smoothing <= 1.0:
            raise InvalidParameter(f"score_smoothing must be in (0, 1]; got {self.score_smoothing}")


class StatusTracker:
    """Turns each update's spread and score into a verdict, remembering the last one.

    Args:
        options: the thresholds.
        status: the verdict to start from.
    """

    def __init__(
        self, options: StatusOptions | None = None, status: LocalizationStatus = "uncertain"
    ) -> None:
        self.options = options or StatusOptions()
        self.status: LocalizationStatus = status
        self.smoothed_score = math.nan
        self.poor_updates = 0

    def reset(self, status: LocalizationStatus) -> None:
        """Start again from ``status`` (after an operator set the pose), forgetting the scores."""
        self.status = status
        self.smoothed_score = math.nan
        self.poor_updates = 0

    def update(self, std_xy_m: float, std_theta_rad: float, score: float) -> LocalizationStatus:
        """The verdict after one sensor update."""
        o = self.options
        if math.isnan(self.smoothed_score):
            self.smoothed_score = score
        else:
            self.smoothed_score += o.score_smoothing * (score - self.smoothed_score)
        self.poor_updates = self.poor_updates + 1 if score < o.lost_score else 0
        s = self.smoothed_score
        tight = std_xy_m <= o.enter_std_xy_m and std_theta_rad <= o.enter_std_theta_rad
        loose = std_xy_m > o.exit_std_xy_m or std_theta_rad > o.exit_std_theta_rad
        if std_xy_m > o.lost_std_xy_m or self.poor_updates >= o.lost_after_updates:
            self.status = "lost"
        elif self.status == "lost":
            if std_xy_m <= o.recover_std_xy_m and s >= o.exit_score:
                self.status = "localized" if tight and s >= o.enter_score else "uncertain"
        elif self.status == "localized":
            if loose or s < o.exit_score:
                self.status = "uncertain"
        elif tight and s >= o.enter_score:
            self.status = "localized"
        return self.status
