"""The motion guards: a robot backing toward what the map holds stops within its stopping
distance, keeping a clearance that covers its pose's error, whether or not it has rear sonars
(they miss a wall met at a grazing angle); one driving forward into a mapped wall stops too."""

import itertools
import math

import numpy as np
import pytest

from core.avoidance.costmap import ObstacleLayer
from core.control.predict import NOMINAL_LAG_S, DrivePredictor
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation
from core.nav.avoidance import CostmapAvoidance
from core.nav.config import NavigatorConfig
from core.nav.guards import (
    ARC_STEP_M,
    MIN_REVERSE_CLEARANCE_M,
    REVERSE_CLEARANCE_M,
    arc_blocked,
    braking_poses,
    braking_reach_m,
    clearance_kept_m,
    measured_drive,
    stopping_distance_m,
)
from core.robot import P3DX
from core.sim.plant import DiffDrivePlant


def room_with_wall_at_x(x_m: float) -> OccupancyGrid:
    """10 × 5 m at 0.05 m, a wall from x = 0 to ``x_m`` (the rest free)."""
    occ = np.zeros((100, 200), dtype=bool)
    occ[:, : round(x_m / 0.05)] = True
    return OccupancyGrid.from_array(occ, 0.05)


@pytest.fixture
def avoidance() -> CostmapAvoidance:
    grid = room_with_wall_at_x(1.5)
    return CostmapAvoidance(NavigatorConfig(), grid, ObstacleLayer(grid), P3DX)


@pytest.fixture(params=["front", "all"])
def sonar(request: pytest.FixtureRequest) -> tuple[tuple[float, float, float], ...]:
    """The front ring alone, or all 16 sonars (rear ones too)."""
    return P3DX.front_sonar_poses if request.param == "front" else P3DX.sonar_poses


def test_backing_toward_a_mapped_wall_stops_with_or_without_rear_sonars(
    avoidance: CostmapAvoidance, sonar: tuple[tuple[float, float, float], ...]
) -> None:
    # the footprint's back 0.25 m from the wall; at 0.5 m/s the robot needs ~0.6 m to stop
    obs = Observation(t_s=0.0, pose=Pose(2.0, 2.5, 0.0), v_mps=-0.5)
    cmd, stopped = avoidance.guard_reverse(DriveCommand(-0.5, 0.3), obs, sonar)
    assert stopped and cmd == DriveCommand(0.0, 0.3)  # the turn is left as it was


def test_backing_in_the_open_and_driving_forward_pass(
    avoidance: CostmapAvoidance, sonar: tuple[tuple[float, float, float], ...]
) -> None:
    far = Observation(t_s=0.0, pose=Pose(6.0, 2.5, 0.0), v_mps=-0.5)
    assert avoidance.guard_reverse(DriveCommand(-0.5, 0.3), far, sonar) == (
        DriveCommand(-0.5, 0.3), False)  # fmt: skip
    near = Observation(t_s=0.0, pose=Pose(2.0, 2.5, 0.0), v_mps=0.3)
    assert avoidance.guard_reverse(DriveCommand(0.3, 0.0), near, sonar) == (
        DriveCommand(0.3, 0.0), False)  # fmt: skip


def _reach_m(v_mps: float) -> float:
    """Where the guard's last checked pose lies behind the robot backing at ``v_mps``."""
    reach = stopping_distance_m(v_mps, P3DX.accel_mps2) + NavigatorConfig().speed_limits.margin_m
    return math.ceil((reach + 0.05) / ARC_STEP_M) * ARC_STEP_M


@pytest.mark.parametrize(("gap_m", "stops"), [(0.06, True), (0.14, False)])
def test_backing_keeps_the_reverse_clearance_beyond_the_footprint(
    avoidance: CostmapAvoidance,
    sonar: tuple[tuple[float, float, float], ...],
    gap_m: float,
    stops: bool,
) -> None:
    # at the last checked pose the footprint's back is gap_m from the wall (x = 1.5): 0.06 m
    # passed the old 0.02 m clearance but is within the localization error; 0.14 m is beyond
    x = 1.5 + P3DX.radius_m + _reach_m(0.1) + gap_m
    obs = Observation(t_s=0.0, pose=Pose(x, 2.5, 0.0), v_mps=-0.1)
    assert avoidance.guard_reverse(DriveCommand(-0.1, 0.0), obs, sonar)[1] is stops


def test_a_robot_beside_a_wall_may_back_along_it_but_not_toward_it(
    sonar: tuple[tuple[float, float, float], ...],
) -> None:
    occ = np.zeros((100, 200), dtype=bool)
    occ[:20, :] = True  # a wall along the bottom, y < 1 m
    grid = OccupancyGrid.from_array(occ, 0.05)
    guard = CostmapAvoidance(NavigatorConfig(), grid, ObstacleLayer(grid), P3DX)
    pose = Pose(5.0, 1.0 + P3DX.radius_m + 0.05, 0.0)  # 0.05 m beside it: inside the clearance
    assert clearance_kept_m(
        grid, pose, P3DX.radius_m, REVERSE_CLEARANCE_M, MIN_REVERSE_CLEARANCE_M
    ) == pytest.approx(0.04)
    obs = Observation(t_s=0.0, pose=pose, v_mps=-0.1)
    assert guard.guard_reverse(DriveCommand(-0.1, 0.0), obs, sonar) == (
        DriveCommand(-0.1, 0.0), False)  # fmt: skip
    # backing while turning so the tail swings toward the wall closes the gap: stopped
    toward = DriveCommand(-0.1, 0.3)  # backing (v < 0) with ω > 0 heads to -y, to the wall
    assert guard.guard_reverse(toward, obs, sonar)[1] is True


def test_the_reverse_clearance_is_the_full_one_in_the_open(avoidance: CostmapAvoidance) -> None:
    open_m = clearance_kept_m(
        avoidance.obstacles(), Pose(6.0, 2.5, 0.0), P3DX.radius_m, REVERSE_CLEARANCE_M, 0.02
    )
    assert open_m == pytest.approx(REVERSE_CLEARANCE_M)


def test_driving_forward_into_a_mapped_wall_stops_and_along_it_passes() -> None:
    occ = np.zeros((100, 200), dtype=bool)
    occ[:, 180:] = True  # a wall at x ≥ 9 m
    occ[:20, :] = True  # and one along the bottom, y < 1 m
    grid = OccupancyGrid.from_array(occ, 0.05)
    guard = CostmapAvoidance(NavigatorConfig(), grid, ObstacleLayer(grid), P3DX)
    stop_m = stopping_distance_m(0.5, P3DX.accel_mps2)  # 0.59 m at 0.5 m/s
    wall_front = 9.0 - P3DX.radius_m
    ahead = Observation(t_s=0.0, pose=Pose(wall_front - stop_m + 0.1, 3.0, 0.0), v_mps=0.5)
    assert guard.guard_forward(DriveCommand(0.5, 0.2), ahead) == (DriveCommand(0.0, 0.2), True)
    room = Observation(t_s=0.0, pose=Pose(wall_front - stop_m - 0.2, 3.0, 0.0), v_mps=0.5)
    assert guard.guard_forward(DriveCommand(0.5, 0.0), room)[1] is False
    # 0.01 m beside the bottom wall, driving along it: it keeps what it has and passes
    beside = Observation(t_s=0.0, pose=Pose(5.0, 1.0 + P3DX.radius_m + 0.01, 0.0), v_mps=0.5)
    assert guard.guard_forward(DriveCommand(0.5, 0.0), beside)[1] is False
    assert guard.guard_forward(DriveCommand(-0.5, 0.0), ahead)[1] is False  # backing: not its job


def test_the_braking_path_follows_the_ramping_turn_rate_not_the_commanded_arc() -> None:
    # turning left at 2 rad/s, told to turn right: the turn rate ramps at 1.75 rad/s², so the
    # robot keeps curving left while it brakes, away from the arc it is told to drive
    cmd = DriveCommand(0.6, -1.5)
    poses = braking_poses(Pose(), cmd, measured_drive((0.6, 2.0), cmd, P3DX))
    assert max(p.y for p in poses) > 0.6  # the commanded arc never leaves y < 0
    assert min(p.y for p in poses) > 0.0
    assert poses[-1].distance_to(poses[-2]) < 0.002  # it ends standing
    # straight on: it stands beyond the guard's stopping distance (which leaves out the
    # latency cycle and the command's own cycle) and on its line
    ahead = DriveCommand(0.5, 0.0)
    straight = braking_poses(Pose(), ahead, measured_drive((0.5, 0.0), ahead, P3DX))
    run_m = straight[-1].x
    assert stopping_distance_m(0.5, P3DX.accel_mps2) < run_m
    assert run_m < stopping_distance_m(0.5, P3DX.accel_mps2) + 2 * 0.1 * 0.5
    assert all(p.y == 0.0 for p in straight)
    assert straight[0].x >= ARC_STEP_M  # the first centimetres are left out


def test_the_navigators_drive_model_predicts_the_braking_of_an_accelerating_robot() -> None:
    # the plant from rest toward 0.6 m/s; at 0.34 m/s its set-point runs ahead of the measured
    # speed, which a model started from the measurement misses (14 cm short at the end)
    plant = DiffDrivePlant()
    drive = DrivePredictor(P3DX, 0.1, NOMINAL_LAG_S)
    cmd = DriveCommand(0.6, 0.3)
    obs = plant.step(DriveCommand())
    while obs.v_mps < 0.34:
        drive.observe(obs.left_mps, obs.right_mps)
        drive.send(cmd.v_mps, cmd.omega_radps)
        obs = plant.step(cmd)
    drive.observe(obs.left_mps, obs.right_mps)
    start = plant.odom_pose
    tracked = braking_poses(start, cmd, drive)
    guessed = braking_poses(start, cmd, measured_drive((obs.v_mps, obs.omega_radps), cmd, P3DX))
    plant.step(cmd)
    while plant.step(DriveCommand(0.0, cmd.omega_radps)).v_mps > 1e-4:
        pass
    end = plant.odom_pose
    assert end.distance_to(tracked[-1]) < 0.01
    assert end.distance_to(guessed[-1]) > 0.1


def test_a_turn_that_ramps_into_a_mapped_wall_stops_though_the_commanded_arc_is_clear() -> None:
    occ = np.zeros((100, 200), dtype=bool)
    occ[58:, :] = True  # a wall at y ≥ 2.9 m
    grid = OccupancyGrid.from_array(occ, 0.05)
    guard = CostmapAvoidance(NavigatorConfig(), grid, ObstacleLayer(grid), P3DX)
    pose, cmd = Pose(2.0, 2.0, 0.0), DriveCommand(0.6, -1.5)
    reach_m = stopping_distance_m(0.6, P3DX.accel_mps2)
    assert not arc_blocked(grid, pose, cmd, reach_m, P3DX.radius_m + 0.02)  # the arc is clear
    swinging = Observation(t_s=0.0, pose=pose, v_mps=0.6, omega_radps=2.0)
    assert guard.guard_forward(cmd, swinging) == (DriveCommand(0.0, -1.5), True)
    turning_right = Observation(t_s=0.0, pose=pose, v_mps=0.6, omega_radps=-1.5)
    assert guard.guard_forward(cmd, turning_right)[1] is False


@pytest.mark.parametrize(
    ("moving", "cmd"),
    [
        ((0.6, 2.0), DriveCommand(0.6, -1.5)),
        ((0.2, 0.0), DriveCommand(1.2, 0.0)),  # accelerating hard for the command's cycle
        ((1.2, -1.0), DriveCommand(0.01, 1.0)),
        ((0.05, 0.0), DriveCommand(0.3, 0.5)),
    ],
)
def test_the_braking_reach_bounds_the_braking_path(
    moving: tuple[float, float], cmd: DriveCommand
) -> None:
    drive = measured_drive(moving, cmd, P3DX)
    drive.send(0.6, 0.0)  # a command in flight other than this one
    poses = [Pose(), *braking_poses(Pose(), cmd, drive)]
    travelled_m = sum(a.distance_to(b) for a, b in itertools.pairwise(poses))
    reach_m = braking_reach_m(cmd, drive)
    assert travelled_m <= reach_m
    assert travelled_m > 0.5 * reach_m  # a bound, not a wild one


def test_a_robot_touching_a_mapped_wall_may_drive_away_from_it() -> None:
    occ = np.zeros((100, 200), dtype=bool)
    occ[:, :40] = True  # a wall at x < 2 m
    grid = OccupancyGrid.from_array(occ, 0.05)
    guard = CostmapAvoidance(NavigatorConfig(), grid, ObstacleLayer(grid), P3DX)
    pose = Pose(2.0 + P3DX.radius_m - 0.03, 2.5, 0.0)  # 3 cm into the wall, facing away
    assert grid.collides_circle(pose.x, pose.y, P3DX.radius_m)
    creeping = Observation(t_s=0.0, pose=pose, v_mps=1e-6)
    assert guard.guard_forward(DriveCommand(0.3, 0.0), creeping)[1] is False
    # but not along it: its braking path keeps touching the wall
    along = Observation(t_s=0.0, pose=Pose(pose.x, pose.y, math.pi / 2), v_mps=0.3)
    assert guard.guard_forward(DriveCommand(0.3, 0.0), along)[1] is True
