"""Value types that cross the robot boundary: what is commanded and what the robot reports."""

from __future__ import annotations

from dataclasses import dataclass

from core.geometry import Pose


@dataclass(frozen=True, slots=True)
class DriveCommand:
    """A body-velocity command: forward speed (m/s) and turn rate (rad/s, counter-clockwise)."""

    v_mps: float = 0.0
    omega_radps: float = 0.0


@dataclass(frozen=True, slots=True)
class WheelCommand:
    """A per-wheel speed command (m/s), as ARCOS' VEL2 carries it."""

    left_mps: float = 0.0
    right_mps: float = 0.0


@dataclass(frozen=True, slots=True)
class Observation:
    """What the robot reports once per cycle (one SIP): its belief, not the truth.

    Args:
        t_s: robot time of the report.
        pose: odometric pose (integrated from the wheel encoders).
        v_mps: measured forward speed.
        omega_radps: measured turn rate.
        left_mps: measured left wheel speed.
        right_mps: measured right wheel speed.
        stalled: a motor stalled (the robot is pushing against something).
        sonar_ranges_m: one range per sonar (``inf`` where nothing echoed), may be empty.
        battery_v: battery voltage.
    """

    t_s: float
    pose: Pose
    v_mps: float = 0.0
    omega_radps: float = 0.0
    left_mps: float = 0.0
    right_mps: float = 0.0
    stalled: bool = False
    sonar_ranges_m: tuple[float, ...] = ()
    battery_v: float = 13.0
