"""Drive UMBmark squares by odometry on any robot given as a step function.

The controller is the simplest that closes the loop on the odometric pose, as the robot in
Borenstein & Feng's test does: turn on the spot to each leg's heading, drive to the corner
along the leg, stop, and settle. Its own imprecision does not enter the result, because the
test compares the true end with the odometric one, not with the start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from core.calibration.umbmark import Direction, SquareNotCompleted, SquareRun, StepFn
from core.errors import InvalidParameter
from core.geometry import Pose, angle_diff
from core.messages import DriveCommand

#: Below these measured speeds the robot counts as standing (ARIA's "stopped": 4 mm/s, 1 °/s,
#: ``src/ArRobot.cpp``; we ask a little less so the end pose is final).
STOPPED_MPS = 0.002
STOPPED_RADPS = math.radians(0.5)
#: The order of each round of squares.
DIRECTIONS: tuple[Direction, ...] = ("cw", "ccw")


@dataclass(frozen=True)
class SquareOptions:
    """How the squares are driven.

    Args:
        side_m: side L of the square (the paper's 4 m).
        speed_mps: cruise speed on the legs.
        turn_rate_radps: peak turn rate at the corners.
        brake_mps2: deceleration the controller plans its stops with (below the firmware's,
            so the lag does not carry the robot past the corner).
        rot_brake_radps2: angular deceleration planned for the turns.
        heading_tol_rad: a turn is done within this heading error.
        corner_tol_m: a leg is done this close to its corner.
        lead_s: how far ahead the controller predicts the robot from its measured speed, to
            stop on the mark despite latency and wheel lag (the P3-DX: one 0.1 s cycle plus
            the thesis' 0.25 s lag).
        leg_timeout_s: robot time allowed per leg or turn before the run is abandoned.
    """

    side_m: float = 4.0
    speed_mps: float = 0.3
    turn_rate_radps: float = math.radians(30.0)
    brake_mps2: float = 0.2
    rot_brake_radps2: float = math.radians(60.0)
    heading_tol_rad: float = math.radians(0.3)
    corner_tol_m: float = 0.003
    lead_s: float = 0.35
    leg_timeout_s: float = 60.0

    def __post_init__(self) -> None:
        for name in (
            "side_m",
            "speed_mps",
            "turn_rate_radps",
            "brake_mps2",
            "rot_brake_radps2",
            "heading_tol_rad",
            "corner_tol_m",
            "lead_s",
            "leg_timeout_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameter(f"square option {name} must be positive; got {value}")


class GroundTruth(Protocol):
    """Where the robot really ended, relative to where it really started."""

    def mark_start(self, direction: Direction, index: int) -> None:
        """The robot stands at the start of square ``index``."""
        ...

    def end_position(self, direction: Direction, index: int) -> tuple[float, float]:
        """The true end (x, y) in metres, in the start frame: x along the first leg, y left."""
        ...


class PoseTruth:
    """Ground truth read from a true pose (the simulator's), as an operator would measure it.

    Args:
        true_pose: returns the robot's true pose now.
    """

    def __init__(self, true_pose: Callable[[], Pose]) -> None:
        self._true_pose = true_pose
        self._start = Pose()

    def mark_start(self, direction: Direction, index: int) -> None:
        """Remember the true start pose."""
        self._start = self._true_pose()

    def end_position(self, direction: Direction, index: int) -> tuple[float, float]:
        """The true end in the true start frame."""
        end = self._true_pose().relative_to(self._start)
        return end.x, end.y


class _Driver:
    """Sends commands and keeps the last observation and a per-leg clock."""

    def __init__(self, step: StepFn, options: SquareOptions) -> None:
        self.step_fn, self.o = step, options
        self.obs = step(DriveCommand())

    def send(self, v_mps: float, omega_radps: float, started_s: float, what: str) -> None:
        self.obs = self.step_fn(DriveCommand(v_mps, omega_radps))
        if self.obs.t_s - started_s > self.o.leg_timeout_s:
            raise SquareNotCompleted(
                f"{what} took longer than {self.o.leg_timeout_s:.0f} s (robot at "
                f"{self.obs.pose.x:.2f}, {self.obs.pose.y:.2f} m by odometry): is it blocked "
                "or stalled? Clear a 5 m × 5 m area on the side it turns to and retry"
            )

    def settle(self) -> None:
        """Command zero until the robot has stood still for two cycles."""
        t0, still = self.obs.t_s, 0
        while still < 2:
            self.send(0.0, 0.0, t0, "stopping")
            slow = abs(self.obs.v_mps) < STOPPED_MPS and abs(self.obs.omega_radps) < STOPPED_RADPS
            still = still + 1 if slow else 0

    def turn_to(self, heading_rad: float) -> None:
        """Turn on the spot to ``heading_rad`` (odometric), then settle."""
        o, t0 = self.o, self.obs.t_s
        while True:
            err = angle_diff(heading_rad, self.obs.pose.theta) - self.obs.omega_radps * o.lead_s
            if abs(err) < o.heading_tol_rad:
                break
            rate = min(
                o.turn_rate_radps, math.sqrt(2 * o.rot_brake_radps2 * abs(err)), 2 * abs(err)
            )
            self.send(0.0, math.copysign(max(rate, math.radians(1.0)), err), t0, "a corner turn")
        self.settle()

    def drive_to(self, corner: Pose) -> None:
        """Drive along ``corner``'s heading until the corner (odometric), then settle."""
        o, t0 = self.o, self.obs.t_s
        while True:
            here = self.obs.pose.relative_to(corner)  # x < 0 before the corner, y cross-track
            remaining = -here.x - self.obs.v_mps * o.lead_s
            if remaining < o.corner_tol_m:
                break
            v = min(o.speed_mps, math.sqrt(2 * o.brake_mps2 * remaining), 1.5 * remaining)
            omega = -1.0 * here.y - 1.5 * angle_diff(here.theta, 0.0)
            self.send(max(v, 0.005), omega, t0, "a straight leg")
        self.settle()


def drive_square(step: StepFn, direction: Direction, options: SquareOptions) -> Pose:
    """Drive one square by odometry; the odometric end pose relative to the start.

    The square starts along the robot's heading and turns left (``"ccw"``) or right.
    """
    if direction not in ("cw", "ccw"):
        raise InvalidParameter(f"direction must be 'cw' or 'ccw'; got {direction!r}")
    driver = _Driver(step, options)
    driver.settle()
    start = driver.obs.pose
    sign = 1.0 if direction == "ccw" else -1.0
    side = options.side_m
    corners = [(side, 0.0), (side, sign * side), (0.0, sign * side), (0.0, 0.0)]
    for k, (x, y) in enumerate(corners):
        heading = start.theta + sign * k * 0.5 * math.pi
        if k:
            driver.turn_to(heading)
        driver.drive_to(start.compose(Pose(x, y, sign * k * 0.5 * math.pi)))
    driver.turn_to(start.theta)
    return driver.obs.pose.relative_to(start)


def run_squares(
    step: StepFn,
    truth: GroundTruth,
    runs: int,
    options: SquareOptions = SquareOptions(),
    progress: Callable[[SquareRun], None] | None = None,
) -> tuple[SquareRun, ...]:
    """The bidirectional square test: ``runs`` squares each way, alternating cw and ccw.

    Args:
        step: the robot (a command in, the next observation out).
        truth: measures each true end in its start frame.
        runs: squares per direction (the paper uses 5).
        options: how to drive them.
        progress: called with each finished square.
    """
    if runs < 1:
        raise InvalidParameter(f"runs must be at least 1 per direction; got {runs}")
    done: list[SquareRun] = []
    for index in range(runs):
        for direction in DIRECTIONS:
            truth.mark_start(direction, index)
            odom = drive_square(step, direction, options)
            run = SquareRun(
                direction, index, (odom.x, odom.y), truth.end_position(direction, index)
            )
            done.append(run)
            if progress is not None:
                progress(run)
    return tuple(done)
