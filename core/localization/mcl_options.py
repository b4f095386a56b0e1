"""The Monte Carlo localizer's settings (defaults after the localization notes §6)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from core.errors import InvalidParameter
from core.localization.base import PoseSpread
from core.localization.motion import MotionNoise
from core.localization.scouts import ScoutOptions
from core.localization.sonar_model import SonarModelOptions
from core.localization.status import StatusOptions


@dataclass(frozen=True)
class MCLOptions:
    """How the Monte Carlo localizer filters (defaults after the localization notes §6).

    Args:
        particle_count: particles in the cloud (fixed; 500 fits the 2 ms budget).
        initial_spread: σ of the cloud around the constructor's initial pose.
        motion: the odometry motion model's noise.
        sonar: the sonar measurement model.
        beam_exponent: the tempering of the beams' summed log-likelihood (sonar beams that
            see the same wall are not independent; 1 would make the filter overconfident).
        update_min_d_m: travel between sensor updates (SONARNL ``TriggerDistance``, 0.2 m).
        update_min_a_rad: turn between sensor updates (SONARNL ``TriggerAngle``, 5°).
        resample_ess_frac: resample when the effective sample size drops below this × N.
        alpha_slow: rate of the long-term average weight (AMCL ``recovery_alpha_slow``).
        alpha_fast: rate of the short-term average weight (AMCL ``recovery_alpha_fast``).
        max_inject_frac: at most this fraction of the cloud is replaced by random particles
            per update (none while the verdict is ``localized``).
        suspect_inject_frac: at least this fraction is, while the verdict is ``lost`` and
            suspect (an ``uncertain`` filter injects by the weights' averages alone).
        inject_candidates: while ``lost`` and suspect, each injected particle is the best
            of this many random poses scored against the update's readings (1: uniform).
            Otherwise injected poses are uniform: guided look-alikes took the weight from a
            placed robot beside unmapped pallets, and from a doubtful one among the missions'
            clutter, and made it lost.
        stalled_update_period_s: a stalled robot (pushing, its odometry creeping) is updated
            this often standing still, so that the sonars can place it.
        lost_update_period_s: the same for a ``lost`` robot (stopped by the navigator). Off
            (``inf``) by default: in the warehouse's look-alike aisles a stopped robot's cloud
            settled on wrong poses, the navigator drove on them while ``uncertain``, and a
            streak once held 21 m off; a lost robot that stays stopped is the safe outcome.
        readings_per_update: an update uses the sonar readings of up to this many of the
            latest SIPs since the previous one.
        readings_exponent: the tempering is divided by (readings used) ** this (the SIPs of
            one step see the same walls; 0 would count them as independent).
        inside_log_penalty: log-weight added to a particle whose centre is in a blocked cell
            or off the map (a robot cannot stand in a wall).
        mode_radius_m: the cloud's main mode is its heaviest cluster of this radius.
        settle_travel_m: after a set pose, the near scouts' test may draw the cloud again on
            them until the robot has driven this far (a rough start pose's cloud may settle on
            a look-alike beside the truth; later, a place beside the estimate that explains
            the readings better is as likely a look-alike beside a carried robot's stale
            estimate: see ``doubt_min_travel_m``).
        settle_gate_m: ... and only onto near scouts whose mean lies within this (or twice the
            set spread) of where the set pose, carried on by the odometry, puts the robot now,
            widened with the travel since (a redraw farther off moves the estimate away from
            what the operator said: in an aisle, onto the look-alike a few tens of centimetres
            along it, where an unmapped box fits the echoes better than the truth does).
        doubt_min_travel_m: after the settling metres, the near scouts' test still runs, its
            sum started again where they end: when it fires on a ``localized`` filter, the
            verdict becomes ``uncertain`` and suspect (the place beside the estimate may be a
            look-alike beside a carried robot's stale estimate, and only the relocalization
            streak makes it ``localized`` again), and the cloud is drawn on the near scouts as
            while settling (a doubted cloud left where it was widened, was lost, and in the
            courtyard relocalized 8 m off or turned 180°). Only updates with at least this
            odometric travel count toward that test: turning on the spot, one set of echoes
            repeated at every 5° pulled a right cloud onto a wrong place (missions seeds 64
            and 148, at a goal and at a turn). Measured: the 3 m kidnaps of ``carga bench
            shift --kidnap-at-s 60`` (seeds 1-12) left ``localized`` within 10 s in 11 of 12
            instead of 7.
        frame_step_m: the reported pose moves toward the filter's by at most this per report.
        frame_step_rad: the same for the heading.
        frame_jump_m: a correction larger than this is taken at once (a relocalization).
        frame_jump_rad: the same for the heading.
        status: thresholds of the verdict.
        scouts: the ratio test's scout hypotheses (:mod:`core.localization.scouts`).
    """

    particle_count: int = 500
    initial_spread: PoseSpread = field(default_factory=PoseSpread)
    motion: MotionNoise = field(default_factory=MotionNoise)
    sonar: SonarModelOptions = field(default_factory=SonarModelOptions)
    beam_exponent: float = 0.5
    update_min_d_m: float = 0.2
    update_min_a_rad: float = math.radians(5.0)
    resample_ess_frac: float = 0.5
    alpha_slow: float = 0.001
    alpha_fast: float = 0.1
    max_inject_frac: float = 0.05
    suspect_inject_frac: float = 0.02
    inject_candidates: int = 20
    stalled_update_period_s: float = 1.0
    lost_update_period_s: float = math.inf
    mode_radius_m: float = 0.5
    settle_travel_m: float = 5.0
    settle_gate_m: float = 0.6
    doubt_min_travel_m: float = 0.1
    readings_per_update: int = 2
    readings_exponent: float = 0.5
    inside_log_penalty: float = -8.0
    frame_step_m: float = 0.03
    frame_step_rad: float = math.radians(1.0)
    frame_jump_m: float = 0.5
    frame_jump_rad: float = math.radians(15.0)
    status: StatusOptions = field(default_factory=StatusOptions)
    scouts: ScoutOptions = field(default_factory=ScoutOptions)

    def __post_init__(self) -> None:
        if self.particle_count < 10:
            raise InvalidParameter(f"particle_count must be ≥ 10; got {self.particle_count}")
        if not 0.0 < self.beam_exponent <= 1.0:
            raise InvalidParameter(f"beam_exponent must be in (0, 1]; got {self.beam_exponent}")
        if not 0.0 <= self.resample_ess_frac <= 1.0:
            raise InvalidParameter(
                f"resample_ess_frac must be in [0, 1]; got {self.resample_ess_frac}"
            )
        if not 0.0 <= self.alpha_slow <= self.alpha_fast <= 1.0:
            raise InvalidParameter(
                "recovery rates must satisfy 0 ≤ alpha_slow ≤ alpha_fast ≤ 1; got "
                f"{self.alpha_slow}, {self.alpha_fast}"
            )
        for name in ("max_inject_frac", "suspect_inject_frac", "readings_exponent"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise InvalidParameter(f"MCL option {name} must be in [0, 1]; got {value}")
        if self.inject_candidates < 1:
            raise InvalidParameter(f"inject_candidates must be ≥ 1; got {self.inject_candidates}")
        for name in ("stalled_update_period_s", "lost_update_period_s"):
            if not getattr(self, name) > 0:
                raise InvalidParameter(f"{name} must be > 0 s; got {getattr(self, name)}")
        if self.readings_per_update < 1:
            raise InvalidParameter(
                f"readings_per_update must be ≥ 1; got {self.readings_per_update}"
            )
        for name in (
            "update_min_d_m",
            "update_min_a_rad",
            "frame_step_m",
            "frame_step_rad",
            "settle_travel_m",
            "doubt_min_travel_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InvalidParameter(f"MCL option {name} must be a number ≥ 0; got {value}")
        if not self.settle_gate_m >= 0:  # inf: no gate
            raise InvalidParameter(
                f"MCL option settle_gate_m must be ≥ 0 m (inf: no gate); got {self.settle_gate_m}"
            )
