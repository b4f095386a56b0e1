"""The localizer as the navigator's pose source: frames, a lost robot, an operator's set pose."""

import math
from dataclasses import replace

import numpy as np
import pytest

from core.geometry import Pose
from core.localization.base import (
    LocalizationStatus,
    OdometryLocalizer,
    PoseEstimate,
    PoseSpread,
)
from core.messages import DriveCommand, Observation
from core.nav.navigator import UNCERTAIN_SPEED_MPS, Navigator, NavigatorConfig
from core.sim.robot import MapWorld, SimulatedRobot
from tests.core.test_navigator import room

START, GOAL = Pose(2.0, 5.0, 0.0), Pose(8.0, 5.0, 0.0)


class ScriptedLocalizer:
    """Dead reckoning whose status follows a script: ``lost`` on the calls of ``lost_calls``
    (counted from 0), ``uncertain`` on those of ``uncertain_calls``; a set pose ends the
    script (the operator's word is trusted)."""

    def __init__(
        self,
        lost_calls: range = range(0),
        uncertain_calls: range = range(0),
        frame: Pose = Pose(),
    ) -> None:
        self.inner = OdometryLocalizer(frame)
        self.lost_calls, self.uncertain_calls = lost_calls, uncertain_calls
        self.calls = 0
        self.status: LocalizationStatus = "localized"

    @property
    def estimate(self) -> PoseEstimate:
        return replace(self.inner.estimate, status=self.status)

    def locate(self, obs: Observation) -> Observation:
        self.status = "localized"
        if self.calls in self.lost_calls:
            self.status = "lost"
        elif self.calls in self.uncertain_calls:
            self.status = "uncertain"
        self.calls += 1
        return self.inner.locate(obs)

    def refine(self) -> None:
        """Nothing waits."""

    def set_pose(self, pose: Pose, spread: PoseSpread | None = None) -> None:
        self.inner.set_pose(pose, spread)
        self.lost_calls = self.uncertain_calls = range(0)
        self.status = "localized"

    def particles(self, max_count: int = 200) -> np.ndarray:
        return self.inner.particles(max_count)


def drive(nav: Navigator, robot: SimulatedRobot, steps: int) -> list[DriveCommand]:
    """Step the navigator and the robot ``steps`` times; the commands sent."""
    commands, obs = [], robot.step(DriveCommand())
    for _ in range(steps):
        cmd = nav.step(obs)
        commands.append(cmd)
        obs = robot.step(cmd)
    return commands


def setup(
    localizer: ScriptedLocalizer | None = None, **config: object
) -> tuple[Navigator, SimulatedRobot]:
    grid = room()
    robot = SimulatedRobot(MapWorld(grid, None), start=START, seed=3)
    nav = Navigator(grid, config=NavigatorConfig(planner="astar", **config), localizer=localizer)  # type: ignore[arg-type]
    nav.go_to(START, GOAL)
    return nav, robot


def test_without_a_localizer_the_navigator_reckons_from_the_map_origin() -> None:
    nav = Navigator(room())
    assert isinstance(nav.localizer, OdometryLocalizer)
    nav.step(Observation(0.0, Pose(2.0, 3.0, 0.5)))
    state = nav.state()
    assert state.pose == Pose(2.0, 3.0, 0.5)
    assert state.localization is not None and state.localization.status == "localized"


def test_the_navigator_works_on_the_localized_map_pose() -> None:
    nav = Navigator(room(), localizer=ScriptedLocalizer(frame=Pose(1.0, -0.5, math.pi / 2)))
    nav.step(Observation(0.0, Pose(2.0, 0.0, 0.0)))
    pose = nav.state().pose
    assert pose is not None
    assert math.isclose(pose.x, 1.0, abs_tol=1e-12) and math.isclose(pose.y, 1.5, abs_tol=1e-12)
    assert math.isclose(pose.theta, math.pi / 2, abs_tol=1e-12)


def test_a_lost_robot_stops_waits_without_failing_and_resumes_when_localized() -> None:
    # lost for 25 s: longer than the progress window (15 s) and the arrival settle time (10 s);
    # the lost turn off (it has its own tests in test_lost.py), so the robot stands still
    nav, robot = setup(ScriptedLocalizer(lost_calls=range(30, 280)), lost_turn_rad=0.0)
    drive(nav, robot, 30)
    ref_t = nav.ref_t
    nav.drain_events()
    while_lost = drive(nav, robot, 250)
    assert all(cmd == DriveCommand() for cmd in while_lost)
    state = nav.state()
    assert state.status == "moving" and state.zone == "lost" and nav.ref_t == ref_t
    assert state.localization is not None and state.localization.status == "lost"
    assert [e.kind for e in nav.drain_events()] == ["lost"]  # once, however long it lasts
    drive(nav, robot, 1)
    kinds = [e.kind for e in nav.drain_events()]
    assert kinds[:2] == ["relocalized", "replanned"]
    here = nav.state().pose
    assert nav.path is not None and here is not None
    assert math.hypot(nav.path[0, 0] - here.x, nav.path[0, 1] - here.y) <= 0.05
    drive(nav, robot, 400)
    assert nav.status == "arrived", nav.reason
    assert math.hypot(robot.true_pose.x - GOAL.x, robot.true_pose.y - GOAL.y) <= 0.15


class JumpingLocalizer(ScriptedLocalizer):
    """A :class:`ScriptedLocalizer` whose pose is ``jump`` off (map frame) during its
    ``uncertain`` calls: a relocalization on a look-alike."""

    def __init__(self, jump: Pose, **script: range) -> None:
        super().__init__(**script)
        self.jump = jump

    @property
    def estimate(self) -> PoseEstimate:
        e = super().estimate
        return replace(e, pose=self.jump.compose(e.pose)) if e.status == "uncertain" else e

    def locate(self, obs: Observation) -> Observation:
        out = super().locate(obs)
        return replace(out, pose=self.estimate.pose)


@pytest.mark.parametrize(("jump_m", "waits"), [(2.0, True), (0.3, False)])
def test_a_lost_robot_found_uncertain_elsewhere_waits_until_localized(
    jump_m: float, waits: bool
) -> None:
    # lost for 2 s, then 20 s "uncertain": 2 m from where the odometry carries its last pose
    # (a look-alike) it stands until "localized"; 0.3 m off (a false alarm) it drives on
    script = JumpingLocalizer(
        Pose(0.0, jump_m, 0.0), lost_calls=range(30, 50), uncertain_calls=range(50, 250)
    )
    nav, robot = setup(script, lost_turn_rad=0.0)
    drive(nav, robot, 30)
    nav.drain_events()
    spell = drive(nav, robot, 220)
    kinds = [e.kind for e in nav.drain_events()]
    if waits:
        assert all(cmd == DriveCommand() for cmd in spell)
        assert nav.state().zone == "lost" and kinds == ["lost"]
        drive(nav, robot, 1)
        assert [e.kind for e in nav.drain_events()][:2] == ["relocalized", "replanned"]
    else:
        assert kinds[:3] == ["lost", "relocalized", "replanned"]
        # on at the uncertain speed: near its cap, never above it (the cruise is 0.5 m/s)
        assert 0.2 < max(cmd.v_mps for cmd in spell) <= UNCERTAIN_SPEED_MPS + 1e-9
    drive(nav, robot, 400)
    assert nav.status == "arrived", nav.reason


def test_an_uncertain_estimate_drives_on_at_the_capped_speed() -> None:
    # uncertain for 8 s from 4 s, when the robot cruises at the mission's 0.5 m/s
    nav, robot = setup(ScriptedLocalizer(uncertain_calls=range(40, 120)))
    commands, obs = [], robot.step(DriveCommand())
    speeds = []
    for _ in range(160):
        commands.append(nav.step(obs))
        obs = robot.step(commands[-1])
        speeds.append(obs.v_mps)
    assert min(speeds[30:40]) > 0.45  # at cruise speed when the spell begins
    # down to the cap at the planning deceleration (0.24 m/s², about 1.1 s), not all at once
    ramp = [cmd.v_mps for cmd in commands[40:52]]
    assert ramp[0] > 0.4 and all(v <= UNCERTAIN_SPEED_MPS + 1e-9 for v in ramp[-2:])
    spell = [cmd.v_mps for cmd in commands[52:120]]
    assert max(spell) <= UNCERTAIN_SPEED_MPS + 1e-9
    # it drives on, never stops or backs up (the controller dips to about 0.14 m/s as it
    # settles behind the slowing reference)
    assert min(cmd.v_mps for cmd in commands[40:120]) > 0.1
    assert abs(speeds[119] - UNCERTAIN_SPEED_MPS) < 0.01
    assert min(speeds[140:160]) > 0.45  # back to speed once localized
    assert nav.state().zone != "lost" and nav.status == "moving"


def test_a_set_pose_replans_from_it_and_the_controller_does_not_chase_the_jump() -> None:
    nav, robot = setup()
    drive(nav, robot, 40)
    here = nav.state().pose
    assert here is not None
    jumped = Pose(here.x, here.y + 0.4, here.theta)
    nav.set_pose(jumped)
    believed = nav.state().pose
    assert believed is not None and math.dist((believed.x, believed.y), (jumped.x, jumped.y)) < 1e-9
    assert nav.path is not None and math.dist(nav.path[0, :2], (jumped.x, jumped.y)) <= 0.05
    assert "replanned" in [e.kind for e in nav.drain_events()]
    drive(nav, robot, 1)
    # tracking the old path, 0.4 m to the side, would leave an error of about 0.4 m
    # (the new reference starts from rest, so the moving robot leads it by a few centimetres)
    assert nav.state().error_m <= 0.1


def test_a_set_pose_ends_a_lost_spell() -> None:
    nav, robot = setup(ScriptedLocalizer(lost_calls=range(30, 10_000)))
    drive(nav, robot, 50)
    assert nav.state().zone == "lost"
    true = robot.true_pose
    nav.set_pose(Pose(true.x, true.y, true.theta), PoseSpread(0.05, 0.05))
    kinds = [e.kind for e in nav.drain_events()]
    assert kinds == ["planned", "lost", "relocalized", "replanned"]
    drive(nav, robot, 400)
    assert nav.status == "arrived", nav.reason


def test_deferred_relocalization_leaves_a_request_from_the_estimate() -> None:
    nav, robot = setup(ScriptedLocalizer(lost_calls=range(30, 40)), replan="deferred")
    drive(nav, robot, 41)
    here = nav.state().pose
    assert nav.status == "planning" and nav.pending is not None and nav.pending.start == here


class WalledLocalizer(ScriptedLocalizer):
    """A :class:`ScriptedLocalizer` that says ``localized`` at a pose inside the room's south
    wall on the calls of ``inside_calls``: a cloud settled beside the truth, where the robot
    cannot be."""

    def __init__(self, inside_calls: range) -> None:
        super().__init__()
        self.inside_calls = inside_calls

    @property
    def estimate(self) -> PoseEstimate:
        e = super().estimate
        if self.calls - 1 in self.inside_calls:
            return replace(e, pose=Pose(e.pose.x, 0.02, e.pose.theta))  # in row 0, the wall
        return e

    def locate(self, obs: Observation) -> Observation:
        out = super().locate(obs)
        return replace(out, pose=self.estimate.pose)


def test_a_localized_pose_inside_a_mapped_obstacle_counts_as_lost() -> None:
    # planning from inside the wall would fail (the start is occupied) and the mission with
    # it; the robot instead stops as a lost one, says why, and drives on once the pose is
    # off the wall again
    nav, robot = setup(WalledLocalizer(inside_calls=range(30, 130)), lost_turn_rad=0.0)
    drive(nav, robot, 30)
    nav.drain_events()
    spell = drive(nav, robot, 100)
    assert all(cmd == DriveCommand() for cmd in spell)
    state = nav.state()
    assert state.status == "moving" and state.zone == "lost"
    events = nav.drain_events()
    assert [e.kind for e in events] == ["lost"]
    assert "lies inside a mapped obstacle" in events[0].detail
    drive(nav, robot, 1)
    assert [e.kind for e in nav.drain_events()][:2] == ["relocalized", "replanned"]
    drive(nav, robot, 400)
    assert nav.status == "arrived", nav.reason
