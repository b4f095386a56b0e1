"""Scout hypotheses: a sequential test of the estimate against the poses around it (kidnaps).

A kidnapped robot's cloud keeps a high lenient score (a pose metres off still explains many
echoes), so thresholds on the score either wait half a minute or call a robot among unmapped
boxes lost. What separates the two is a *comparison*: after a 3 m carry in the warehouse
shift the tempered log-likelihood of an update's readings is about -3 at the true pose and
-11 at the stale estimate, while an unmapped box lowers every hypothesis alike.

So a small second particle filter (the scouts) rides along over the free space within a few
metres of the estimate, at every heading but *away* from it (farther than ``far_m`` or
``far_rad``): moved by the same odometric steps, weighed by the same tempered sonar
likelihood, resampled with a share of fresh uniform poses at each update. Its predictive
likelihood of each update's readings (log Σ w·p) is the evidence for "the robot is somewhere
else nearby"; the main cloud's is the evidence for "it is where the estimate says". Their log
ratio feeds Page's CUSUM test for a change (S = max(0, S + ratio - drift)): a kidnap is a
change point. A look-alike place ties with the true one (a ratio about 0) and the drift keeps
ties from summing up; a carried robot gains several units an update.

The sum looks back over the last ``window`` counted updates only (the largest sum of the
newest increments within it): a carry is sudden, five or so units an update, and reaches the
threshold in four updates, while among unmapped clutter a place metres away can explain the
readings slightly better for a long time (measured in mission seed 75 of ``carga bench
missions``: about half a unit an update over 40 updates, the estimate 0.05-0.1 m from the
truth all along). An unbounded sum adds that up to a false kidnap; a window forgets it.

The estimate's side of the ratio is the better of the cloud's evidence and that of a few
*near* scouts (within ``far_m`` and ``far_rad`` of the estimate, a small filter of their own):
a cloud 0.2 m off along a rack aisle explains the readings worse than a look-alike a rack
further on, while the place beside it explains them as well as the truth does. Measured in
the 200-leg warehouse shift: without the near scouts such an offset summed up to a false
kidnap at leg 84 (the cloud was then drawn on the look-alike, and the robot was lost for good).
The test asks "is the robot somewhere else?", not "is the estimate exact?".

The near scouts run a second, shorter test of their own: when they explain the readings
better than the cloud does, update after update, the estimate is off by less than ``far_m``
(a cloud that settled on a look-alike a few decimetres away from a rough set pose) and, in the
first metres after a set pose (:attr:`core.localization.mcl_options.MCLOptions.settle_travel_m`),
the cloud is drawn again on them. Measured in ``carga bench missions``: from a 0.25 m / 15°
start spread the cloud of seed 161 settled 0.67 m off within two updates, where the map
explained the readings 2-3 units better than at the truth; once the robot drove, the truth
explained them 3 units better an update, but no particle was left there, only near scouts.
Later in a drive the same test (its sum started again) makes the verdict ``uncertain`` and
suspect besides the redraw: after a carry, a look-alike beside the stale estimate also
explains the readings better than the cloud (warehouse kidnap, seed 3: a plain redraw settled
there, 0.7 m from the stale estimate and 3 m from the truth, and the kidnap went unseen for
two minutes), while the far scouts, which compare themselves with the best place near the
estimate, find no better one: in the carries of ``carga bench shift --kidnap-at-s 60`` into a
look-alike aisle the near scouts explained an update's readings 6-8 units better than the
stale cloud, and the far scouts no better than the near ones. That later test leaves out the
updates turning on the spot, and its sum starts again where the settling metres end (see
:attr:`core.localization.mcl_options.MCLOptions.doubt_min_travel_m`).

When the kidnap test fires, the scouts' heaviest cluster is where the robot probably is; when
another distinct cluster holds a comparable share of their weight (look-alike aisles) the
verdict is *ambiguous*: the filter should stay lost rather than pick one.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter
from core.geometry import Pose, wrap_angles
from core.localization.cloud import (
    FreeCellSampler,
    log_sum_exp,
    low_variance_indices,
    main_mode,
    normalized,
)


@dataclass(frozen=True, slots=True)
class ScoutOptions:
    """How the scouts search and when their evidence is a kidnap (assumptions, tuned in the
    warehouse shift and the randomized missions of ``carga bench``).

    Args:
        count: scouts kept (0: no test).
        radius_m: scouts are drawn over the free cells within this of the estimate.
        fresh_frac: this share of the scouts is replaced by fresh uniform ones each update.
        far_m: scouts are kept farther than this from the estimate...
        far_rad: ...or turned by more than this from its heading.
        drift: Page's allowance: the per-update log ratio must beat this to add up.
        threshold: the CUSUM sum that is a kidnap (tempered log-likelihood units).
        cluster_m: the radius of a cluster of scouts (the winners).
        tie_mass: a second cluster farther than ``2 cluster_m`` from the first that holds
            at least this share of the first one's weight makes the verdict ambiguous.
        jitter_m: σ of the roughening added to resampled scouts (a lineage near the true
            pose climbs onto it; the odometry's noise over 0.2 m is a few millimetres).
        jitter_rad: the same for the heading.
        window: the sum's memory in counted updates (a creep slower than threshold / window
            an update never alarms).
        max_short_share: an update in which more than this share of the estimate's echoes
            are short (a crowd around the robot) adds nothing to the sum: the estimate finds
            no fault with a short echo, while some scout beside a wall always explains it.
        near_count: near scouts kept (0: the estimate's side is the cloud's alone).
        near_xy_m: σ of the fresh near scouts around the estimate (they stay within
            ``far_m`` and ``far_rad``; the rest of that region is the far scouts' mask).
        near_rad: the same for the heading.
        near_drift: the near test's allowance per update (its sum is windowed as the other).
        near_threshold: the near test's sum that fires it (the filter then redraws the cloud
            on the near scouts, or doubts its estimate: :meth:`update`'s ``near_fix``).
        near_share: the share of the cloud redrawn on them (the rest is the cloud resampled:
            where the near scouts are wrong, the next updates take it back). Half: in
            missions 401-1000 of ``carga bench missions`` a redraw fired in 20 of 600, and in
            about half of them the near scouts were the wrong place (a right cloud 0.07 m off
            was drawn 0.94 m along an aisle; seed 608); redrawing the whole cloud left nothing
            to take it back.
    """

    count: int = 250
    radius_m: float = 5.0
    fresh_frac: float = 0.3
    far_m: float = 1.0
    far_rad: float = math.radians(30.0)
    drift: float = 3.0
    threshold: float = 20.0
    window: int = 10
    cluster_m: float = 0.5
    tie_mass: float = 0.5
    jitter_m: float = 0.05
    jitter_rad: float = math.radians(3.0)
    max_short_share: float = 0.5
    near_count: int = 100
    near_xy_m: float = 0.3
    near_rad: float = math.radians(10.0)
    near_drift: float = 1.0
    near_threshold: float = 10.0
    near_share: float = 0.5

    def __post_init__(self) -> None:
        if self.window < 1:
            raise InvalidParameter(f"scout window must be ≥ 1 update; got {self.window}")
        for name in ("count", "near_count"):
            if getattr(self, name) < 0:
                raise InvalidParameter(f"scout {name} must be ≥ 0; got {getattr(self, name)}")
        if not 0.0 < self.fresh_frac <= 1.0:
            raise InvalidParameter(f"scout fresh_frac must be in (0, 1]; got {self.fresh_frac}")
        if not 0.0 <= self.near_share <= 1.0:
            raise InvalidParameter(f"scout near_share must be in [0, 1]; got {self.near_share}")
        for name in (
            "radius_m",
            "far_m",
            "far_rad",
            "threshold",
            "cluster_m",
            "tie_mass",
            "near_threshold",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameter(f"scout option {name} must be a number > 0; got {value}")
        if not 0.0 <= self.max_short_share <= 1.0:
            raise InvalidParameter(
                f"scout max_short_share must be in [0, 1]; got {self.max_short_share}"
            )
        for name in ("drift", "jitter_m", "jitter_rad", "near_xy_m", "near_rad", "near_drift"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InvalidParameter(f"scout option {name} must be a number ≥ 0; got {value}")


@dataclass(frozen=True, slots=True)
class ScoutVerdict:
    """What the test found after one update.

    Args:
        cusum: Page's sum after this update.
        kidnapped: the sum reached the threshold.
        ambiguous: another distinct cluster of scouts holds a comparable weight.
        winners: (K, 3) the scouts of the heaviest cluster (empty unless kidnapped).
        near_fix: the near test fired (not kidnapped): the near scouts explain the readings
            decisively better than the cloud.
    """

    cusum: float
    kidnapped: bool
    ambiguous: bool
    winners: NDArray[np.float64]
    near_fix: bool = False


class ScoutSet:
    """The scouts (a particle filter kept away from the estimate) and the CUSUM test.

    Args:
        sampler: draws free poses (its clearance keeps scouts off the walls).
        options: search and test settings.
    """

    def __init__(self, sampler: FreeCellSampler, options: ScoutOptions | None = None) -> None:
        self.options = options or ScoutOptions()
        self._sampler = sampler
        self.reset()

    def reset(self) -> None:
        """Forget every scout and the sum (after a set pose or a reseed: the test restarts)."""
        self.poses = np.zeros((0, 3))
        #: (M, 3) the near scouts kept (around the estimate, inside the far scouts' mask)
        self.near_poses = np.zeros((0, 3))
        #: log predictive likelihood of the near scouts at this update (until :meth:`update`)
        self.nearby = -math.inf
        #: Page's CUSUM of the per-update log ratio (scouts' evidence over the estimate's)
        self.cusum = 0.0
        #: the newest counted increments (ratio - drift), at most ``window`` of them
        self._steps: deque[float] = deque(maxlen=self.options.window)
        #: the near test's windowed sum (near scouts' evidence over the cloud's) and its steps
        self.near_cusum = 0.0
        self._near_steps: deque[float] = deque(maxlen=self.options.window)

    def restart_near(self) -> None:
        """Start the near test's sum again (keeping the scouts)."""
        self._near_steps.clear()
        self.near_cusum = 0.0

    def fresh(self, estimate: Pose, rng: np.random.Generator) -> NDArray[np.float64]:
        """The fresh uniform poses to add at this update (score them with the kept ones)."""
        o = self.options
        count = self._fresh_count(self.poses.shape[0], o.count)
        return self._sampler.sample_near((estimate.x, estimate.y), o.radius_m, count, rng)

    def fresh_near(self, estimate: Pose, rng: np.random.Generator) -> NDArray[np.float64]:
        """The fresh near scouts to add at this update: a Gaussian around the estimate."""
        o = self.options
        if o.near_count == 0:
            return np.zeros((0, 3))
        count = self._fresh_count(self.near_poses.shape[0], o.near_count)
        spread = np.array([o.near_xy_m, o.near_xy_m, o.near_rad])
        poses = (
            np.array([estimate.x, estimate.y, estimate.theta])
            + rng.normal(size=(count, 3)) * spread
        )
        poses[:, 2] = wrap_angles(poses[:, 2])
        return poses

    def near_update(
        self,
        poses: NDArray[np.float64],
        log_lik: NDArray[np.float64],
        kept: int,
        estimate: Pose,
        rng: np.random.Generator,
    ) -> float:
        """Fold one update into the near scouts (call it before :meth:`update`); the log of
        their predictive likelihood of the readings (``-inf`` when none is near the estimate),
        also kept in :attr:`nearby` for the update's test.

        Args:
            poses: (M, 3) the kept near scouts after this step's noisy odometry, then the fresh.
            log_lik: (M,) their tempered log-likelihoods of the readings.
            kept: how many of ``poses`` are kept near scouts.
            estimate: the filter's mean after the update.
            rng: the filter's random draws (the resampling).
        """
        near = self._near(poses, estimate)
        if poses.shape[0] == 0 or not near.any():
            self.near_poses = np.zeros((0, 3))
            self.nearby = -math.inf
            return self.nearby
        log_post = self._log_prior(poses.shape[0], kept) + np.where(near, log_lik, -np.inf)
        self.near_poses = self._resampled(poses, normalized(log_post), self.options.near_count, rng)
        self.nearby = log_sum_exp(log_post)
        return self.nearby

    def update(
        self,
        poses: NDArray[np.float64],
        log_lik: NDArray[np.float64],
        kept: int,
        estimate: Pose,
        evidence: tuple[float, float],
        rng: np.random.Generator,
        count_near: bool = True,
    ) -> ScoutVerdict:
        """Fold one update in and test.

        Args:
            poses: (S, 3) the kept scouts after this step's noisy odometry, then the fresh.
            log_lik: (S,) their tempered log-likelihoods of the readings.
            kept: how many of ``poses`` are kept scouts (the rest are fresh).
            estimate: the filter's mean after the update.
            evidence: log of the main cloud's predictive likelihood of the readings, and the
                share of its echoes that are short (an update with more than
                ``max_short_share`` short adds nothing to the sum). The near scouts'
                likelihood of this update (:meth:`near_update`) stands for the estimate
                instead when it is the higher.
            rng: the filter's random draws (the resampling).
            count_near: whether this update counts in the near test (``False``: it neither
                adds to the near sum nor starts it again, and the near test does not fire).
        """
        o = self.options
        nearby, self.nearby = self.nearby, -math.inf  # this update's; the next brings its own
        n = poses.shape[0]
        if n == 0:
            return ScoutVerdict(self.cusum, False, False, np.zeros((0, 3)))
        near = self._near(poses, estimate)
        log_post = self._log_prior(n, kept) + np.where(near, -np.inf, log_lik)
        if np.all(near):
            return ScoutVerdict(self.cusum, False, False, np.zeros((0, 3)))
        scouted = log_sum_exp(log_post)
        cloud_log_lik, short_share = evidence
        estimate_log_lik = max(cloud_log_lik, nearby)
        if short_share <= o.max_short_share:
            self.cusum = _windowed_sum(self._steps, scouted - estimate_log_lik - o.drift)
        weights = normalized(log_post)
        kidnapped = self.cusum >= o.threshold
        winners, ambiguous = np.zeros((0, 3)), False
        if kidnapped:
            winners, ambiguous = self._winners(poses, weights)
        near_fix = count_near and self._near_test(nearby, evidence) and not kidnapped
        self.poses = self._resampled(poses, weights, o.count, rng)
        return ScoutVerdict(self.cusum, kidnapped, ambiguous, winners, near_fix)

    def _near_test(self, nearby: float, evidence: tuple[float, float]) -> bool:
        """Whether the near scouts have explained the readings decisively better than the
        cloud over the last updates (the test then restarts); an update without near scouts,
        or a crowded one, starts it again."""
        o = self.options
        cloud_log_lik, short_share = evidence
        if nearby == -math.inf or short_share > o.max_short_share:
            self.restart_near()
            return False
        self.near_cusum = _windowed_sum(self._near_steps, nearby - cloud_log_lik - o.near_drift)
        if self.near_cusum < o.near_threshold:
            return False
        self.restart_near()
        return True

    def _fresh_count(self, have: int, total: int) -> int:
        """How many fresh scouts to add to ``have`` kept ones of a set of ``total``: up to
        ``total`` while it fills, then the fresh share (at least one)."""
        if have < total:
            return total - have
        return max(1, round(self.options.fresh_frac * total))

    def _log_prior(self, n: int, kept: int) -> NDArray[np.float64]:
        """log prior of ``n`` scouts, the first ``kept`` of them kept: the kept share
        1 - fresh_frac, the fresh ones the rest (uniform)."""
        fresh = n - kept
        share = fresh / n if kept else 1.0
        prior = np.where(np.arange(n) < kept, (1.0 - share) / max(kept, 1), share / max(fresh, 1))
        return np.asarray(np.log(prior), dtype=np.float64)

    def _near(self, poses: NDArray[np.float64], estimate: Pose) -> NDArray[np.bool_]:
        o = self.options
        dist = np.hypot(poses[:, 0] - estimate.x, poses[:, 1] - estimate.y)
        turn = np.abs(wrap_angles(poses[:, 2] - estimate.theta))
        return np.asarray((dist <= o.far_m) & (turn <= o.far_rad), dtype=np.bool_)

    def _winners(
        self, poses: NDArray[np.float64], weights: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], bool]:
        """The heaviest cluster's scouts, and whether another distinct one ties with it."""
        o = self.options
        first = main_mode(poses, weights, o.cluster_m)
        centre = poses[first, :2].mean(axis=0)
        away = np.hypot(poses[:, 0] - centre[0], poses[:, 1] - centre[1]) > 2.0 * o.cluster_m
        ambiguous = False
        if away.any() and weights[away].sum() > 0:
            second = main_mode(poses[away], weights[away], o.cluster_m)
            ambiguous = float(weights[away][second].sum()) >= o.tie_mass * float(
                weights[first].sum()
            )
        return poses[first].copy(), ambiguous

    def _resampled(
        self,
        poses: NDArray[np.float64],
        weights: NDArray[np.float64],
        total: int,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """The scouts kept for the next update (of ``total`` in all): drawn by weight,
        roughened, fresh ones left out (the next update adds its own)."""
        o = self.options
        count = total - max(1, round(o.fresh_frac * total))
        picks = low_variance_indices(weights, rng)
        picks = picks[np.linspace(0, picks.size - 1, count).astype(np.intp)]
        kept = poses[picks] + rng.normal(size=(count, 3)) * np.array(
            [o.jitter_m, o.jitter_m, o.jitter_rad]
        )
        kept[:, 2] = wrap_angles(kept[:, 2])
        return kept


def _windowed_sum(steps: deque[float], step: float) -> float:
    """Page's sum with ``step`` appended to ``steps`` (a bounded deque, the window): the
    largest sum of the newest increments (0 when every such sum is negative)."""
    steps.append(step)
    best = total = 0.0
    for x in reversed(steps):
        total += x
        best = max(best, total)
    return best
