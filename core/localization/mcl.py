"""Monte Carlo localization with the sonars (augmented MCL, after AMCL and SONARNL).

Each report: the odometric step since the last sensor update moves the cloud (the motion
model's noise is drawn for the whole step at the update, so the spread it adds does not
depend on the SIP rate). Once the robot has moved ``update_min_d_m`` or turned
``update_min_a_rad`` (AMCL's ``update_min_d`` / ``update_min_a``; updating while standing
still would reuse one measurement until the cloud locks on), the sonars weigh the particles,
a low-variance resample follows when the effective sample size falls below a fraction of N,
and, once the verdict is no longer ``localized``, random particles over the free cells are
injected when the short-term average weight drops below the long-term one (w_fast / w_slow,
Thrun et al. *Probabilistic Robotics* §8.3.5) so that a robot carried away can relocalize. A
``localized`` filter injects none (beside unmapped pallets random particles in a look-alike
aisle took 20–40 % of a right cloud's weight: a spurious ``lost``); a kidnap ends ``localized``
through the scouts' test (below) or the strict score (see :mod:`core.localization.status`).
While ``lost`` and suspect, a small share of the cloud is always random (each the best of a
few draws against the readings), so a cloud on a look-alike pose keeps meeting the right one.
An ``uncertain`` filter injects only by w_fast / w_slow, uniform: among unmapped clutter the
strict score makes a right cloud doubtful (``uncertain``), and there guided look-alikes took
its weight within seconds and spread it over metres (``lost``, for good: missions 4, 99, 161).

A kidnap is found by comparison, not by a threshold on the score: a small second filter of
scout poses around the estimate (:mod:`core.localization.scouts`) runs a CUSUM test of its
evidence against the cloud's; when a place nearby explains the readings decisively better,
the robot is ``lost`` (the navigator stops) and the cloud is drawn again on that place (on
every place the scouts hold when look-alikes tie). In the first metres after a set pose, near
scouts that keep explaining the readings better than the cloud draw it onto them instead (a
rough start pose's cloud that settled on a look-alike beside the truth); later the same test
draws the cloud on them and makes a ``localized`` filter ``uncertain``: the place beside the
estimate may be a look-alike beside a carried robot's stale estimate. The scouts draw from
their own random stream, so a filter they never alarm makes the same estimates as one without
them. Their step of an update waits for :meth:`MonteCarloLocalizer.refine`, which the
console's loop calls once the tick's command is out and its telemetry queued (the scouts are
about half of an update's cost in ``bench/localization_speed.py``); a cloud they draw again
moves the reported pose from the next report on.

Each update weighs the cloud with the readings of the last few SIPs, each placed where the
odometry says the robot stood then (16 sonars a SIP, several SIPs per 0.2 m of travel: more
independent range noise averaged for the same motion). A report that says the motors stalled
(the robot pushes against something: the encoders count, the robot does not move) moves each
particle by a random fraction of that step, from nothing to all of it.

The pose handed to the navigator is ``map_from_odom ⊕ odometry`` (REP 105): the filter's
mean defines the frame it should be, and the reported frame moves toward it by at most a few
centimetres and a degree per report, so the controller never sees a kick; a large
correction (a relocalization, an operator's set pose) is taken at once.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter
from core.geometry import Pose, angle_diff, wrap_angles
from core.localization.base import Covariance, PoseEstimate, PoseSpread, diagonal_covariance
from core.localization.cloud import (
    FreeCellSampler,
    effective_sample_size,
    gaussian_cloud,
    log_sum_exp,
    low_variance_indices,
    main_mode,
    normalized,
    weighted_covariance,
    weighted_mean,
)
from core.localization.mcl_options import MCLOptions
from core.localization.motion import (
    OdometryStep,
    apply_odometry_motion,
    sample_odometry_motion,
)
from core.localization.scouts import ScoutSet
from core.localization.settle import SetPosePrior
from core.localization.sonar_model import (
    BeamScores,
    SonarLikelihoodField,
    beams_from_ranges,
)
from core.localization.status import ModeSpread, StatusTracker
from core.maps.grid import OccupancyGrid
from core.messages import Observation
from core.robot import RobotModel


class _ScoutStep(NamedTuple):
    """What the scouts' step of one sensor update needs (see :meth:`MonteCarloLocalizer.refine`).

    ``evidence``: the log of the cloud's predictive likelihood of the readings and the share
    of its echoes that are short (something the map lacks, in front of it); ``travel_m``: the
    update's odometric travel from ``ref`` to ``odom``."""

    ref: Pose
    odom: Pose
    beams: NDArray[np.float64]
    sets: int
    evidence: tuple[float, float]
    travel_m: float


class MonteCarloLocalizer:
    """The ``mcl`` localizer: a particle filter over the map with the sonar ring.

    Deterministic for ``seed``. Reads only the observations (odometric pose, sonar ranges).

    Args:
        grid: the map to localize on (its distance field is computed here, once).
        model: the robot (its sonar poses; its radius keeps injected particles off the walls).
        initial_pose: the robot's map pose at its first report; the cloud starts around it
            with ``options.initial_spread``.
        options: filter settings.
        seed: seed of every random draw.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        model: RobotModel,
        initial_pose: Pose = Pose(),
        options: MCLOptions | None = None,
        seed: int = 0,
    ) -> None:
        self.grid = grid
        self.model = model
        self.options = options or MCLOptions()
        o = self.options
        if not model.sonar_poses:
            raise InvalidParameter(
                f"robot model {model.name!r} has no sonar poses: MCL needs them (use 'odometry')"
            )
        self._rng = np.random.default_rng(seed)
        self._field = SonarLikelihoodField(grid, o.sonar)
        self._free = FreeCellSampler(grid, clearance_m=model.radius_m)
        rings = (model.sonar_poses, model.front_sonar_poses)
        self._rings = {len(p): np.array(p, dtype=np.float64).reshape(-1, 3) for p in rings}
        self._tracker = StatusTracker(o.status)
        self._scouts = ScoutSet(self._free, o.scouts)
        # the scouts draw from their own stream: until they find a kidnap, the cloud's draws
        # (so its estimates) are those of a filter without them
        self._scout_rng = np.random.default_rng([seed, 1])
        self._odom_ref: Pose | None = None  # odometric pose of the cloud; None: no report yet
        self._odom = Pose()
        #: (odometric pose, ranges) of the SIPs since the last update, newest last
        self._readings: list[tuple[Pose, tuple[float, ...]]] = []
        self._t_s = 0.0
        self._last_update_t_s = -math.inf
        self._score = math.nan
        #: sensor updates made so far (each weighed the cloud against one set of ranges)
        self.updates = 0
        self._scouting: _ScoutStep | None = None  # the scouts' step that refine() makes
        self._cloud: NDArray[np.float64]  # (N, 3) at the odometric pose _odom_ref; set_pose
        self._weights: NDArray[np.float64]
        self._set: SetPosePrior  # the set pose, made by set_pose
        self.set_pose(initial_pose, o.initial_spread)

    # -- the Localizer protocol ------------------------------------------------------------

    @property
    def estimate(self) -> PoseEstimate:
        """The belief after the latest report or set pose."""
        return self._estimate

    def locate(self, obs: Observation) -> Observation:
        """Predict with the odometry, update with the sonars once moved enough, report (the
        kidnap test of an update waits for :meth:`refine`, or runs first at the next report)."""
        self.refine()
        self._t_s = obs.t_s
        first = self._odom_ref is None
        if first:  # the first report anchors the cloud's odometric frame
            self._odom_ref = obs.pose
            self._set = self._set.anchored(obs.pose)
        elif obs.stalled:
            self._predict_stalled(obs.pose)
        if obs.sonar_ranges_m:
            self._readings.append((obs.pose, obs.sonar_ranges_m))
            del self._readings[: -self.options.readings_per_update]
        if not first and (self._moved_enough(obs.pose) or self._due(obs)):
            self._last_update_t_s = obs.t_s
            self._update(obs)
        self._odom = obs.pose
        target = self.mean_pose.compose(obs.pose.inverse())
        self._frame = target if first else self._approach(target, obs.pose)
        self._estimate = self._make_estimate()
        return replace(obs, pose=self._estimate.pose)

    def refine(self) -> None:
        """The scouts' step of the latest sensor update (their kidnap and near tests), off the
        path from report to command. Unless a test fires it draws only from the scouts' own
        stream and changes nothing of the cloud; when one fires the cloud is drawn again (the
        filter's stream), the verdict and the estimate's covariance change at once, and the
        reported pose follows from the next report on."""
        step, self._scouting = self._scouting, None
        if step is not None:
            self._cloud, self._weights = self._scout(step, self._cloud, self._weights)
            self._estimate = self._make_estimate()  # the same pose; the verdict, if it changed

    def set_pose(self, pose: Pose, spread: PoseSpread | None = None) -> None:
        """Start the cloud again as a Gaussian around ``pose`` (the report jumps there)."""
        o = self.options
        self._scouting = None
        s = spread or PoseSpread()
        n = o.particle_count
        self._cloud = gaussian_cloud(pose, s.xy_m, s.theta_rad, n, self._rng)
        self._weights = np.full(n, 1.0 / n)
        if self._odom_ref is not None:
            self._odom_ref = self._odom
        self._readings = []
        self._mean_ref = pose.wrapped()
        self._cov = diagonal_covariance(s.xy_m, s.theta_rad)
        self._w_slow = self._w_fast = 0.0
        st = o.status
        tight = s.xy_m <= st.enter_std_xy_m and s.theta_rad <= st.enter_std_theta_rad
        self._tracker.reset("localized" if tight else "uncertain")
        self._scouts.reset()
        self._score = math.nan
        #: odometric travel since this set pose (the near scouts redraw the cloud freely only
        #: while it is short: see :meth:`_scout`)
        self._settle_travel_m = 0.0
        #: the near test's sum has not yet been started again after the settling metres
        self._settling_near = True
        #: the set pose and the odometric pose it was set at (``None``: the first report's)
        at = self._odom if self._odom_ref is not None else None
        self._set = SetPosePrior(pose.wrapped(), s, at)
        self._frame = self._mean_ref.compose(self._odom.inverse())
        self._estimate = self._make_estimate()

    def particles(self, max_count: int = 200) -> NDArray[np.float64]:
        """Up to ``max_count`` of the particles (evenly picked), moved to the latest report."""
        cloud = self._cloud_now()
        n = cloud.shape[0]
        if max_count <= 0:
            return np.zeros((0, 3))
        if n <= max_count:
            return cloud
        return cloud[np.linspace(0, n - 1, max_count).astype(np.intp)]

    # -- beyond the protocol -----------------------------------------------------------------

    @property
    def mean_pose(self) -> Pose:
        """The filter's own mean now (the reported pose follows it smoothly)."""
        if self._odom_ref is None:
            return self._mean_ref
        return self._mean_ref.carried(self._odom_ref, self._odom)

    def _cloud_now(self) -> NDArray[np.float64]:
        if self._odom_ref is None:
            return self._cloud.copy()
        return apply_odometry_motion(self._cloud, self._odom_ref, self._odom)

    def _due(self, obs: Observation) -> bool:
        """A lost robot (stopped) or a stalled one (pushing, its odometry creeping) is not
        moving: update it now and then all the same, so the sonars can place it."""
        o, since_s = self.options, obs.t_s - self._last_update_t_s
        lost = self._tracker.status == "lost" and since_s >= o.lost_update_period_s
        return lost or (obs.stalled and since_s >= o.stalled_update_period_s)

    def _moved_enough(self, odom: Pose) -> bool:
        ref = self._odom_ref
        assert ref is not None
        o = self.options
        moved = math.hypot(odom.x - ref.x, odom.y - ref.y) >= o.update_min_d_m
        return moved or abs(angle_diff(odom.theta, ref.theta)) >= o.update_min_a_rad

    def _beams(self, ranges_m: tuple[float, ...]) -> NDArray[np.float64]:
        ring = self._rings.get(len(ranges_m))
        if ring is None:
            raise InvalidParameter(
                f"{len(ranges_m)} sonar ranges, but robot model {self.model.name!r} has "
                f"{len(self.model.sonar_poses)} sonars ({len(self.model.front_sonar_poses)} "
                "in front): give the localizer the model the robot was configured with"
            )
        return beams_from_ranges(ring, ranges_m)

    def _stacked_beams(self, now: Pose) -> NDArray[np.float64] | None:
        """The buffered SIPs' beams, each transducer placed in the robot frame at ``now``."""
        if not self._readings:
            return None
        blocks = []
        for odom, ranges in self._readings:
            beams = self._beams(ranges)
            rel = odom.relative_to(now)  # where the robot stood then, seen from now
            c, s = math.cos(rel.theta), math.sin(rel.theta)
            x, y = beams[:, 0].copy(), beams[:, 1].copy()
            beams[:, 0] = rel.x + c * x - s * y
            beams[:, 1] = rel.y + s * x + c * y
            beams[:, 2] += rel.theta
            blocks.append(beams)
        return np.concatenate(blocks)

    def _predict_stalled(self, odom: Pose) -> None:
        """A stalled report: the pending step with noise, then a random share of this one."""
        ref = self._odom_ref
        assert ref is not None
        cloud = sample_odometry_motion(self._cloud, ref, self._odom, self.options.motion, self._rng)
        step = OdometryStep.between(self._odom, odom)
        share = self._rng.random(cloud.shape[0])
        heading = cloud[:, 2] + share * step.rot1_rad
        cloud[:, 0] += share * step.trans_m * np.cos(heading)
        cloud[:, 1] += share * step.trans_m * np.sin(heading)
        cloud[:, 2] = wrap_angles(heading + share * step.rot2_rad)
        self._cloud, self._odom_ref = cloud, odom
        self._readings = []  # their poses were placed with the odometry that did not happen
        self._summarize(cloud, self._weights)

    def _update(self, obs: Observation) -> None:
        """Move the cloud by the noisy step, weigh it by the sonars, resample or inject."""
        o = self.options
        ref = self._odom_ref
        assert ref is not None
        cloud = sample_odometry_motion(self._cloud, ref, obs.pose, o.motion, self._rng)
        travel_m = math.hypot(obs.pose.x - ref.x, obs.pose.y - ref.y)
        self._settle_travel_m += travel_m
        self._odom_ref = obs.pose
        weights = self._weights
        beams = self._stacked_beams(obs.pose)
        sets = len(self._readings)
        self._readings = []
        inject, strict, predictive, short = 0.0, math.nan, 0.0, 0.0
        searching = self._tracker.searching  # as the previous update left the verdict
        if beams is not None:
            self.updates += 1
            scores = self._field.score(cloud, beams)
            log_w = self._log_weights(scores, sets)
            predictive = log_sum_exp(np.log(np.maximum(weights, 1e-300)) + log_w)
            short = float(np.dot(weights, scores.short)) / max(scores.echo_count, 1)
            # the average judged beam's likelihood: short (unmapped-obstacle) echoes left out,
            # or every pallet beside the route would look like a kidnap to the recovery
            w_avg = float(np.dot(weights, scores.judged_beam_likelihood()))
            inject = self._recovery(w_avg)
            if self._tracker.status == "localized":
                inject = 0.0  # a kidnap shows in the scouts and the strict score, not here
            if searching:
                inject = max(inject, o.suspect_inject_frac)
            weights = normalized(np.log(np.maximum(weights, 1e-300)) + log_w)
            agreement = scores.agreement(weights)
            if not math.isnan(agreement):
                self._score = agreement
            if scores.echo_count:
                strict = float(np.dot(weights, scores.explained)) / scores.echo_count
        std_xy, std_th, mode = self._summarize(cloud, weights)
        if beams is not None and not math.isnan(self._score):
            self._tracker.update(std_xy, std_th, self._score, travel_m, mode, strict)
        if beams is not None and o.scouts.count:
            self._scouting = _ScoutStep(ref, obs.pose, beams, sets, (predictive, short), travel_m)
        n = cloud.shape[0]
        if inject > 0.0 or effective_sample_size(weights) < o.resample_ess_frac * n:
            cloud = cloud[low_variance_indices(weights, self._rng)]
            weights = np.full(n, 1.0 / n)
            k = int(self._rng.binomial(n, inject)) if inject > 0.0 else 0
            if k:
                slots = self._rng.choice(n, k, replace=False)
                guided = beams if searching else None
                cloud[slots] = self._guided_poses(k, guided)
        self._cloud, self._weights = cloud, weights

    def _log_weights(self, scores: BeamScores, sets: int) -> NDArray[np.float64]:
        """Each pose's tempered log-likelihood of the readings of ``sets`` SIPs."""
        o = self.options
        log_w = (o.beam_exponent / sets**o.readings_exponent) * scores.log_likelihood
        return log_w + np.where(scores.inside_obstacle, o.inside_log_penalty, 0.0)

    def _scout(
        self, step: _ScoutStep, cloud: NDArray[np.float64], weights: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Move and weigh the scouts, test them against the estimate (the cloud returned): on a
        kidnap the robot is ``lost`` and the cloud is drawn again around the winning scouts;
        when the near scouts explain the readings better, the cloud is drawn on them (in the
        settling metres) or the filter is doubted (later)."""
        ref, odom, beams, sets, evidence, travel_m = step
        sc, o = self._scouts, self.options
        rng = self._scout_rng
        moved = sample_odometry_motion(sc.poses, ref, odom, o.motion, rng)
        poses = np.concatenate([moved, sc.fresh(self._mean_ref, rng)])
        near_moved = sample_odometry_motion(sc.near_poses, ref, odom, o.motion, rng)
        near = np.concatenate([near_moved, sc.fresh_near(self._mean_ref, rng)])
        log_w = self._log_weights(self._field.score(np.concatenate([poses, near]), beams), sets)
        n_far = poses.shape[0]
        sc.near_update(near, log_w[n_far:], near_moved.shape[0], self._mean_ref, rng)
        settling = self._settle_travel_m <= o.settle_travel_m
        if self._settling_near and not settling:
            sc.restart_near()  # the settling metres have ended: the later test sums what follows
            self._settling_near = False
        count_near = settling or travel_m >= o.doubt_min_travel_m
        verdict = sc.update(
            poses, log_w[:n_far], moved.shape[0], self._mean_ref, evidence, rng, count_near
        )
        if verdict.near_fix and settling and sc.near_poses.shape[0]:
            x, y = sc.near_poses[:, :2].mean(axis=0)  # within the set pose's gate only
            if self._set.admits(float(x), float(y), odom, o.settle_gate_m, self._settle_travel_m):
                return self._redraw_near(cloud, weights)
        elif verdict.near_fix and not settling and self._tracker.status == "localized":
            # later in a drive the place beside the estimate may be a look-alike beside a
            # carried robot's stale estimate: drawn on it, but no longer sure
            self._tracker.declare_doubt()
            if sc.near_poses.shape[0]:
                return self._redraw_near(cloud, weights)
        if not verdict.kidnapped:
            return cloud, weights
        self._tracker.declare_kidnap()
        self._settle_travel_m = math.inf  # carried: the set pose no longer says where it is
        n = cloud.shape[0]
        # ambiguous (look-alike places tie): every place the scouts hold, so that no mode
        # holds the weight the streak asks for; else the heaviest place
        places = sc.poses if verdict.ambiguous else verdict.winners
        picks = places[self._rng.integers(0, places.shape[0], n)]
        s = o.initial_spread
        cloud = picks + self._rng.normal(size=(n, 3)) * np.array([s.xy_m, s.xy_m, s.theta_rad])
        cloud[:, 2] = wrap_angles(cloud[:, 2])
        weights = np.full(n, 1.0 / n)
        sc.reset()
        self._summarize(cloud, weights)
        return cloud, weights

    def _redraw_near(
        self, cloud: NDArray[np.float64], weights: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The cloud resampled, ``near_share`` of it then drawn on the near scouts (roughened
        as they are); the estimate follows (see :mod:`core.localization.scouts`)."""
        o = self.options.scouts
        n = cloud.shape[0]
        cloud = cloud[low_variance_indices(weights, self._rng)]
        k = round(o.near_share * n)
        if k:
            slots = self._rng.choice(n, k, replace=False)
            near = self._scouts.near_poses
            picks = near[self._rng.integers(0, near.shape[0], k)]
            spread = np.array([o.jitter_m, o.jitter_m, o.jitter_rad])
            cloud[slots] = picks + self._rng.normal(size=(k, 3)) * spread
            cloud[:, 2] = wrap_angles(cloud[:, 2])
        weights = np.full(n, 1.0 / n)
        self._summarize(cloud, weights)
        return cloud, weights

    def _summarize(
        self, cloud: NDArray[np.float64], weights: NDArray[np.float64]
    ) -> tuple[float, float, ModeSpread]:
        """Set the estimate from the cloud's main mode; the whole cloud's σ (m, rad) and the mode.

        The mean is the main mode's (as AMCL reports its heaviest cluster): the few uniform
        particles that recovery injects into a placed robot's cloud must not pull it. The
        covariance is the mode's when the mode holds ``relocalize_mode_mass`` of the weight
        (it then stands for the cloud, as in the verdict), else the whole cloud's.
        """
        near = main_mode(cloud, weights, self.options.mode_radius_m)
        mass = float(weights[near].sum())
        w = weights[near] / mass if mass > 0.0 else np.full(int(near.sum()), 1.0 / near.sum())
        self._mean_ref = weighted_mean(cloud[near], w)
        mode_cov = weighted_covariance(cloud[near], w, self._mean_ref)
        whole_mean = weighted_mean(cloud, weights)
        whole_cov = weighted_covariance(cloud, weights, whole_mean)
        stands = mass >= self.options.status.relocalize_mode_mass
        self._cov = mode_cov if stands else whole_cov
        mode_xy, mode_th = _spread(mode_cov)
        std_xy, std_th = _spread(whole_cov)
        offset_m = math.hypot(whole_mean.x - self._mean_ref.x, whole_mean.y - self._mean_ref.y)
        return std_xy, std_th, ModeSpread(mass, mode_xy, mode_th, offset_m)

    def _guided_poses(self, count: int, beams: NDArray[np.float64] | None) -> NDArray[np.float64]:
        """``count`` random free poses, each the best of ``inject_candidates`` by the beams."""
        m = self.options.inject_candidates
        if beams is None or m == 1:
            return self._free.sample(count, self._rng)
        candidates = self._free.sample(count * m, self._rng)
        scores = self._field.score(candidates, beams)
        log_w = np.where(scores.inside_obstacle, -np.inf, scores.log_likelihood)
        best = np.argmax(log_w.reshape(count, m), axis=1)
        return candidates.reshape(count, m, 3)[np.arange(count), best]

    def _recovery(self, w_avg: float) -> float:
        """Update w_slow and w_fast; the fraction of the cloud to replace by random poses."""
        o = self.options
        if self._w_slow == 0.0:
            self._w_slow = self._w_fast = w_avg
        else:
            self._w_slow += o.alpha_slow * (w_avg - self._w_slow)
            self._w_fast += o.alpha_fast * (w_avg - self._w_fast)
        if self._w_slow <= 0.0:
            return 0.0
        return min(o.max_inject_frac, max(0.0, 1.0 - self._w_fast / self._w_slow))

    def _approach(self, target: Pose, odom: Pose) -> Pose:
        """The reported frame moved toward ``target`` by at most one step (or onto it)."""
        o = self.options
        now = self._frame.compose(odom)
        goal = target.compose(odom)
        dx, dy = goal.x - now.x, goal.y - now.y
        dth = angle_diff(goal.theta, now.theta)
        dist = math.hypot(dx, dy)
        if dist > o.frame_jump_m or abs(dth) > o.frame_jump_rad:
            return target
        scale = 1.0 if dist <= o.frame_step_m else o.frame_step_m / dist
        turn = max(-o.frame_step_rad, min(o.frame_step_rad, dth))
        moved = Pose(now.x + scale * dx, now.y + scale * dy, now.theta + turn).wrapped()
        return moved.compose(odom.inverse())

    def _make_estimate(self) -> PoseEstimate:
        pose = self._frame.compose(self._odom)
        return PoseEstimate(
            self._t_s, pose, self._cov, self._tracker.status, self._score, self._frame
        )


def _spread(cov: Covariance) -> tuple[float, float]:
    """The larger position σ (m) and the heading σ (rad) of a covariance."""
    c = np.array(cov)
    std_xy = math.sqrt(max(0.0, float(np.linalg.eigvalsh(c[:2, :2])[-1])))
    return std_xy, math.sqrt(max(0.0, float(c[2, 2])))
