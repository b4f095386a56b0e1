"""The truth judge: a goal counts only if the TRUE pose ends within the station tolerance."""

import math
from dataclasses import replace
from pathlib import Path

import pytest

from core.geometry import Pose
from core.localization.base import OdometryLocalizer
from core.maps import load_map
from core.messages import Observation
from core.scenarios.judge import StationTolerance, error_summary, judge
from core.scenarios.mission import run_mission

MAPS = Path(__file__).resolve().parents[3] / "maps"


def test_arrived_within_the_tolerance_is_reached() -> None:
    v = judge(Pose(1.0, 2.0, 0.0), Pose(1.1, 2.0, math.radians(5)), True, "")
    assert v.reached and v.reason == ""
    assert v.error_xy_m == pytest.approx(0.1) and v.error_theta_rad == pytest.approx(
        0.0873, abs=1e-4
    )


def test_arrived_but_09_m_away_is_a_failure_that_says_so() -> None:
    v = judge(Pose(1.0, 2.0, 0.0), Pose(1.9, 2.0, 0.0), True, "")
    assert not v.reached
    assert v.reason.startswith("the navigator said arrived but the robot is 0.90 m from the goal")


def test_heading_counts_unless_the_goal_heading_is_free() -> None:
    off = Pose(1.0, 2.0, math.radians(30))
    assert "heading 30° off" in judge(Pose(1.0, 2.0, 0.0), off, True, "").reason
    free = judge(Pose(1.0, 2.0, math.nan), off, True, "")
    assert free.reached and math.isnan(free.error_theta_rad)


def test_a_navigator_failure_keeps_its_reason_even_at_the_goal() -> None:
    v = judge(Pose(0, 0, 0), Pose(0, 0, 0), False, "time limit of 90 s reached")
    assert not v.reached and v.reason == "time limit of 90 s reached" and v.error_xy_m == 0.0


def test_a_bad_tolerance_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="xy_m must be a positive number"):
        StationTolerance(xy_m=0.0)
    with pytest.raises(ValueError, match="use π to accept any heading"):
        StationTolerance(theta_rad=4.0)


def test_error_summary_percentiles() -> None:
    s = error_summary([0.1 * k for k in range(1, 11)])  # 0.1 … 1.0
    assert s == {"p50": 0.55, "p95": 0.955, "max": 1.0}
    assert error_summary([]) == {"p50": None, "p95": None, "max": None}


class LyingLocalizer(OdometryLocalizer):
    """Dead reckoning that reports the robot 0.9 m further along +x than it is."""

    def locate(self, obs: Observation) -> Observation:
        located = super().locate(obs)
        return replace(located, pose=self.estimate.pose)

    @property
    def estimate(self):  # type: ignore[no-untyped-def]
        e = super().estimate
        return replace(e, pose=Pose(e.pose.x + 0.9, e.pose.y, e.pose.theta))


def test_a_mission_whose_localizer_lies_is_failed_on_the_truth() -> None:
    grid = load_map(MAPS / "courtyard.yaml")
    start, goal = Pose(1.0, 3.05, 0.0), Pose(4.0, 3.05, math.nan)
    r = run_mission(grid, Pose(start.x, start.y, 0.0), goal, seed=1,
                    localizer=LyingLocalizer())  # fmt: skip
    assert r.nav_status == "arrived"  # the navigator believes it is there …
    assert not r.reached  # … the truth says 0.9 m short
    assert "the navigator said arrived but the robot is 0.9" in r.reason
    assert r.true_error_m == pytest.approx(0.9, abs=0.15)
    assert r.localization_error_m == pytest.approx(0.9, abs=0.01)
