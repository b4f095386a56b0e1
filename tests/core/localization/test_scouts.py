"""The scouts' sequential test: a carried robot is flagged within a few updates, unmapped
boxes beside it flag nothing, and look-alike places that tie stay ambiguous (and lost)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.geometry import Pose
from core.localization import MonteCarloLocalizer
from core.localization.cloud import FreeCellSampler
from core.localization.scouts import ScoutOptions, ScoutSet, ScoutVerdict
from core.localization.status import StatusOptions, StatusTracker
from core.maps.grid import OccupancyGrid
from core.messages import Observation
from core.robot import P3DX
from tests.core.localization.driving import (
    WAREHOUSE_LOOP,
    WAREHOUSE_START,
    drive,
    load,
    warehouse_with_boxes,
)

ESTIMATE = Pose(2.0, 2.0, 0.0)


def _scouts(options: ScoutOptions | None = None) -> ScoutSet:
    occ = np.zeros((100, 100), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return ScoutSet(FreeCellSampler(OccupancyGrid.from_array(occ, 0.1)), options)


def _cluster(x_m: float, y_m: float, count: int = 40) -> np.ndarray:
    rng = np.random.default_rng(int(10 * x_m + y_m))
    return np.column_stack(
        [x_m + 0.1 * rng.standard_normal(count), y_m + 0.1 * rng.standard_normal(count),
         0.05 * rng.standard_normal(count)]
    )  # fmt: skip


def _feed(
    scouts: ScoutSet, poses: np.ndarray, log_lik: np.ndarray, estimate_ll: float, n: int
) -> list[ScoutVerdict]:
    rng = np.random.default_rng(0)
    return [scouts.update(poses, log_lik, 0, ESTIMATE, (estimate_ll, 0.0), rng) for _ in range(n)]


def test_a_far_place_that_explains_the_readings_better_is_a_kidnap_at_the_threshold() -> None:
    # each update: the place scores -2.5, the estimate -11 (the warehouse after a 3 m carry:
    # about -3 and -11), so the sum gains 8.5 - drift 3 = 5.5 an update: 11.0 after two,
    # 16.5 after three, 22.0 after four, the first at or over the threshold of 20
    place = _cluster(5.0, 5.0)
    verdicts = _feed(_scouts(), place, np.full(len(place), -2.5), -11.0, 4)
    assert [v.kidnapped for v in verdicts] == [False, False, False, True]
    assert verdicts[-1].cusum == pytest.approx(22.0)
    assert not verdicts[-1].ambiguous
    winners = verdicts[-1].winners
    assert np.hypot(winners[:, 0].mean() - 5.0, winners[:, 1].mean() - 5.0) <= 0.1


def test_places_that_tie_with_the_estimate_never_add_up() -> None:
    # a look-alike that explains the readings as well as the estimate (and, every fourth
    # update, 2 units better): the drift of 3 keeps the sum at 0
    place = _cluster(5.0, 5.0)
    scouts = _scouts()
    rng = np.random.default_rng(0)
    for k in range(200):
        ll = -3.0 + (2.0 if k % 4 == 0 else 0.0)
        v = scouts.update(place, np.full(len(place), ll), 0, ESTIMATE, (-3.0, 0.0), rng)
        assert not v.kidnapped
    assert scouts.cusum == 0.0


def test_a_slow_creep_of_evidence_never_sums_to_a_kidnap() -> None:
    # a far place 3.5 units better each update (0.5 over the drift), for 60 updates: mission
    # seed 75's clutter. Page's unbounded sum would reach 20 at the 40th update; over the
    # window of 10 the sum stays at 10 x 0.5 = 5
    place = _cluster(5.0, 5.0)
    verdicts = _feed(_scouts(), place, np.full(len(place), -3.5), -7.0, 60)
    assert not any(v.kidnapped for v in verdicts)
    assert verdicts[-1].cusum == pytest.approx(ScoutOptions().window * 0.5)
    unbounded = _feed(_scouts(ScoutOptions(window=1000)), place, np.full(len(place), -3.5),
                      -7.0, 60)  # fmt: skip
    assert [v.kidnapped for v in unbounded].index(True) == 39


def test_the_window_forgets_old_gains_but_keeps_a_fresh_run() -> None:
    # three gains of 5.5, then three losses of 3 (a tie less the drift): the sum is the best
    # suffix of the last 3 steps, 0 at least (Page's unbounded sum: 13.5, 10.5, 7.5)
    place = _cluster(5.0, 5.0)
    scouts = _scouts(ScoutOptions(window=3, threshold=1000.0))
    rng = np.random.default_rng(0)
    sums = []
    for ll in (-2.5, -2.5, -2.5, -11.0, -11.0, -11.0):  # steps +5.5 x 3, then -3 x 3
        sums.append(scouts.update(place, np.full(len(place), ll), 0, ESTIMATE, (-11.0, 0.0),
                                  rng).cusum)  # fmt: skip
    assert sums == pytest.approx([5.5, 11.0, 16.5, 8.0, 0.0, 0.0])


def _near_feed(
    scouts: ScoutSet,
    near_ll: float,
    cloud_ll: float,
    n: int,
    short: float = 0.0,
    counted: list[bool] | None = None,
) -> list[ScoutVerdict]:
    """``n`` updates in which the near scouts score ``near_ll``, far ones -20, the cloud
    ``cloud_ll``; ``counted[k]``: whether update k counts in the near test (default all)."""
    beside, far = _cluster(ESTIMATE.x + 0.4, ESTIMATE.y), _cluster(5.0, 5.0)
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        scouts.near_update(beside, np.full(len(beside), near_ll), 0, ESTIMATE, rng)
        count = True if counted is None else counted[k]
        out.append(scouts.update(far, np.full(len(far), -20.0), 0, ESTIMATE,
                                 (cloud_ll, short), rng, count))  # fmt: skip
    return out


def test_near_scouts_that_explain_the_readings_better_ask_for_a_redraw() -> None:
    # 3 units better than the cloud each update: the sum gains 3 - drift 1 = 2, and reaches
    # the threshold of 10 at the fifth update; then it starts again
    verdicts = _near_feed(_scouts(), -3.0, -6.0, 10)
    assert [v.near_fix for v in verdicts] == [False] * 4 + [True] + [False] * 4 + [True]
    assert not any(v.kidnapped for v in verdicts)


def test_updates_that_do_not_count_neither_add_to_the_near_sum_nor_restart_it() -> None:
    # as above (+2 per counted update, 10 to fire), with five uncounted updates (turning on
    # the spot) after the fourth: they do not fire, and the fifth counted update still does
    counted = [True] * 4 + [False] * 5 + [True]
    verdicts = _near_feed(_scouts(), -3.0, -6.0, 10, counted=counted)
    assert [v.near_fix for v in verdicts] == [False] * 9 + [True]


def test_a_restarted_near_test_sums_only_what_follows() -> None:
    # where the settling metres end the sum starts again: four updates (+8) before the
    # restart do not count toward the five that fire after it
    scouts = _scouts()
    before = _near_feed(scouts, -3.0, -6.0, 4)
    scouts.restart_near()
    after = _near_feed(scouts, -3.0, -6.0, 5)
    assert [v.near_fix for v in before + after] == [False] * 8 + [True]


def test_near_scouts_that_tie_with_the_cloud_or_a_crowd_ask_for_nothing() -> None:
    assert not any(v.near_fix for v in _near_feed(_scouts(), -4.0, -4.5, 50))
    crowded = _near_feed(_scouts(), -3.0, -6.0, 50, short=0.6)  # over max_short_share
    assert not any(v.near_fix for v in crowded)


def test_scouts_near_the_estimate_are_no_evidence_against_it() -> None:
    near = _cluster(ESTIMATE.x + 0.3, ESTIMATE.y)  # within far_m, same heading
    verdicts = _feed(_scouts(), near, np.full(len(near), -1.0), -11.0, 10)
    assert not any(v.kidnapped for v in verdicts)


def test_a_place_beside_the_estimate_that_explains_the_readings_is_no_kidnap() -> None:
    # the cloud sits 0.3 m off along an aisle (-11 against -2.5 at a look-alike 3 m on); the
    # near scouts beside it explain the readings as well as the look-alike does, so the far
    # place's evidence is a tie, not a kidnap (without them: the first test, a kidnap)
    far, beside = _cluster(5.0, 2.0), _cluster(ESTIMATE.x + 0.3, ESTIMATE.y)
    scouts = _scouts()
    rng = np.random.default_rng(0)
    for _ in range(10):
        nearby = scouts.near_update(beside, np.full(len(beside), -2.5), 0, ESTIMATE, rng)
        assert nearby == pytest.approx(-2.5)  # the uniform-prior average of equal scores
        v = scouts.update(far, np.full(len(far), -2.5), 0, ESTIMATE, (-11.0, 0.0), rng)
        assert not v.kidnapped
    assert scouts.cusum == 0.0
    o = ScoutOptions()  # kept for the next update: all but the fresh share
    assert scouts.near_poses.shape == (round((1 - o.fresh_frac) * o.near_count), 3)


def test_near_scouts_count_only_within_the_near_region() -> None:
    # near scouts that drifted farther than far_m (or turned by more than far_rad) are the far
    # scouts' business: with none inside, the estimate's side is the cloud's alone
    scouts = _scouts()
    rng = np.random.default_rng(0)
    away = _cluster(ESTIMATE.x + 1.5, ESTIMATE.y)
    turned = _cluster(ESTIMATE.x, ESTIMATE.y)
    turned[:, 2] += math.radians(45.0)
    for poses in (away, turned):
        assert scouts.near_update(poses, np.full(len(poses), -1.0), 0, ESTIMATE, rng) == -math.inf
    far = _cluster(5.0, 5.0)
    verdicts = _feed(scouts, far, np.full(len(far), -2.5), -11.0, 4)
    assert verdicts[-1].kidnapped  # as with no near scouts at all


def test_two_distinct_places_that_tie_are_ambiguous() -> None:
    poses = np.concatenate([_cluster(5.0, 5.0), _cluster(8.0, 5.0)])
    verdicts = _feed(_scouts(), poses, np.full(len(poses), -3.0), -11.0, 4)
    assert verdicts[-1].kidnapped and verdicts[-1].ambiguous


def test_a_lost_verdict_after_a_kidnap_holds_until_the_streak() -> None:
    # a tight, well-scoring cloud right after the reseed (the look-alike case) stays lost;
    # only the relocalization streak (25 updates over 6 m) ends it
    options = StatusOptions()
    tracker = StatusTracker(options, status="localized")
    tracker.declare_kidnap()
    tight = (0.05, math.radians(2.0))
    standing = [tracker.update(*tight, 0.95, 0.0, strict_score=0.95) for _ in range(40)]
    assert set(standing) == {"lost"}
    step_m = options.relocalize_travel_m / options.relocalize_updates
    driving = [tracker.update(*tight, 0.95, step_m, strict_score=0.95) for _ in range(25)]
    assert driving[:24] == ["lost"] * 24 and driving[24] == "localized"


class _CountingLocalizer(MonteCarloLocalizer):
    """The MCL that remembers, per report, how many sensor updates it had made."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.updates_seen: list[int] = []

    def locate(self, obs: Observation) -> Observation:
        out = super().locate(obs)
        self.updates_seen.append(self.updates)
        return out


def test_a_carried_robot_leaves_localized_within_ten_seconds_and_is_then_found() -> None:
    grid, world = load("warehouse", with_world=True)
    mcl = _CountingLocalizer(grid, P3DX, WAREHOUSE_START, seed=0)
    kidnap = 600  # on the east aisle, heading north: carried 3 m further up it
    trace = drive(
        world, WAREHOUSE_START, WAREHOUSE_LOOP, mcl, kidnap + 700, kidnap_at=kidnap,
        kidnap_shift_m=(0.0, 3.0),
    )  # fmt: skip
    statuses = [e.status for e in trace.estimates]
    assert statuses[kidnap - 1] == "localized"
    left = next(i for i in range(kidnap, len(statuses)) if statuses[i] != "localized")
    lost = next(i for i in range(kidnap, len(statuses)) if statuses[i] == "lost")
    # measured: uncertain after 15 updates, 6.2 s (the strict score: from the stale estimate
    # echoes end behind walls); lost 6.9 s after the carry (the kidnap test), then on the
    # truth (0.11 m at 8 s) and localized again
    assert mcl.updates_seen[left] - mcl.updates_seen[kidnap - 1] <= 16
    assert left - kidnap <= 100  # within 10 s (0.1 s per report)
    assert lost - kidnap <= 100
    assert statuses[-300:] == ["localized"] * 300
    assert max(trace.errors_m()[-300:]) <= 0.3


def test_unmapped_boxes_beside_the_loop_flag_no_kidnap() -> None:
    grid, world = warehouse_with_boxes()
    mcl = MonteCarloLocalizer(grid, P3DX, WAREHOUSE_START, seed=0)
    trace = drive(world, WAREHOUSE_START, WAREHOUSE_LOOP, mcl, 1300)
    assert [e.status for e in trace.estimates].count("lost") == 0
    assert max(trace.errors_m()) <= 0.3


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("count", -1),
        ("near_count", -1),
        ("fresh_frac", 0.0),
        ("threshold", 0.0),
        ("drift", -1.0),
        ("window", 0),
        ("near_share", 1.5),
        ("near_threshold", 0.0),
        ("near_drift", -1.0),
        ("near_xy_m", -0.1),
    ],  # fmt: skip
)
def test_bad_scout_options_are_refused_with_the_option_named(option: str, value: float) -> None:
    with pytest.raises(InvalidParameter, match=option):
        ScoutOptions(**{option: value})  # type: ignore[arg-type]


def test_an_update_with_mostly_short_echoes_adds_nothing() -> None:
    # a crowd all around: the estimate calls the echoes short (no fault of its pose), while
    # some scout beside a rack explains them; such an update must not add to the sum
    place = _cluster(5.0, 5.0)
    scouts = _scouts()
    rng = np.random.default_rng(0)
    for _ in range(20):
        scouts.update(place, np.full(len(place), -2.5), 0, ESTIMATE, (-11.0, 0.9), rng)
    assert scouts.cusum == 0.0
