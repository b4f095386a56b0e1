"""Monte Carlo localization driven in the simulator, judged on the simulator's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.geometry import Pose, angle_diff
from core.localization import MonteCarloLocalizer, OdometryLocalizer, PoseSpread, make_localizer
from core.localization.base import LocalizationStatus
from core.localization.mcl_options import MCLOptions
from core.messages import DriveCommand, Observation
from core.robot import P3DX
from core.sim.robot import SimulatedRobot
from core.sim.sonar import SonarOptions
from tests.core.localization.driving import (
    COURTYARD_LOOP,
    COURTYARD_START,
    NOISY_PLANT,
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


@pytest.mark.parametrize("settle_travel_m", [5.0, 0.0])
def test_a_confident_cloud_half_a_metre_off_is_drawn_onto_the_near_scouts(
    settle_travel_m: float,
) -> None:
    # an operator's set pose 0.5 m off with a small spread: no particle near the truth. The
    # near scouts explain the readings better update after update and the cloud is drawn on
    # them. Within the first metres after the set pose it stays localized; later (0 m of
    # settling) the place beside the estimate may be a look-alike beside a carried robot's
    # stale estimate, so the verdict turns uncertain until the relocalization streak holds
    grid, world = load("courtyard", with_world=False)
    wrong = COURTYARD_START.compose(Pose(0.4, 0.3, 0.0))
    o = MCLOptions(initial_spread=PoseSpread(0.03, math.radians(2.0)),
                   settle_travel_m=settle_travel_m)  # fmt: skip
    mcl = MonteCarloLocalizer(grid, P3DX, wrong, options=o, seed=0)
    trace = drive(world, COURTYARD_START, COURTYARD_LOOP, mcl, 400)
    errors = trace.errors_m()
    assert errors[0] >= 0.45
    assert max(errors[60:]) <= 0.10  # on the truth within 6 s (measured: 1.9 s)
    statuses = [e.status for e in trace.estimates[60:]]
    if settle_travel_m:
        assert set(statuses) == {"localized"}
    else:
        assert statuses[:60] == ["uncertain"] * 60  # doubted from 2 s (measured: to 14.5 s)
        assert statuses[-100:] == ["localized"] * 100


def test_a_doubted_cloud_25_degrees_off_is_drawn_onto_the_near_scouts() -> None:
    # after the settling metres, a cloud turned 25° from the truth: doubted and drawn on the
    # near scouts, whatever way they face (a doubted cloud left where it was widened, was lost
    # and turned 180° in this courtyard)
    grid, world = load("courtyard", with_world=False)
    wrong = COURTYARD_START.compose(Pose(0.0, 0.0, math.radians(25.0)))
    o = MCLOptions(initial_spread=PoseSpread(0.03, math.radians(2.0)), settle_travel_m=0.0)
    mcl = MonteCarloLocalizer(grid, P3DX, wrong, options=o, seed=0)
    trace = drive(world, COURTYARD_START, COURTYARD_LOOP, mcl, 300)
    headings = heading_errors_deg(trace.estimates, trace.truth)
    assert headings[0] >= 24.0
    assert max(headings[60:]) <= 5.0  # measured: 1° or less
    assert max(trace.errors_m()[60:]) <= 0.10
    assert "uncertain" in [e.status for e in trace.estimates[:60]]
    assert trace.estimates[-1].status == "localized"


@pytest.mark.parametrize("doubt_min_travel_m", [0.1, 0.0])
def test_turning_on_the_spot_raises_no_doubt(doubt_min_travel_m: float) -> None:
    # after the settling metres, a cloud 0.5 m off on a robot that only turns: the updates do
    # not count toward the near test (one set of echoes repeated at every 5° pulled right
    # clouds onto wrong places in the missions), so the cloud keeps its offset (its score,
    # whose echoes end behind walls from there, still makes it uncertain); counting them
    # (0 m) doubts the cloud and draws it on the near scouts
    grid, world = load("courtyard", with_world=False)
    wrong = COURTYARD_START.compose(Pose(0.4, 0.3, 0.0))
    o = MCLOptions(initial_spread=PoseSpread(0.03, math.radians(2.0)), settle_travel_m=0.0,
                   doubt_min_travel_m=doubt_min_travel_m)  # fmt: skip
    mcl = MonteCarloLocalizer(grid, P3DX, wrong, options=o, seed=0)
    robot = SimulatedRobot(
        world, COURTYARD_START, P3DX, NOISY_PLANT,
        SonarOptions(poses=P3DX.sonar_poses), seed=1,
    )  # fmt: skip
    statuses, errors = [], []
    for _ in range(300):  # 30 s at 0.5 rad/s: more than two turns
        mcl.locate(robot.step(DriveCommand(0.0, 0.5)))
        statuses.append(mcl.estimate.status)
        errors.append(mcl.estimate.pose.distance_to(robot.true_pose))
    if doubt_min_travel_m:
        # measured: localized for 20 reports (counted, the doubt fired at the 10th), then
        # uncertain from the score, after which no doubt can fire either way
        assert statuses[:20] == ["localized"] * 20
        assert min(errors) >= 0.4  # measured: 0.41-0.51 m
        assert statuses[-100:] == ["uncertain"] * 100
    else:
        assert statuses[-100:] == ["uncertain"] * 100
        assert max(errors[100:]) <= 0.05  # measured: 0.02 m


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


def test_kidnapped_robot_is_detected_and_never_localized_at_a_wrong_pose() -> None:
    grid, world = load("warehouse", with_world=True)
    mcl = MonteCarloLocalizer(grid, P3DX, WAREHOUSE_START, seed=0)
    kidnap = 600  # on the east aisle, heading north: carried 3 m further up it
    trace = drive(
        world,
        WAREHOUSE_START,
        WAREHOUSE_LOOP,
        mcl,
        kidnap + 700,
        kidnap_at=kidnap,
        kidnap_shift_m=(0.0, 3.0),
    )
    errors = trace.errors_m()
    assert trace.collisions == 0
    assert trace.estimates[kidnap - 1].status == "localized"
    assert errors[kidnap - 1] <= 0.15
    assert errors[kidnap] >= 2.8
    after = trace.estimates[kidnap:]
    left = next(i for i, e in enumerate(after) if e.status != "localized")
    assert left <= 100  # detected within 10 s of driving (0.1 s per report)
    # from then on "localized" is never said of a pose more than 0.5 m off (the station
    # tolerance is 0.15 m: 0.5 m is a wrong pose, not a noisy right one), however long the
    # filter takes to find the robot again in the warehouse's look-alike aisles
    wrong = [i for i in range(kidnap + left, len(errors))
             if trace.estimates[i].status == "localized" and errors[i] > 0.5]  # fmt: skip
    assert wrong == []
    last = trace.estimates[-1]
    assert last.status == "lost" or (last.status == "localized" and errors[-1] <= 0.2)


def test_a_stalled_robot_does_not_drag_the_estimate() -> None:
    grid, world = load("courtyard", with_world=False)
    start = Pose(1.5, 2.0, math.pi)  # 1.5 m from the west wall, facing it
    robot = SimulatedRobot(
        world, start, P3DX, NOISY_PLANT, SonarOptions(poses=P3DX.sonar_poses), seed=1
    )
    mcl = MonteCarloLocalizer(grid, P3DX, start, seed=0)
    at_contact: tuple[float, Pose] | None = None
    for _ in range(300):  # 30 s at 0.3 m/s: about 24 s of it pushing against the wall
        obs = robot.step(DriveCommand(0.3, 0.0))
        mcl.locate(obs)
        if obs.stalled and at_contact is None:
            at_contact = (mcl.estimate.pose.distance_to(robot.true_pose), obs.pose)
    assert at_contact is not None
    error_at_contact_m, odom_at_contact = at_contact
    crept_m = obs.pose.distance_to(odom_at_contact)
    assert crept_m >= 0.06  # the encoders counted while the robot stood at the wall
    # the estimate stays where the robot is (without the stall model it gains 0.05 m here)
    assert mcl.estimate.pose.distance_to(robot.true_pose) <= error_at_contact_m + 0.02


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


@pytest.mark.parametrize("value", [-1.0, math.nan])
def test_a_bad_settle_travel_is_refused_with_the_option_named(value: float) -> None:
    with pytest.raises(InvalidParameter, match="settle_travel_m"):
        MCLOptions(settle_travel_m=value)


def test_a_right_start_estimate_stays_right_in_an_aisle_with_a_look_alike() -> None:
    # randomized mission 118 (an aisle): the start is set right (0.25 m / 15° spread) and the
    # cloud settles within 0.2 m while the robot turns; 0.7 m along the aisle an unmapped box
    # makes a look-alike. Until session 13 the robot backed while turning at the start, the
    # near scouts passed their test there at 3.9 s and only the set pose's gate kept the cloud
    # (without it: 0.68-0.80 m off); since session 14 a robot blind behind does not back over
    # ground it has not swept, and the near test does not fire in these 12 s, gate or none
    # (the gate itself: the next test)
    from core.nav.config import NavigatorConfig
    from core.scenarios.episode import EpisodeSetup, StepView, run_episode
    from core.scenarios.missions import random_mission
    from core.sim.plant import plant_profile

    m = random_mission(118)
    mcl = MonteCarloLocalizer(m.grid, P3DX, m.start, seed=118)
    errors: list[tuple[float, float]] = []

    def watch(view: StepView) -> None:
        errors.append((view.t_s, view.estimate_pose.distance_to(view.true_pose)))

    setup = EpisodeSetup(
        m.grid, m.start, (m.goal,), config=NavigatorConfig(planner="astar", planner_options={}),
        world=m.world, plant=plant_profile("uncalibrated"), seed=118, time_limit_s=12.0,
    )  # fmt: skip
    run_episode(setup, mcl, watch)
    settled = [e for t, e in errors if t >= 4.2]
    assert max(settled) <= 0.2  # measured: 0.036-0.062 m


def test_the_set_pose_gate_follows_the_odometry_and_widens_with_spread_and_travel() -> None:
    from core.localization.settle import SET_POSE_DRIFT_FRAC, SetPosePrior

    prior = SetPosePrior(Pose(5.0, 2.0, math.pi / 2), PoseSpread(0.1, math.radians(5.0)))
    prior = prior.anchored(Pose(1.0, 0.0, 0.0))  # set when the odometry read (1, 0, 0)
    # 2 m forward in the odometry is 2 m "up" on the map from the set pose
    assert prior.carried(Pose(3.0, 0.0, 0.0)).distance_to(Pose(5.0, 4.0, math.pi / 2)) < 1e-9
    assert prior.gate_m(0.6, 0.0) == 0.6  # the floor, wider than twice the 0.1 m spread
    wide = SetPosePrior(Pose(), PoseSpread(0.5, 0.0))
    assert wide.gate_m(0.6, 0.0) == 1.0  # twice the spread
    per_m = SET_POSE_DRIFT_FRAC + math.sin(math.radians(5.0))
    assert prior.gate_m(0.6, 4.0) == pytest.approx(0.6 + 4.0 * per_m)
    odom = Pose(1.0, 0.0, 0.0)
    assert prior.admits(5.0, 2.59, odom, 0.6, 0.0) and not prior.admits(5.0, 2.61, odom, 0.6, 0.0)


@pytest.mark.parametrize("status", ["uncertain", "lost"])
def test_only_a_lost_filter_injects_poses_guided_by_the_readings(
    status: LocalizationStatus, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a doubtful filter among unmapped clutter (mission seeds 4, 99, 161 of `carga bench
    # missions`) had its right cloud taken by guided look-alikes; it injects uniform poses.
    # The verdict is held, suspect, as each update reads it, and the averages of the weights
    # always ask for the largest injection, so both kinds of injected pose are drawn
    grid, world = load("courtyard", with_world=True)
    mcl = MonteCarloLocalizer(grid, P3DX, COURTYARD_START, seed=0)
    guided: list[bool] = []
    real_guided, real_update = mcl._guided_poses, mcl._update

    def spy(count: int, beams: np.ndarray | None) -> np.ndarray:
        guided.append(beams is not None)
        return real_guided(count, beams)

    def held(obs: Observation) -> None:
        mcl._tracker.status, mcl._tracker.suspect = status, True
        real_update(obs)

    monkeypatch.setattr(mcl, "_guided_poses", spy)
    monkeypatch.setattr(mcl, "_update", held)
    monkeypatch.setattr(mcl, "_recovery", lambda w_avg: mcl.options.max_inject_frac)
    drive(world, COURTYARD_START, COURTYARD_LOOP, mcl, 120)
    assert len(guided) == mcl.updates >= 10  # an injection at every sensor update
    assert all(guided) if status == "lost" else not any(guided)


def test_the_kidnap_test_waits_for_refine_or_the_next_report() -> None:
    # the scouts' step is off the path from report to command: locate() leaves it to
    # refine(), and a caller that never refines gets it first thing at the next report, with
    # the same estimates
    grid, world = load("courtyard", with_world=True)
    robot = SimulatedRobot(
        world, COURTYARD_START, P3DX, NOISY_PLANT, SonarOptions(poses=P3DX.sonar_poses), seed=1
    )
    refined = MonteCarloLocalizer(grid, P3DX, COURTYARD_START, seed=3)
    plain = MonteCarloLocalizer(grid, P3DX, COURTYARD_START, seed=3)
    waited = 0
    for _ in range(60):  # 1.8 m east along the courtyard's north side
        obs = robot.step(DriveCommand(0.3, 0.0))
        updates, scouts = refined.updates, refined._scouts.poses.copy()
        refined.locate(obs)
        plain.locate(obs)  # runs the step its last update left, before this report
        assert np.array_equal(refined._scouts.poses, plain._scouts.poses)
        assert refined.estimate.pose == plain.estimate.pose
        if refined.updates > updates:
            assert np.array_equal(refined._scouts.poses, scouts)  # not moved yet
            waited += 1
        refined.refine()
        if refined.updates > updates:
            assert not np.array_equal(refined._scouts.poses, scouts)
    assert waited >= 6  # an update every 0.2 m, after the start (measured: 7)
