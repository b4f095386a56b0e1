"""The truth judge: a goal counts only if the TRUE pose ends within the station tolerance."""

import math
from dataclasses import replace
from pathlib import Path

import pytest

from core.geometry import Pose
from core.localization.base import OdometryLocalizer, PoseEstimate
from core.maps import load_map
from core.messages import Observation
from core.scenarios.judge import (
    LOCALIZATION_FAULT_M,
    StationTolerance,
    error_summary,
    failure_cause,
    judge,
)
from core.scenarios.mission import SETTLE_CHECK_S, run_mission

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
    # a JSON summary's NaN (None) and a NaN are left out
    assert error_summary([0.2, None, math.nan, 0.4]) == {"p50": 0.3, "p95": 0.39, "max": 0.4}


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
    # the localization's health, for sorting a benchmark's failures: off by 0.9 m all along
    assert r.max_localization_error_m == pytest.approx(0.9, abs=0.01)
    assert r.settle_error_m == pytest.approx(0.9, abs=0.01) and r.lost_s == 0.0
    assert failure_cause(r.max_localization_error_m, r.lost_s) == "localization"


class LostAfter(OdometryLocalizer):
    """Dead reckoning (exact on the ideal plant) that says ``lost`` from ``t_s`` on."""

    def __init__(self, t_s: float) -> None:
        super().__init__(Pose(1.0, 3.05, 0.0), anchor_on_first_report=True)
        self.lost_from_s = t_s

    @property
    def estimate(self) -> PoseEstimate:
        e = super().estimate
        return replace(e, status="lost") if e.t_s >= self.lost_from_s else e


def test_a_mission_lost_from_3_s_counts_its_lost_time_and_is_a_localization_failure() -> None:
    grid = load_map(MAPS / "courtyard.yaml")
    r = run_mission(grid, Pose(1.0, 3.05, 0.0), Pose(4.0, 3.05, math.nan), seed=1,
                    localizer=LostAfter(3.0), time_limit_s=20.0)  # fmt: skip
    assert not r.reached and "time limit" in r.reason
    # lost from 3 s to the 20 s limit, one 0.1 s cycle either side; the estimate never strayed
    # (it is exact standing, and about 0.05 m behind while driving: one cycle at 0.5 m/s)
    assert r.lost_s == pytest.approx(17.0, abs=0.15)
    assert r.max_localization_error_m < 0.1 and SETTLE_CHECK_S < r.time_s
    assert r.settle_error_m < 0.001  # at 10 s it stands, stopped by the lost verdict
    assert failure_cause(r.max_localization_error_m, r.lost_s) == "localization"


def test_a_failure_with_the_estimate_within_the_fault_distance_is_navigation() -> None:
    assert failure_cause(0.15, 0.0) == "navigation"
    assert failure_cause(LOCALIZATION_FAULT_M, 0.0) == "navigation"  # the bound itself
    assert failure_cause(LOCALIZATION_FAULT_M + 0.001, 0.0) == "localization"
    assert failure_cause(0.05, 0.1) == "localization"  # lost for a cycle
    assert failure_cause(math.nan, 0.0) == "navigation"  # no estimate recorded
