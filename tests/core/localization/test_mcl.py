"""Monte Carlo localization driven in the simulator, judged on the simulator's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.geometry import Pose, angle_diff
from core.localization import MonteCarloLocalizer, OdometryLocalizer, PoseSpread, make_localizer
from core.messages import Observation
from core.robot import P3DX
from tests.core.localization.driving import (
    COURTYARD_LOOP,
    COURTYARD_START,
    WAREHOUSE_LOOP,
    WAREHOUSE_START,
    drive,
    load,
)


def heading_errors_deg(trace_estimates: list, truth: list[Pose]) -> list[float]:
    return [
        abs(math.degrees(angle_diff(e.pose.theta, t.theta)))
        for e, t in zip(trace_estimates, truth, strict=True)
    ]


def test_converges_from_half_a_metre_and_twenty_degrees_off() -> None:
    grid, world = load("courtyard", with_world=False)
    wrong = COURTYARD_START.compose(Pose(0.35, 0.35, math.radians(20.0)))  # 0.49 m, 20° off
    mcl = MonteCarloLocalizer(grid, P3DX, wrong, seed=0)
    trace = drive(world, COURTYARD_START, COURTYARD_LOOP, mcl, 300)
    assert trace.collisions == 0
    assert trace.errors_m()[0] >= 0.45
    # after 15 s of driving (about 6 m) the estimate stays within 0.10 m and 5°
    assert max(trace.errors_m()[150:]) <= 0.10
    assert max(heading_errors_deg(trace.estimates, trace.truth)[150:]) <= 5.0
    assert trace.estimates[-1].status == "localized"


def test_unmapped_obstacles_do_not_drag_the_estimate() -> None:
    grid, world = load("courtyard", with_world=True)  # box, bin and crate beside the route
    mcl = MonteCarloLocalizer(grid, P3DX, COURTYARD_START, seed=1)
    odom = OdometryLocalizer(COURTYARD_START, COURTYARD_START)
    trace = drive(world, COURTYARD_START, COURTYARD_LOOP, mcl, 600)
    assert trace.collisions == 0
    errors = trace.errors_m()
    assert max(errors) <= 0.10
    odom_errors = [o.distance_to(t) for o, t in zip(trace.odometry, trace.truth, strict=True)]
    assert odom_errors[-1] >= 2 * errors[-1]  # dead reckoning drifts where the filter does not
    assert odom.estimate.status == "localized"  # (the baseline never notices)


def test_the_reported_pose_never_kicks() -> None:
    grid, world = load("courtyard", with_world=True)
    mcl = MonteCarloLocalizer(grid, P3DX, COURTYARD_START, seed=2)
    trace = drive(world, COURTYARD_START, COURTYARD_LOOP, mcl, 400)
    o = mcl.options
    for prev, cur, odom0, odom1 in zip(
        trace.estimates, trace.estimates[1:], trace.odometry, trace.odometry[1:], strict=False
    ):
        by_odometry = prev.pose.compose(odom1.relative_to(odom0))
        assert cur.pose.distance_to(by_odometry) <= o.frame_step_m + 1e-9
        assert abs(angle_diff(cur.pose.theta, by_odometry.theta)) <= o.frame_step_rad + 1e-9
        assert cur.pose.compose(Pose()) == cur.map_from_odom.compose(odom1)


def test_kidnapped_robot_is_detected_then_relocalizes_or_reports_lost() -> None:
    grid, world = load("warehouse", with_world=True)
    mcl = MonteCarloLocalizer(grid, P3DX, WAREHOUSE_START, seed=0)
    kidnap = 600  # on the east aisle, heading north: carried 3 m further up it
    trace = drive(
        world,
        WAREHOUSE_START,
        WAREHOUSE_LOOP,
        mcl,
        kidnap + 300,
        kidnap_at=kidnap,
        kidnap_shift_m=(0.0, 3.0),
    )
    assert trace.collisions == 0
    assert trace.estimates[kidnap - 1].status == "localized"
    assert trace.errors_m()[kidnap - 1] <= 0.15
    assert trace.errors_m()[kidnap] >= 2.8
    after = trace.estimates[kidnap:]
    left = next(i for i, e in enumerate(after) if e.status != "localized")
    assert left <= 100  # 10 s of driving at 0.1 s per report
    # the next verdict that is not "uncertain" is either lost or a true relocalization
    verdict = next(i for i in range(left, len(after)) if after[i].status != "uncertain")
    error = trace.errors_m()[kidnap + verdict]
    assert after[verdict].status == "lost" or error <= 0.2


def test_set_pose_restarts_the_cloud_there() -> None:
    grid, world = load("courtyard", with_world=False)
    mcl = MonteCarloLocalizer(grid, P3DX, COURTYARD_START, seed=3)
    mcl.locate(Observation(0.0, Pose(10.0, -4.0, 1.0)))  # odometry reads anything
    target = Pose(6.0, 2.0, math.radians(-90.0))
    mcl.set_pose(target, PoseSpread(0.05, math.radians(2.0)))
    est = mcl.estimate
    assert est.pose.distance_to(target) == pytest.approx(0.0, abs=1e-9)
    assert est.status == "localized"
    assert est.std_xy_m == pytest.approx(0.05)
    cloud = mcl.particles(500)
    assert cloud.shape == (500, 3)
    assert np.abs(cloud[:, 0] - target.x).max() <= 5 * 0.05
    wide = PoseSpread(0.6, math.radians(30.0))
    mcl.set_pose(target, wide)
    assert mcl.estimate.status == "uncertain"
    assert mcl.particles(50).shape == (50, 3)


def test_same_seed_same_estimates() -> None:
    grid, world = load("courtyard", with_world=True)
    runs = []
    for _ in range(2):
        mcl = MonteCarloLocalizer(grid, P3DX, COURTYARD_START, seed=5)
        runs.append(
            [e.pose for e in drive(world, COURTYARD_START, COURTYARD_LOOP, mcl, 80).estimates]
        )
    assert runs[0] == runs[1]


def test_make_localizer_by_name() -> None:
    grid, _ = load("courtyard", with_world=False)
    start = Pose(1.0, 2.0, 0.5)
    for name in ("odometry", "mcl"):
        loc = make_localizer(name, grid, P3DX, start, seed=0)
        # both anchor on the first report, whatever the odometry reads then
        first = loc.locate(Observation(0.0, Pose(7.0, 7.0, 2.0)))
        assert first.pose.distance_to(start) == pytest.approx(0.0, abs=1e-9)
        moved = loc.locate(Observation(0.1, Pose(7.0, 7.0, 2.0).compose(Pose(0.1, 0.0, 0.0))))
        assert moved.pose.distance_to(start.compose(Pose(0.1, 0.0, 0.0))) == pytest.approx(
            0.0, abs=1e-9
        )
    with pytest.raises(InvalidParameter, match="odometry"):
        make_localizer("gps", grid, P3DX, start)  # type: ignore[arg-type]


def test_ranges_that_fit_no_sonar_ring_are_refused() -> None:
    grid, _ = load("courtyard", with_world=False)
    mcl = MonteCarloLocalizer(grid, P3DX, COURTYARD_START)
    mcl.locate(Observation(0.0, Pose()))
    with pytest.raises(InvalidParameter, match="3 sonar ranges"):
        mcl.locate(Observation(0.1, Pose(0.5, 0.0, 0.0), sonar_ranges_m=(1.0, 2.0, 3.0)))
