"""A robot that runs into something its sonars cannot see (a motor stall) backs off, remembers
the contact for ``contact_keep_s`` and drives round it (:mod:`core.nav.contact`)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from core.geometry import Pose
from core.localization.base import OdometryLocalizer, PoseEstimate
from core.localization.registry import make_localizer
from core.maps.grid import OCCUPIED, OccupancyGrid
from core.maps.world import Obstacle, World
from core.messages import DriveCommand, Observation
from core.nav.contact import (
    DEPTH_M,
    OVERLAP_M,
    REPEAT_STOP_M,
    SIDE_M,
    STILL_S,
    ContactMemory,
)
from core.nav.navigator import Navigator, NavigatorConfig
from core.robot import P3DX
from core.scenarios.mission import run_mission
from core.scenarios.missions import random_mission
from core.sim.plant import plant_profile
from core.sim.robot import MapWorld, SimulatedRobot
from core.sim.sonar import SONAR_MIN_VISIBLE_HEIGHT_M

START, GOAL = Pose(2.0, 2.0, 0.0), Pose(10.0, 2.0, 0.0)
#: A low box across the corridor's middle, under the sonar ring: felt, never seen.
LOW_BOX = Obstacle("low", "box", 6.0, 2.0, height_m=0.1, size_m=(0.4, 1.6))


def corridor(res: float = 0.05) -> OccupancyGrid:
    """A 12 m x 4 m corridor with walls round it."""
    occ = np.zeros((round(4.0 / res), round(12.0 / res)), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return OccupancyGrid.from_array(occ, res)


def drive_to_goal(
    nav: Navigator, robot: SimulatedRobot, steps: int
) -> tuple[int, list[str], float | None]:
    """Step until the mission ends: the reports that said stalled, the events, and the robot
    time of the first contact."""
    stalls, first, events = 0, None, []
    obs = robot.step(DriveCommand())
    for _ in range(steps):
        cmd = nav.step(obs)
        if nav.contacts.contacts and first is None:
            first = nav.contacts.contacts[0].t_s
        events += [f"{e.kind}: {e.detail}" for e in nav.drain_events()]
        if nav.status not in ("moving", "planning"):
            break
        obs = robot.step(cmd)
        stalls += obs.stalled
    return stalls, events, first


def test_the_low_box_is_under_the_sonars() -> None:
    assert LOW_BOX.height_m < SONAR_MIN_VISIBLE_HEIGHT_M


def test_a_robot_that_runs_into_a_low_box_backs_off_and_reaches_the_goal_round_it() -> None:
    grid = corridor()
    robot = SimulatedRobot(MapWorld(grid, World((LOW_BOX,))), start=START, seed=3)
    nav = Navigator(grid, config=NavigatorConfig(planner="astar"))
    nav.go_to(START, GOAL)
    stalls, events, first = drive_to_goal(nav, robot, 1500)
    assert nav.status == "arrived", (nav.reason, events)
    true = robot.true_pose
    assert math.hypot(true.x - GOAL.x, true.y - GOAL.y) <= 0.15
    # it felt the box (first on the straight path, at the box's near face x = 5.8) ...
    contacts = [e for e in events if e.endswith(": backing off and replanning")]
    assert 1 <= len(contacts) <= 3, events
    assert contacts[0].startswith("blocked: contact ahead at (5.8"), contacts
    assert any("; backing off 0.3" in e for e in events), events
    assert first is not None and 7.0 <= first <= 10.0  # 3.55 m at 0.5 m/s after the start
    # ... pushed against it at most two cycles a contact (the report, then the stop) ...
    assert stalls <= 2 * len(contacts), (stalls, events)
    assert robot.collisions.count == len(contacts)
    # ... and each contact cost one replan (the plan round the felt cells)
    assert nav.replans == len(contacts)


def test_the_felt_cells_lie_just_ahead_of_the_footprint_and_expire_after_the_set_time() -> None:
    grid = corridor()
    memory = ContactMemory(grid, P3DX)
    memory.sent(DriveCommand(0.3, 0.0))
    pose = Pose(5.5, 2.0, 0.0)
    contact = memory.felt(Observation(10.0, pose, stalled=True), keep_s=30.0)
    assert contact is not None
    assert contact.x_m == pytest.approx(5.5 + P3DX.radius_m) and contact.y_m == pytest.approx(2.0)
    marked = memory.mark(grid, 39.9).cells == OCCUPIED
    xs, ys = np.nonzero(marked.T)  # cell indices of everything occupied (walls too)
    inner = (xs > 0) & (xs < grid.shape[1] - 1) & (ys > 0) & (ys < grid.shape[0] - 1)
    cx = (xs[inner] + 0.5) * grid.resolution_m
    cy = (ys[inner] + 0.5) * grid.resolution_m
    r = P3DX.radius_m
    assert cx.min() >= 5.5 + r - OVERLAP_M - 1e-9 and cx.max() <= 5.5 + r + DEPTH_M + 1e-9
    assert np.abs(cy - 2.0).max() <= r + SIDE_M + 1e-9
    assert cx.max() - cx.min() >= DEPTH_M + OVERLAP_M - grid.resolution_m
    assert not memory.mark(grid, 40.1).cells[1:-1, 1:-1].any()  # forgotten after 30 s
    assert memory.contacts == []


def test_a_plan_from_where_the_robot_stands_is_never_blocked_by_its_own_contact() -> None:
    grid = corridor()
    nav = Navigator(grid, P3DX, NavigatorConfig(), 0.1)
    nav.contacts.sent(DriveCommand(0.3, 0.0))
    here = Pose(5.5, 2.0, 0.0)
    assert nav.contacts.felt(Observation(1.0, here, stalled=True), keep_s=30.0) is not None
    # felt, but not backed off from (e.g. bumped while turning at a station): a plan from here
    request = nav.plan_request(here, Pose(10.0, 2.0, 0.0))
    assert not request.grid.occupied()[grid.world_to_cell(here.x, here.y)[::-1]]
    clear_m = NavigatorConfig().inflate_m + NavigatorConfig().clearance_m + grid.resolution_m
    marked = (request.grid.cells == OCCUPIED) & (grid.cells != OCCUPIED)
    ys, xs = np.nonzero(marked)
    dist = np.hypot(
        (xs + 0.5) * grid.resolution_m - here.x, (ys + 0.5) * grid.resolution_m - here.y
    )
    assert dist.size == 0 or dist.min() > clear_m  # the start's surroundings are left clear
    # from elsewhere the same contact is on the grid
    away = nav.plan_request(Pose(2.0, 2.0, 0.0), Pose(10.0, 2.0, 0.0))
    assert ((away.grid.cells == OCCUPIED) & (grid.cells != OCCUPIED)).sum() >= 20


def test_a_reverse_contact_is_marked_behind_the_robot() -> None:
    memory = ContactMemory(corridor(), P3DX)
    memory.sent(DriveCommand(-0.15, 0.0))
    contact = memory.felt(Observation(1.0, Pose(5.5, 2.0, 0.0), stalled=True), keep_s=30.0)
    assert contact is not None and contact.x_m == pytest.approx(5.5 - P3DX.radius_m)


def test_a_stall_while_standing_still_records_nothing() -> None:
    grid = corridor()
    nav = Navigator(grid, config=NavigatorConfig(planner="astar"))
    nav.go_to(START, GOAL)
    nav.contacts.sent(DriveCommand())  # as if the last command was rest
    assert nav.step(Observation(0.0, START, stalled=True)) is not None
    assert nav.contacts.contacts == []
    memory = ContactMemory(grid, P3DX)
    memory.sent(DriveCommand(0.0, 0.5))  # turning on the spot is no push either
    assert memory.felt(Observation(0.0, START, stalled=True), keep_s=30.0) is None


def test_without_stall_bits_a_robot_that_does_not_move_although_driven_is_a_contact() -> None:
    memory = ContactMemory(corridor(), P3DX)
    cycles = 0
    for k in range(30):
        memory.sent(DriveCommand(0.3, 0.0))
        if memory.felt(Observation(0.1 * k, START, v_mps=0.0), keep_s=30.0) is not None:
            cycles = k
            break
    assert cycles == round(STILL_S / 0.1)
    # moving as commanded is none
    other = ContactMemory(corridor(), P3DX)
    for k in range(30):
        other.sent(DriveCommand(0.3, 0.0))
        assert other.felt(Observation(0.1 * k, START, v_mps=0.3), keep_s=30.0) is None


def test_the_keep_time_is_checked() -> None:
    with pytest.raises(ValueError, match="contact_keep_s"):
        NavigatorConfig(contact_keep_s=0.0)


def test_held_twice_at_the_same_place_the_way_ahead_is_marked_closed() -> None:
    grid = corridor()
    memory = ContactMemory(grid, P3DX)
    first = Pose(5.5, 2.0, 0.0)
    assert memory.stopped(Observation(10.0, first), keep_s=30.0) is None  # once: no mark
    assert memory.mark(grid, 10.0) is grid
    again = Pose(5.7, 2.1, math.radians(20.0))  # backed off, planned the same gap, held again
    held = memory.stopped(Observation(25.0, again), keep_s=30.0)
    assert held is not None and not held.felt and "held twice" in held.detail
    assert held.x_m == pytest.approx(again.x + P3DX.radius_m * math.cos(again.theta))
    marked = (memory.mark(grid, 25.0).cells == OCCUPIED) & (grid.cells != OCCUPIED)
    ys, xs = np.nonzero(marked)
    cx, cy = (xs + 0.5) * grid.resolution_m, (ys + 0.5) * grid.resolution_m
    along = (cx - again.x) * math.cos(again.theta) + (cy - again.y) * math.sin(again.theta)
    assert along.min() >= P3DX.radius_m - OVERLAP_M - 1e-9  # ahead of the footprint only
    assert along.max() <= P3DX.radius_m + DEPTH_M + 1e-9
    assert not memory.mark(grid, 55.1).cells[1:-1, 1:-1].any()  # forgotten like a contact


@pytest.mark.parametrize(
    "second, t_s",
    [
        (Pose(5.5 + REPEAT_STOP_M + 0.05, 2.0, 0.0), 20.0),  # held farther on: another place
        (Pose(5.5, 2.0, math.radians(90.0)), 20.0),  # facing another way: another obstacle
        (Pose(5.5, 2.0, 0.0), 41.0),  # the first hold is older than the keep time
    ],
)
def test_holds_at_other_places_headings_or_times_mark_nothing(second: Pose, t_s: float) -> None:
    memory = ContactMemory(corridor(), P3DX)
    assert memory.stopped(Observation(10.0, Pose(5.5, 2.0, 0.0)), keep_s=30.0) is None
    assert memory.stopped(Observation(t_s, second), keep_s=30.0) is None
    assert memory.contacts == []


def test_a_gap_the_robot_is_held_in_twice_is_marked_closed_and_planned_round() -> None:
    # randomized mission 383 (rooms): an unmapped box narrows the way the plans take, and the
    # monitor holds the robot there at 17.6 s and again at 30.5 s (since session 20's rounded
    # corners; mission 407, this test's in session 18-19, now passes that box without a hold,
    # and 81, its test before, reaches). Without the rule each hold replanned the same way.
    m = random_mission(383)
    localizer = make_localizer("mcl", m.grid, P3DX, m.start, 383)  # as `carga bench missions`
    r = run_mission(m.grid, m.start, m.goal, NavigatorConfig(planner="astar"), world=m.world,
                    plant=plant_profile("uncalibrated"), seed=383, localizer=localizer)  # fmt: skip
    closed = [t for t, kind, d in r.events if kind == "blocked" and "marked closed" in d]
    assert len(closed) == 1 and r.reached and r.collisions == 0
    # after the hold the robot backs off, plans round it and is never held again: the one
    # "stopped by" after it is the back-off's replan, saying why; what it replans for later
    # are echoes seen ahead on the new way, not holds
    after = [(kind, d) for t, kind, d in r.events if t > closed[0]]
    assert [d for kind, d in after if d.startswith("stopped by")] == [
        "stopped by an obstacle for 2 s"
    ]
    later = [d for kind, d in after if kind == "blocked" and not d.startswith("stopped by")]
    assert later and all(d.startswith("an obstacle") and "ahead on the path" in d for d in later)


def test_a_hold_closes_the_preferred_grids_and_the_last_fallbacks_try_the_gap_again() -> None:
    grid = corridor()
    nav = Navigator(grid, P3DX, NavigatorConfig(), 0.1)
    start, goal = Pose(2.0, 2.0, 0.0), Pose(10.0, 2.0, 0.0)
    assert len(nav.plan_request(start, goal).fallback_grids) == 2  # no hold: as seen, shrunk
    held = Pose(5.5, 2.0, 0.0)
    assert nav.contacts.stopped(Observation(10.0, held), keep_s=30.0) is None
    hold = nav.contacts.stopped(Observation(20.0, held), keep_s=30.0)
    assert hold is not None
    request = nav.plan_request(start, goal)
    iy, ix = hold.cells[:, 0], hold.cells[:, 1]
    closed = [bool((g.cells[iy, ix] == OCCUPIED).all()) for g in request.fallback_grids]
    assert (request.grid.cells[iy, ix] == OCCUPIED).all()
    assert closed == [True, True, False, False]


class _Lost(OdometryLocalizer):
    """Dead reckoning that says ``lost`` (the navigator stands and waits)."""

    @property
    def estimate(self) -> PoseEstimate:
        return replace(super().estimate, status="lost")


def test_contacts_age_while_the_robot_stands_lost() -> None:
    grid = corridor()
    nav = Navigator(grid, P3DX, NavigatorConfig(contact_keep_s=30.0), 0.1, _Lost(START))
    nav.contacts.sent(DriveCommand(0.3, 0.0))
    assert nav.contacts.felt(Observation(1.0, Pose(5.5, 2.0, 0.0), stalled=True), 30.0)
    away = Pose(2.0, 2.0, 0.0)
    added = (nav.plan_request(away, GOAL).grid.cells == OCCUPIED) & (grid.cells != OCCUPIED)
    assert added.any()  # kept at 1 s
    for k in range(10, 41):  # lost from 1 s to 40 s: no contact check ran in those cycles
        nav.step(Observation(float(k), START))
    added = (nav.plan_request(away, GOAL).grid.cells == OCCUPIED) & (grid.cells != OCCUPIED)
    assert not added.any()  # forgotten at 31 s, although the robot never drove since
