"""The localizer's verdict (``localized`` / ``uncertain`` / ``lost``) with hysteresis.

The verdict is made at each sensor update from the cloud's spread and from how well the
sonars agree with the map (the score: the fraction of beams the map explains, after
SONARNL's ``PassThreshold`` idea). Entering ``localized`` asks for more than staying in it,
so a robot on the edge does not flicker; ``lost`` needs a wide cloud or poor agreement for
several updates in a row (one bad sweep past a crowd is not a lost robot).

After the robot was ``lost``, or left ``localized`` because the sonars stopped agreeing with
the map (a kidnap, a bad start), the cloud that forms again may sit on a wrong pose that looks
like the right one: in a warehouse of parallel aisles a cloud metres off scores 0.6–0.99 on
single updates. Such a *suspect* filter becomes ``localized`` again only after a streak: a
compact cloud and a high score at every update over several metres of travel (the symmetric
look-alikes stop agreeing as the robot drives past the end of an aisle or a turn). The streak
judges the cloud's main mode (its heaviest cluster), since a lost filter keeps injecting
look-alike poses that widen the whole cloud: the mode must hold nearly all the weight.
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
        relocalize_updates: a suspect filter needs this many good updates in a row.
        relocalize_min_score: a good update of the streak scores at least this.
        relocalize_mean_score: the streak's scores average at least this.
        relocalize_travel_m: the robot drove at least this far during the streak (odometry).
        relocalize_mode_mass: the cloud's main mode holds at least this share of the weight.
        relocalize_offset_m: and the whole cloud's mean is at most this far from the mode's
            (the rest of the weight sits nowhere far: a look-alike that holds 90 % of a cloud
            whose other 10 % is 7 m away is not a relocalization).
        kidnap_strict_score: a ``localized`` update whose strict score (short echoes counted
            against the pose) is below this is a doubtful one.
        kidnap_after_updates: this many doubtful updates in a row make a ``localized`` robot
            ``uncertain`` and suspect (a kidnap: the lenient score stays high, since a pose
            metres off still explains the echoes it does not find too short). Measured in
            20-leg warehouse shifts (seeds 1, 2): beside unmapped boxes the strict score fell
            below 0.55 for at most one update in a row; after a 3 m kidnap it stayed at
            0.40–0.57, and 0.25–0.50 on the test loop. But the randomized missions' clutter
            (``bench missions --n 40``) holds it lower for longer: 0.55 / 6 caught a shift
            kidnap in 5.6 s and failed 7 of 40 missions (false kidnaps, then a wrong
            recovery); 0.5 / 6: 7.5 s and 5 of 40; 0.45 / 8: 27 s and none. Transport comes
            first, so 0.45 / 8.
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
    relocalize_updates: int = 25
    relocalize_min_score: float = 0.75
    relocalize_mean_score: float = 0.9
    relocalize_travel_m: float = 6.0
    relocalize_mode_mass: float = 0.9
    relocalize_offset_m: float = 0.25
    kidnap_strict_score: float = 0.45
    kidnap_after_updates: int = 8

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
        if not 0.0 <= self.kidnap_strict_score <= 1.0:
            raise InvalidParameter(
                f"kidnap_strict_score must be in [0, 1]; got {self.kidnap_strict_score}"
            )
        if self.kidnap_after_updates < 1:
            raise InvalidParameter(
                f"kidnap_after_updates must be ≥ 1; got {self.kidnap_after_updates}"
            )
        if self.relocalize_updates < 1:
            raise InvalidParameter(f"relocalize_updates must be ≥ 1; got {self.relocalize_updates}")
        if not 0.0 <= self.relocalize_min_score <= self.relocalize_mean_score <= 1.0:
            raise InvalidParameter(
                "relocalization scores must satisfy 0 ≤ relocalize_min_score ≤ "
                f"relocalize_mean_score ≤ 1; got {self.relocalize_min_score}, "
                f"{self.relocalize_mean_score}"
            )
        if not (math.isfinite(self.relocalize_travel_m) and self.relocalize_travel_m >= 0):
            raise InvalidParameter(
                f"relocalize_travel_m must be a distance ≥ 0 m; got {self.relocalize_travel_m}"
            )


@dataclass(frozen=True, slots=True)
class ModeSpread:
    """The cloud's main mode: its share of the weight, its spread (m, rad), and how far the
    whole cloud's mean lies from the mode's (m)."""

    mass: float
    std_xy_m: float
    std_theta_rad: float
    offset_m: float = 0.0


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
        self.reset(status)

    def reset(self, status: LocalizationStatus) -> None:
        """Start again from ``status`` (after an operator set the pose), forgetting the scores."""
        self.status: LocalizationStatus = status
        self.smoothed_score = math.nan
        self.poor_updates = 0
        #: localized updates in a row whose strict score was doubtful
        self.doubtful_updates = 0
        #: the filter may sit on a wrong pose: ``localized`` needs the streak
        self.suspect = False
        #: the ratio test found a better place: ``lost`` until the streak holds
        self.held_lost = False
        self._streak_updates = 0
        self._streak_score_sum = 0.0
        self._streak_travel_m = 0.0

    @property
    def searching(self) -> bool:
        """``lost`` and suspect: the filter looks for the robot elsewhere (guided injection).
        A merely doubtful (``uncertain``) filter does not: its cloud is as likely right."""
        return self.suspect and self.status == "lost"

    def declare_kidnap(self) -> None:
        """The scouts' ratio test found a better place far from the estimate: ``lost`` (the
        navigator stops), and only the relocalization streak ends it (a look-alike that a
        cloud reseeded on it must outscore over metres, not an update's spread and score)."""
        self.status, self.suspect, self.held_lost = "lost", True, True
        self.doubtful_updates = self.poor_updates = 0
        self._extend_streak(False, 0.0, 0.0)

    def declare_doubt(self) -> None:
        """A place beside the estimate explains the readings decisively better than the cloud
        (the near scouts' test, after the settling metres): a ``localized`` filter becomes
        ``uncertain`` and suspect, so only the relocalization streak makes it ``localized``
        again (the cloud drawn on that place may sit on a look-alike)."""
        if self.status == "localized":
            self._doubt()
            self._extend_streak(False, 0.0, 0.0)  # the streak starts after the doubt

    def update(
        self,
        std_xy_m: float,
        std_theta_rad: float,
        score: float,
        travel_m: float = 0.0,
        mode: ModeSpread | None = None,
        strict_score: float | None = None,
    ) -> LocalizationStatus:
        """The verdict after one sensor update.

        Args:
            std_xy_m: the cloud's larger position σ.
            std_theta_rad: its heading σ.
            score: the fraction of echoes the map explains at the estimate (0–1).
            travel_m: odometric distance driven since the previous update.
            mode: the main mode's weight and spread (``None``: the whole cloud is the mode);
                a mode that holds ``relocalize_mode_mass`` of the weight stands for the cloud
                (a few injected look-alikes do not make a placed robot lost).
            strict_score: the share of all echoes explained, short ones counted against
                (``None``: ``score``); the streak uses it, since leaving short echoes out
                flatters a wrong pose.
        """
        o = self.options
        if math.isnan(self.smoothed_score):
            self.smoothed_score = score
        else:
            self.smoothed_score += o.score_smoothing * (score - self.smoothed_score)
        self.poor_updates = self.poor_updates + 1 if score < o.lost_score else 0
        s = self.smoothed_score
        m = mode or ModeSpread(1.0, std_xy_m, std_theta_rad)
        if m.mass >= o.relocalize_mode_mass:
            std_xy_m, std_theta_rad = m.std_xy_m, m.std_theta_rad
        tight = std_xy_m <= o.enter_std_xy_m and std_theta_rad <= o.enter_std_theta_rad
        loose = std_xy_m > o.exit_std_xy_m or std_theta_rad > o.exit_std_theta_rad
        compact = (
            m.mass >= o.relocalize_mode_mass
            and m.offset_m <= o.relocalize_offset_m
            and m.std_xy_m <= o.enter_std_xy_m
            and m.std_theta_rad <= o.enter_std_theta_rad
        )
        strict = score if strict_score is None else strict_score
        doubtful = self.status == "localized" and strict < o.kidnap_strict_score
        self.doubtful_updates = self.doubtful_updates + 1 if doubtful else 0
        self._extend_streak(compact and strict >= o.relocalize_min_score, strict, travel_m)
        if self.suspect:
            may_enter = self._streak_held() and s >= o.enter_score
        else:
            may_enter = tight and s >= o.enter_score
        if self.held_lost:
            if may_enter:
                self.status, self.held_lost = "localized", False
        elif std_xy_m > o.lost_std_xy_m or self.poor_updates >= o.lost_after_updates:
            self.status, self.suspect = "lost", True
        elif self.status == "lost":
            if std_xy_m <= o.recover_std_xy_m and s >= o.exit_score:
                self.status = "localized" if may_enter else "uncertain"
        elif self.status == "localized":
            if s < o.exit_score or self.doubtful_updates >= o.kidnap_after_updates:
                self._doubt()
            elif loose:
                self.status = "uncertain"
        elif may_enter:
            self.status = "localized"
        if self.status == "localized":
            self.suspect = False
        return self.status

    def _doubt(self) -> None:
        """``localized`` → ``uncertain`` and suspect (only the streak makes it ``localized``)."""
        self.status, self.suspect = "uncertain", True
        self.doubtful_updates = 0

    def _extend_streak(self, good: bool, score: float, travel_m: float) -> None:
        if not good:
            self._streak_updates, self._streak_score_sum, self._streak_travel_m = 0, 0.0, 0.0
            return
        self._streak_updates += 1
        self._streak_score_sum += score
        self._streak_travel_m += travel_m

    def _streak_held(self) -> bool:
        o = self.options
        n = self._streak_updates
        return (
            n >= o.relocalize_updates
            and self._streak_score_sum / n >= o.relocalize_mean_score
            and self._streak_travel_m >= o.relocalize_travel_m
        )
