"""Per-robot ARCOS conversion factors: the only place protocol units become SI and back.

SIP fields are decoded with the factors of the parameter file for the subtype the server
reports (arcos-protocol.md §9.6, §10; AriaCoda ``params/p3dx.p``, ``params/p3dx-sh.p``):
p3dx sends x/y in units of 0.485 mm, p3dx-sh in mm; everything else is the same. Commands
are always mm, mm/s and degrees, whatever the factors.

Heading: ``p3dx.p`` writes AngleConvFactor 0.00153 rad/unit, which ARIA uses when it finds its
params directory; ARCOS firmware counts 4096 units per turn (2π/4096 = 0.0015340). We decode
a real robot with 2π/4096 and a simulator (SYNC2 name ``MobileSim``) with 0.00153, the factor
an ARIA client uses, which is the factor our sim-server encodes with (§9.7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from core.errors import RobotLinkError
from core.robot import P3DX_SONAR_POSES

#: ARIA's p3dx.p AngleConvFactor (rad per SIP heading unit).
ARIA_ANGLE_CONV = 0.00153
#: ARCOS firmware heading resolution: 4096 units per turn.
FIRMWARE_ANGLE_CONV = 2.0 * math.pi / 4096.0
#: SIP x/y are 15-bit; ARIA takes a per-SIP jump beyond ±4096 units for a wrap (§7.1).
POS_MASK = 0x7FFF
POS_MODULUS = 0x8000
POS_WRAP_THRESHOLD = 4096


@dataclass(frozen=True, slots=True)
class ArcosParams:
    """Conversion factors and geometry for one robot subtype.

    Args:
        subtype: ARIA subtype (``p3dx``, ``p3dx-sh``).
        dist_conv_mm: SIP x/y unit in mm (DistConvFactor).
        angle_conv_rad: SIP heading unit in rad (AngleConvFactor).
        vel_conv: SIP wheel-velocity unit in mm/s (VelConvFactor).
        range_conv: sonar range unit in mm (RangeConvFactor).
        diff_conv: DiffConvFactor, ARIA's rotation-rate fallback from wheel speeds.
        vel2_divisor_mmps: VEL2 unit in mm/s (Vel2Divisor).
        sonar_poses: (x_m, y_m, heading_rad) of each sonar in the robot frame.
        sonar_max_range_m: ranges at or beyond this mean "no echo" (ArSonarDevice: 5000 mm).
        max_vel_mps: ARIA's absolute translational cap without CONFIG (MaxVelocity).
        max_rot_vel_radps: ARIA's absolute rotational cap without CONFIG (MaxRVelocity).
    """

    subtype: str
    dist_conv_mm: float = 0.485
    angle_conv_rad: float = ARIA_ANGLE_CONV
    vel_conv: float = 1.0
    range_conv: float = 1.0
    diff_conv: float = 0.0056
    vel2_divisor_mmps: float = 20.0
    sonar_poses: tuple[tuple[float, float, float], ...] = P3DX_SONAR_POSES
    sonar_max_range_m: float = 5.0
    max_vel_mps: float = 2.2
    max_rot_vel_radps: float = math.radians(500.0)

    @property
    def track_m(self) -> float:
        """The wheel track DiffConvFactor implies (0.357 m for the P3-DX)."""
        return 2.0 / self.diff_conv / 1000.0

    # --- SIP fields → SI (client side) ---
    def dist_m(self, units: float) -> float:
        """SIP x/y units → metres."""
        return units * self.dist_conv_mm / 1000.0

    def angle_rad(self, units: float) -> float:
        """SIP heading units → radians."""
        return units * self.angle_conv_rad

    def vel_mps(self, units: float) -> float:
        """SIP wheel-velocity units → m/s."""
        return units * self.vel_conv / 1000.0

    def range_m(self, units: float) -> float:
        """Sonar range units → metres; ``inf`` when at or beyond the maximum range."""
        r = units * self.range_conv / 1000.0
        return math.inf if r >= self.sonar_max_range_m else r

    def rot_vel_from_wheels(self, left_units: float, right_units: float) -> float:
        """ARIA's rotation-rate fallback when the SIP has no rotvel trailer, rad/s."""
        return (right_units - left_units) * self.vel_conv / 2.0 * self.diff_conv

    # --- SI → SIP fields (server side) ---
    def dist_units(self, m: float) -> int:
        """Metres → 15-bit SIP x/y units (wrapping modulo 32768)."""
        return round(m * 1000.0 / self.dist_conv_mm) & POS_MASK

    def angle_units(self, rad: float) -> int:
        """Radians → signed SIP heading units, wrapped at ±π (exact for ARIA clients)."""
        wrapped = (rad + math.pi) % (2.0 * math.pi) - math.pi
        return round(wrapped / self.angle_conv_rad)

    def vel_units(self, mps: float) -> int:
        """m/s → SIP wheel-velocity units (signed 16-bit)."""
        return _clip16(round(mps * 1000.0 / self.vel_conv))

    def range_units(self, m: float) -> int:
        """Metres → sonar range units; ``inf`` or beyond becomes the maximum range."""
        m = min(m, self.sonar_max_range_m)
        return max(0, min(0xFFFF, round(m * 1000.0 / self.range_conv)))

    def vel2_units(self, mps: float) -> int:
        """m/s → VEL2 units (the caller clips to a signed byte)."""
        return round(mps * 1000.0 / self.vel2_divisor_mmps)

    def vel2_mps(self, units: int) -> float:
        """VEL2 units → m/s."""
        return units * self.vel2_divisor_mmps / 1000.0


def _clip16(v: int) -> int:
    return max(-32768, min(32767, v))


# --- command arguments: always mm, mm/s, degrees ---
def mm(m: float) -> int:
    """Metres (or m/s, m/s²) → integer millimetres for a command argument, clipped to int16."""
    return _clip16(round(m * 1000.0))


def deg(rad: float) -> int:
    """Radians (or rad/s) → integer degrees for a command argument, clipped to int16."""
    return _clip16(round(math.degrees(rad)))


P3DX_PARAMS = ArcosParams(subtype="p3dx")
P3DX_SH_PARAMS = ArcosParams(subtype="p3dx-sh", dist_conv_mm=1.0)
_BY_SUBTYPE = {p.subtype: p for p in (P3DX_PARAMS, P3DX_SH_PARAMS)}
SIM_NAME = "mobilesim"


def params_for(subtype: str, robot_name: str = "") -> ArcosParams:
    """The factors for a subtype (as SYNC2 reports it); the heading factor by peer kind.

    Raises:
        RobotLinkError: the subtype is unknown (ARIA fails the connection too).
    """
    base = _BY_SUBTYPE.get(subtype.lower())
    if base is None:
        known = ", ".join(sorted(_BY_SUBTYPE))
        raise RobotLinkError(
            f"unknown robot subtype {subtype!r} (known: {known}); pass ArcosParams for it"
        )
    if robot_name.lower() == SIM_NAME:
        return base
    return replace(base, angle_conv_rad=FIRMWARE_ANGLE_CONV)
