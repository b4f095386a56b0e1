"""The verdict's kidnap check: a ``localized`` robot whose strict score stays low is not.

After a 3 m kidnap the lenient score (short echoes left out) stays at 0.6–0.95, since a pose
metres off still explains the echoes it does not find too short; only the strict score (every
echo counted) falls, to 0.25–0.57 in the warehouse, while beside unmapped boxes in normal
driving it dips below 0.55 for at most 1 update in a row (shift seeds 1 and 2, 20 legs each).
"""

from __future__ import annotations

import math

import pytest

from core.errors import InvalidParameter
from core.localization.status import StatusOptions, StatusTracker

TIGHT_XY_M = 0.05
TIGHT_THETA_RAD = math.radians(2.0)


def _localized(options: StatusOptions) -> StatusTracker:
    tracker = StatusTracker(options, status="localized")
    assert tracker.update(TIGHT_XY_M, TIGHT_THETA_RAD, 0.95, 0.2, strict_score=0.95) == "localized"
    return tracker


def _feed(tracker: StatusTracker, strict_scores: list[float]) -> list[str]:
    """The verdicts of updates with a high lenient score and the given strict ones."""
    return [
        tracker.update(TIGHT_XY_M, TIGHT_THETA_RAD, 0.9, 0.2, strict_score=s) for s in strict_scores
    ]


def test_a_low_strict_score_for_the_streak_ends_localized_and_makes_it_suspect() -> None:
    o = StatusOptions()
    tracker = _localized(o)
    low = o.kidnap_strict_score - 0.1
    verdicts = _feed(tracker, [low] * o.kidnap_after_updates)
    assert verdicts[:-1] == ["localized"] * (o.kidnap_after_updates - 1)
    assert verdicts[-1] == "uncertain"
    assert tracker.suspect
    # suspect: the tight cloud and high scores do not make it localized at the next update
    assert _feed(tracker, [0.95]) == ["uncertain"]


def test_one_good_update_breaks_the_streak_of_doubtful_ones() -> None:
    """Beside boxes the strict score dips for a few updates and recovers: still localized."""
    o = StatusOptions()
    tracker = _localized(o)
    low = o.kidnap_strict_score - 0.1
    pattern = [low] * (o.kidnap_after_updates - 1) + [o.kidnap_strict_score + 0.05]
    verdicts = _feed(tracker, pattern * 3)
    assert verdicts == ["localized"] * len(verdicts)
    assert not tracker.suspect


def test_updates_without_echoes_are_not_doubtful() -> None:
    o = StatusOptions()
    tracker = _localized(o)
    verdicts = _feed(tracker, [math.nan] * (2 * o.kidnap_after_updates))
    assert verdicts == ["localized"] * len(verdicts)


@pytest.mark.parametrize(
    ("field", "value", "named"),
    [
        ("kidnap_strict_score", 1.5, "kidnap_strict_score must be in [0, 1]"),
        ("kidnap_after_updates", 0, "kidnap_after_updates must be ≥ 1"),
    ],
)
def test_bad_kidnap_options_are_refused_with_the_option_named(
    field: str, value: float, named: str
) -> None:
    with pytest.raises(InvalidParameter, match=named.replace("[", r"\[").replace("]", r"\]")):
        StatusOptions(**{field: value})  # type: ignore[arg-type]


def test_only_a_lost_suspect_filter_is_searching() -> None:
    """A doubtful (``uncertain``) filter is suspect but does not look for the robot elsewhere;
    a kidnap verdict, or a cloud spread wider than ``lost_std_xy_m``, does."""
    o = StatusOptions()
    tracker = _localized(o)
    _feed(tracker, [o.kidnap_strict_score - 0.1] * o.kidnap_after_updates)
    assert (tracker.status, tracker.suspect, tracker.searching) == ("uncertain", True, False)
    tracker.declare_kidnap()
    assert (tracker.status, tracker.searching) == ("lost", True)
    spread = StatusTracker(o, status="uncertain")
    spread.update(o.lost_std_xy_m + 0.5, TIGHT_THETA_RAD, 0.9, 0.2)
    assert (spread.status, spread.searching) == ("lost", True)


def test_a_doubt_makes_a_localized_filter_uncertain_until_the_streak_holds() -> None:
    """The near scouts' later test: ``uncertain`` and suspect, so tight clouds and high scores
    are not enough to be ``localized`` again; the streak is."""
    o = StatusOptions()
    tracker = _localized(o)
    tracker.declare_doubt()
    assert (tracker.status, tracker.suspect, tracker.searching) == ("uncertain", True, False)
    travel_m = o.relocalize_travel_m / o.relocalize_updates + 0.01
    verdicts = [
        tracker.update(TIGHT_XY_M, TIGHT_THETA_RAD, 0.95, travel_m, strict_score=0.95)
        for _ in range(o.relocalize_updates)
    ]
    assert verdicts == ["uncertain"] * (o.relocalize_updates - 1) + ["localized"]
    assert not tracker.suspect


def test_a_doubt_leaves_a_filter_that_is_not_localized_as_it_is() -> None:
    tracker = StatusTracker(StatusOptions(), status="lost")
    tracker.declare_doubt()
    assert (tracker.status, tracker.suspect) == ("lost", False)
