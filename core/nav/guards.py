"""Small safety rules of the navigator that do not fit the collision monitor's sonar model.

* Reversing is checked against what the navigator knows (the map and the echoes it has
  marked), with a clearance that covers the localized pose's error: the robot backs blind.
* Driving forward is checked against the map alone (the sonars' monitor sees the rest),
  along the commanded arc and along the way the robot would brake from its measured motion.
* A robot without sonars behind its axle backs only over ground its footprint swept (its
  odometric trail): behind it may stand what it never saw.
* The impedance method reacts to the echoes the map does not explain (an option).
* An XY PID asked to back toward a target behind it turns to face it instead.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from core.control.predict import NOMINAL_LAG_S, DrivePredictor
from core.geometry import Pose, wrap_angle
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand
from core.robot import RobotModel, integrate_arc

#: Reaction time of the drive (one cycle of latency plus the wheel lag) for stopping distances.
REACTION_S = 0.35
#: Clearance (m) beyond the footprint that backing keeps from the map and the marked echoes.
#: The robot backs blind (the front ring sees nothing behind, the rear ring misses a wall met
#: at a grazing angle) on its localized pose, whose error in the randomized missions is about
#: 0.09 m at the 95th percentile; with 0.02 m, 6 of the 10 contacts in the first 1,000
#: missions of ``carga bench missions`` were made backing (session 14).
REVERSE_CLEARANCE_M = 0.10
#: The least clearance a reverse keeps where the robot already stands nearer than that (m).
MIN_REVERSE_CLEARANCE_M = 0.02
#: Clearance (m) beyond the footprint that driving forward keeps from the *map* (the sonars'
#: monitor sees what is ahead, but not a mapped corner met at a grazing angle); plans keep
#: 0.05 m (the inflation), so this only stops a robot that strays from its path toward a wall.
FORWARD_CLEARANCE_M = 0.02
#: The step (m) by which :func:`clearance_kept_m` looks for the clearance the robot has.
CLEARANCE_STEP_M = 0.02
#: A reverse arc of a robot without rear sonars may pass this far (m) from its swept trail's
#: poses (recorded every 2 cm; tracking a back-off leaves a few centimetres of error).
SWEPT_TOLERANCE_M = 0.06
#: Spacing of the poses checked along an arc (m).
ARC_STEP_M = 0.05
#: The drive's command cycle for :func:`braking_poses` (the P3-DX firmware's 100 ms SIP cycle).
DRIVE_CYCLE_S = 0.1


def stopping_distance_m(v_mps: float, accel_mps2: float) -> float:
    """How far a robot at ``v_mps`` runs before it stands still, braking at ``accel_mps2``."""
    v = max(0.0, v_mps)
    return v * REACTION_S + v * v / (2.0 * accel_mps2)


def arc_poses(pose: Pose, cmd: DriveCommand, reach_m: float) -> Iterator[Pose]:
    """The poses every :data:`ARC_STEP_M` along the arc of ``cmd`` (forward or back) from
    ``pose`` to ``reach_m`` and a step beyond (none for a turn on the spot), nearest first and
    lazily, so a check that meets an obstacle stops there."""
    if cmd.v_mps == 0:
        return
    sign = 1.0 if cmd.v_mps > 0 else -1.0
    kappa = cmd.omega_radps / cmd.v_mps
    for k in range(1, math.ceil(reach_m / ARC_STEP_M) + 1):
        yield integrate_arc(pose, sign, sign * kappa, k * ARC_STEP_M)


def measured_drive(
    moving: tuple[float, float], cmd: DriveCommand, model: RobotModel
) -> DrivePredictor:
    """A model of the drive started from the measured motion ``moving`` (v m/s, ω rad/s), set
    points and wheels alike, with ``cmd`` taken for the command in flight: for a caller that
    did not follow the commands sent. While the robot accelerates its set-point runs ahead of
    the measured speed, so the braking path comes out short (by 14 cm from 0.34 m/s toward
    0.6 m/s); the navigator keeps a model fed with every report and command instead."""
    drive = DrivePredictor(model, DRIVE_CYCLE_S, NOMINAL_LAG_S)
    drive.start_moving(moving[0], moving[1], (cmd.v_mps, cmd.omega_radps))
    return drive


def braking_poses(pose: Pose, cmd: DriveCommand, drive: DrivePredictor) -> list[Pose]:
    """Where the robot goes from ``pose`` when it is sent ``cmd`` for one cycle and then told
    to stop, keeping the command's turn rate: a pose per cycle after the robot's first
    :data:`ARC_STEP_M` of travel (as :func:`arc_poses` starts), until it stands, through
    ``drive``: the command in flight, the acceleration ramps and the wheels' lag.

    The commanded arc is not the way the robot drives while its turn rate ramps (1.75 rad/s²
    on a P3-DX): shift seed 1's leg 108 swung its command from +4 to -1.5 rad/s at 0.6 m/s,
    and the robot ran the straight stretch between the arcs into a mapped rack. The first few
    centimetres are left out so that a robot whose disc already touches the map (a pose error
    beside a wall) may still drive away from it.
    """
    m = drive.model
    top_mps = _top_speed_mps(cmd, drive)
    cycles = drive.latency + 1 + math.ceil((top_mps / m.accel_mps2 + 4.0 * drive.lag_s) / drive.dt)
    future = [(cmd.v_mps, cmd.omega_radps)] + [(0.0, cmd.omega_radps)] * cycles
    out, last, travel_m = [], pose, 0.0
    for p in drive.trace(pose, future):
        step_m = p.distance_to(last)
        travel_m += step_m
        if travel_m >= ARC_STEP_M and step_m > 1e-3:
            out.append(p)
        last = p
    return out


def braking_reach_m(cmd: DriveCommand, drive: DrivePredictor) -> float:
    """A bound (m) on how far the robot's centre travels along :func:`braking_poses`: the
    set-point ramps toward the command in flight and ``cmd`` for a cycle each, then to 0, and
    the wheels' first-order lag adds at most the fastest speed × the lag time constant."""
    top_mps, m = _top_speed_mps(cmd, drive), drive.model
    ramp_s = (drive.latency + 1) * drive.dt
    return top_mps * (ramp_s + drive.lag_s) + top_mps * top_mps / (2.0 * m.accel_mps2)


def _top_speed_mps(cmd: DriveCommand, drive: DrivePredictor) -> float:
    """The fastest forward or backward speed the set-point or the wheels reach on the way of
    :func:`braking_poses`."""
    s = drive.state
    now_mps = max(abs(s.v_set), 0.5 * abs(s.left + s.right))
    wanted_mps = max([abs(cmd.v_mps)] + [abs(v) for v, _ in drive.pending])
    ramp_mps = (drive.latency + 1) * drive.model.accel_mps2 * drive.dt
    return max(now_mps, min(wanted_mps, abs(s.v_set) + ramp_mps))


def arc_blocked(
    grid: OccupancyGrid, pose: Pose, cmd: DriveCommand, reach_m: float, radius_m: float
) -> bool:
    """Whether driving along the arc of ``cmd`` (forward or back) for ``reach_m`` meets
    ``grid`` with a disc of ``radius_m``."""
    return any(grid.collides_circle(p.x, p.y, radius_m) for p in arc_poses(pose, cmd, reach_m))


def sees_behind(sonar: Sequence[tuple[float, float, float]]) -> bool:
    """Whether any sonar of ``sonar`` (x, y, θ on the robot) sits behind the axle (x < 0): the
    P3-DX's rear ring; its front ring alone sees nothing behind the robot."""
    return any(s[0] < 0 for s in sonar)


def clearance_kept_m(
    grid: OccupancyGrid, pose: Pose, radius_m: float, wanted_m: float, floor_m: float
) -> float:
    """The clearance beyond a disc of ``radius_m`` that a move from ``pose`` keeps:
    ``wanted_m``, or, where the robot already stands nearer to ``grid``'s obstacles, about
    what it has now (rounded down to a step of :data:`CLEARANCE_STEP_M`, at least
    ``floor_m``), so it can still move off along a wall it stands beside, but not more than a
    step closer to it."""
    top, low = round(wanted_m / CLEARANCE_STEP_M), round(floor_m / CLEARANCE_STEP_M)
    for k in range(top, low, -1):
        m = round(k * CLEARANCE_STEP_M, 6)
        if not grid.collides_circle(pose.x, pose.y, radius_m + m):
            return m
    return floor_m


def unexplained(
    ranges_m: Sequence[float], expected_m: NDArray[np.float64], tol_m: float
) -> tuple[float, ...]:
    """The ranges with every echo the map explains (no nearer than predicted less ``tol_m``)
    set to ``inf``."""
    return tuple(
        math.inf if k < len(expected_m) and r >= expected_m[k] - tol_m else r
        for k, r in enumerate(ranges_m)
    )


def face_first(velocity: tuple[float, float], theta_rad: float) -> DriveCommand:
    """Turn on the spot toward a commanded world velocity (1.5 rad/s per rad, at most 1)."""
    turn = wrap_angle(math.atan2(velocity[1], velocity[0]) - theta_rad)
    return DriveCommand(0.0, max(-1.0, min(1.0, 1.5 * turn)))
