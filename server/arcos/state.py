"""What the ARCOS client reports, in SI units: robot state per SIP and link events."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from core.geometry import Pose
from core.messages import Observation
from server.arcos.params import ArcosParams
from server.arcos.sip import FLAG_ESTOP, FLAG_MOTORS_ENABLED, Sip

LinkEventKind = Literal["connected", "lost", "reconnecting", "reconnected", "closed"]


@dataclass(frozen=True, slots=True)
class SonarReading:
    """One sonar echo.

    Args:
        index: sonar number (0-15 on a P3-DX).
        range_m: range from the transducer face along its axis; ``inf`` = no echo in range.
        sensor_pose: the transducer's pose in the robot frame (x forward, y left).
        t_s: host time the SIP carrying it arrived.
    """

    index: int
    range_m: float
    sensor_pose: Pose
    t_s: float


@dataclass(frozen=True, slots=True)
class RobotState:
    """The robot as one SIP reports it.

    Args:
        t_s: host monotonic time the SIP arrived.
        seq: SIPs received since this connection opened.
        pose: odometric pose as ARIA reports it (starts at 0, continues across reconnects).
        encoder_pose: the server's own odometry, unwrapped.
        left_mps: left wheel speed.
        right_mps: right wheel speed.
        v_mps: forward speed (mean of the wheels, as ARIA's getVel).
        omega_radps: turn rate (SIP rotvel trailer, else ARIA's wheel-speed estimate).
        battery_v: battery voltage.
        left_stalled: left motor stalled.
        right_stalled: right motor stalled.
        front_bumpers: front bumper switch bits.
        rear_bumpers: rear bumper switch bits.
        motors_enabled: the firmware's motors-on flag.
        estop: the e-stop flag.
        moving: the SIP was sent as 0x33.
        sonars: the latest reading of every sonar heard so far, by index.
        fired: indices of the sonars this SIP reported.
    """

    t_s: float
    seq: int
    pose: Pose
    encoder_pose: Pose
    left_mps: float
    right_mps: float
    v_mps: float
    omega_radps: float
    battery_v: float
    left_stalled: bool
    right_stalled: bool
    front_bumpers: int
    rear_bumpers: int
    motors_enabled: bool
    estop: bool
    moving: bool
    sonars: tuple[SonarReading, ...]
    fired: tuple[int, ...]

    @property
    def stalled(self) -> bool:
        """Either motor stalled."""
        return self.left_stalled or self.right_stalled

    def observation(self, sonar_count: int, t0_s: float = 0.0) -> Observation:
        """As a :class:`core.messages.Observation` (ranges ``inf`` for silent sonars)."""
        ranges = [math.inf] * sonar_count
        for s in self.sonars:
            if 0 <= s.index < sonar_count:
                ranges[s.index] = s.range_m
        return Observation(
            t_s=self.t_s - t0_s,
            pose=self.pose,
            v_mps=self.v_mps,
            omega_radps=self.omega_radps,
            left_mps=self.left_mps,
            right_mps=self.right_mps,
            stalled=self.stalled,
            sonar_ranges_m=tuple(ranges),
            battery_v=self.battery_v,
        )


@dataclass(frozen=True, slots=True)
class LinkEvent:
    """A change of the link's health, e.g. ``lost`` with what happened and what was done."""

    kind: LinkEventKind
    t_s: float
    detail: str


def state_from_sip(
    sip: Sip,
    params: ArcosParams,
    pose: Pose,
    encoder_pose: Pose,
    sonars: dict[int, SonarReading],
    seq: int,
    now_s: float,
) -> RobotState:
    """Convert one SIP to SI (the one place SIP units become SI on the client side).

    ``sonars`` holds the latest reading per sonar and is updated in place.
    """
    p = params
    fired = []
    for index, rng in sip.sonars:
        if 0 <= index < len(p.sonar_poses):  # ARIA drops unknown sonar numbers too
            sonars[index] = SonarReading(index, p.range_m(rng), Pose(*p.sonar_poses[index]), now_s)
            fired.append(index)
    if sip.rot_vel_x10 is not None:
        omega = math.radians(sip.rot_vel_x10 / 10.0)
    else:
        omega = p.rot_vel_from_wheels(sip.left_vel, sip.right_vel)
    left, right = p.vel_mps(sip.left_vel), p.vel_mps(sip.right_vel)
    return RobotState(
        t_s=now_s,
        seq=seq,
        pose=pose,
        encoder_pose=encoder_pose,
        left_mps=left,
        right_mps=right,
        v_mps=0.5 * (left + right),
        omega_radps=omega,
        battery_v=(sip.battery_dv or sip.battery) / 10.0,
        left_stalled=sip.left_stalled,
        right_stalled=sip.right_stalled,
        front_bumpers=sip.front_bumpers,
        rear_bumpers=sip.rear_bumpers,
        motors_enabled=bool(sip.flags & FLAG_MOTORS_ENABLED),
        estop=bool(sip.flags & FLAG_ESTOP),
        moving=sip.moving,
        sonars=tuple(sonars[i] for i in sorted(sonars)),
        fired=tuple(fired),
    )
