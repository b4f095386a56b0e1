"""A simulated ARCOS firmware: what a P3-DX's controller does with the commands it gets.

It owns a simulated robot (drive plant, world, sonar: ``core.sim``) and keeps the firmware's
state: motors on/off, sonar on/off, the velocity set-point (VEL + RVEL, VEL2) or a position
goal (MOVE, HEAD), the velocity caps (SETV/SETRV) and acceleration limits (SETA/SETRA), and
e-stop. :meth:`SimFirmware.step` is one SIP cycle. SI units throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal, Protocol

from core.geometry import Pose, angle_diff
from core.messages import DriveCommand, Observation, WheelCommand
from core.sim.plant import DiffDrivePlant
from server.motion import approach_speed

Mode = Literal["vel", "vel2", "move", "head"]


class SimBody(Protocol):
    """The simulated robot the firmware drives (``core.sim.robot.SimulatedRobot``)."""

    plant: DiffDrivePlant

    @property
    def true_pose(self) -> Pose:
        """Where the robot really is."""
        ...

    def reset(self, pose: Pose) -> None:
        """Put the robot at rest at ``pose`` (true and odometric)."""
        ...

    def step(self, cmd: DriveCommand | WheelCommand) -> Observation:
        """One cycle; the observation carries one sonar range per transducer."""
        ...


@dataclass(frozen=True, slots=True)
class FirmwareOptions:
    """Firmware behaviour (assumptions where ARCOS's values are not in our sources).

    Args:
        sonars_per_cycle: sonars reported per SIP, round robin (16 = all, every cycle).
        move_decel_frac: MOVE/HEAD brake at this fraction of the deceleration limit.
        move_gain_per_s: MOVE/HEAD proportional gain of the final approach.
        move_done_m: MOVE ends when this close and stopped.
        head_done_rad: HEAD ends when this close and stopped.
        estop_decel_mps2: deceleration of an e-stop (overrides the limit).
        ticks_per_mm: encoder ticks per mm of wheel travel (ENCODER packets).
    """

    sonars_per_cycle: int = 16
    move_decel_frac: float = 0.6
    move_gain_per_s: float = 1.2
    move_done_m: float = 0.002
    head_done_rad: float = math.radians(0.5)
    estop_decel_mps2: float = 3.0
    ticks_per_mm: float = 128.0


@dataclass(frozen=True, slots=True)
class FirmwareReport:
    """One cycle's outcome: what the SIP reports, plus the truth (for SIMSTAT and tests)."""

    obs: Observation
    true_pose: Pose
    sonars: tuple[tuple[int, float], ...]
    motors_enabled: bool
    sonar_enabled: bool
    estop: bool
    moving: bool
    heading_goal_rad: float
    encoder_ticks: tuple[int, int]


class SimFirmware:
    """The firmware of one simulated robot.

    Args:
        body: the simulated robot.
        start: true starting pose; odometry starts at (0, 0, 0), as after SIM_RESET.
        options: firmware behaviour.
    """

    def __init__(self, body: SimBody, start: Pose, options: FirmwareOptions | None = None) -> None:
        self.body = body
        self.start = start
        self.options = options or FirmwareOptions()
        self._plant_defaults = body.plant.options
        m = body.plant.model
        self.max_vel_mps = m.max_speed_mps
        self.max_rot_radps = m.max_rot_speed_radps
        self.reset()

    # --- state ---
    def reset(self) -> None:
        """SIM_RESET: back to the start at rest, odometry (0, 0, 0), motors off."""
        self.body.reset(Pose())
        self.body.plant.set_true_pose(self.start)
        self.body.plant.options = self._plant_defaults
        self.motors_enabled = False
        self.sonar_enabled = True
        self.estopped = False
        self._mode: Mode = "vel"
        self._v = self._w = 0.0
        self._wheels = (0.0, 0.0)
        self._goal = 0.0
        self._move_origin = Pose()
        self._heading_goal = 0.0
        self._sonar_next = 0
        self._ticks = [0.0, 0.0]
        self._last: Observation | None = None

    @property
    def odom_pose(self) -> Pose:
        """The firmware's odometry."""
        return self.body.plant.odom_pose

    def _set_plant(self, **changes: object) -> None:
        self.body.plant.options = replace(self.body.plant.options, **changes)  # type: ignore[arg-type]

    def _motion(self, nonzero: bool = True) -> None:
        """A new motion command (not a zero set-point) ends an e-stop's override."""
        if self.estopped and nonzero:
            self.estopped = False
            p = self._plant_defaults
            self._set_plant(decel_mps2=p.decel_mps2, rot_decel_radps2=p.rot_decel_radps2)

    # --- commands (SI) ---
    def enable(self, on: bool) -> None:
        """ENABLE: motors on or off (off also clears the set-point)."""
        self.motors_enabled = on
        if not on:
            self.stop()

    def set_vel(self, v_mps: float) -> None:
        """VEL."""
        self._motion(v_mps != 0.0)
        if self._mode != "vel":
            self._mode, self._w = "vel", 0.0
        self._v = v_mps
        self._set_plant(command_mode="vel_rvel")

    def set_rot_vel(self, omega_radps: float) -> None:
        """RVEL (and ROTATE)."""
        self._motion(omega_radps != 0.0)
        if self._mode != "vel":
            self._mode, self._v = "vel", 0.0
        self._w = omega_radps
        self._set_plant(command_mode="vel_rvel")

    def set_wheels(self, left_mps: float, right_mps: float) -> None:
        """VEL2."""
        self._motion(left_mps != 0.0 or right_mps != 0.0)
        self._mode, self._wheels = "vel2", (left_mps, right_mps)
        self._set_plant(command_mode="vel2")

    def move(self, distance_m: float) -> None:
        """MOVE: drive a relative distance along the current heading."""
        self._motion()
        self._mode, self._goal, self._move_origin = "move", distance_m, self.odom_pose
        self._set_plant(command_mode="vel_rvel")

    def head(self, heading_rad: float) -> None:
        """HEAD: turn to an absolute heading in the odometry frame."""
        self._motion()
        self._mode, self._heading_goal, self._v = "head", heading_rad, 0.0
        self._set_plant(command_mode="vel_rvel")

    def stop(self) -> None:
        """STOP: zero velocity at the deceleration limits."""
        self._mode, self._v, self._w = "vel", 0.0, 0.0

    def estop(self) -> None:
        """ESTOP: zero velocity, braking harder than the limit."""
        self.stop()
        self.estopped = True
        self._set_plant(
            decel_mps2=self.options.estop_decel_mps2, rot_decel_radps2=math.radians(1000)
        )

    def set_max_vel(self, v_mps: float) -> None:
        """SETV."""
        self.max_vel_mps = max(0.0, min(v_mps, self.body.plant.model.max_speed_mps))

    def set_max_rot_vel(self, omega_radps: float) -> None:
        """SETRV."""
        self.max_rot_radps = max(0.0, min(omega_radps, self.body.plant.model.max_rot_speed_radps))

    def set_accel(self, a_mps2: float) -> None:
        """SETA: positive sets the acceleration, negative the deceleration."""
        if a_mps2 > 0:
            self._set_plant(accel_mps2=a_mps2)
        elif a_mps2 < 0:
            self._set_plant(decel_mps2=-a_mps2)

    def set_rot_accel(self, a_radps2: float) -> None:
        """SETRA: positive sets the rotational acceleration, negative the deceleration."""
        if a_radps2 > 0:
            self._set_plant(rot_accel_radps2=a_radps2)
        elif a_radps2 < 0:
            self._set_plant(rot_decel_radps2=-a_radps2)

    def set_true_pose(self, pose: Pose) -> None:
        """SIM_SET_POSE: move the robot in the world; odometry is not changed."""
        self.body.plant.set_true_pose(pose)

    # --- one cycle ---
    def _command(self) -> DriveCommand | WheelCommand:
        o, pose = self.options, self.odom_pose
        moving = (
            self._last is not None and abs(self._last.v_mps) + abs(self._last.omega_radps) > 1e-3
        )
        plant = self.body.plant.options
        if not self.motors_enabled or self.estopped:
            return DriveCommand(0.0, 0.0)
        if self._mode == "vel2":
            return WheelCommand(*self._wheels)
        if self._mode == "move":
            origin = self._move_origin
            done = (pose.x - origin.x) * math.cos(origin.theta) + (pose.y - origin.y) * math.sin(
                origin.theta
            )
            err = self._goal - done
            if abs(err) < o.move_done_m and not moving:
                self.stop()
                return DriveCommand(0.0, 0.0)
            v = approach_speed(
                err, self.max_vel_mps, o.move_decel_frac * plant.decel_mps2, o.move_gain_per_s
            )
            return DriveCommand(v, 0.0)
        if self._mode == "head":
            err = angle_diff(self._heading_goal, pose.theta)
            if abs(err) < o.head_done_rad and not moving:
                self.stop()
                return DriveCommand(0.0, 0.0)
            w = approach_speed(
                err,
                self.max_rot_radps,
                o.move_decel_frac * plant.rot_decel_radps2,
                o.move_gain_per_s,
            )
            return DriveCommand(0.0, w)
        v = max(-self.max_vel_mps, min(self.max_vel_mps, self._v))
        w = max(-self.max_rot_radps, min(self.max_rot_radps, self._w))
        return DriveCommand(v, w)

    def step(self) -> FirmwareReport:
        """Advance one cycle and report it."""
        obs = self.body.step(self._command())
        self._last = obs
        dt = self.body.plant.options.cycle_s
        self._ticks[0] += obs.left_mps * dt * 1000.0 * self.options.ticks_per_mm
        self._ticks[1] += obs.right_mps * dt * 1000.0 * self.options.ticks_per_mm
        fired: tuple[tuple[int, float], ...] = ()
        n = len(obs.sonar_ranges_m)
        if self.sonar_enabled and n:
            k = min(n, self.options.sonars_per_cycle)
            idx = [(self._sonar_next + i) % n for i in range(k)]
            self._sonar_next = (self._sonar_next + k) % n
            fired = tuple((i, obs.sonar_ranges_m[i]) for i in idx)
        goal = self._heading_goal if self._mode == "head" else obs.pose.theta
        return FirmwareReport(
            obs=obs,
            true_pose=self.body.true_pose,
            sonars=fired,
            motors_enabled=self.motors_enabled,
            sonar_enabled=self.sonar_enabled,
            estop=self.estopped,
            moving=abs(obs.left_mps) + abs(obs.right_mps) > 1e-3,
            heading_goal_rad=goal,
            encoder_ticks=(int(self._ticks[0]), int(self._ticks[1])),
        )
