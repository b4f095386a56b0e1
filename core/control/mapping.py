"""The thesis' map from a commanded world velocity (Ẋ, Ẏ) to body speeds (v, ω) and wheels.

The thesis (eq. 25, 26, 33, 34) rotates (Ẋ, Ẏ) into the robot frame, takes
``v = √(Ẋ_R² + Ẏ_R²)`` and ``ω = atan(Ẏ_R / Ẋ_R)`` and converts to wheel speeds with its
eq. 34. Three things are wrong there (digest §3): ``v`` loses its sign, so a target behind
the robot is chased forwards; ``ω`` is an angle used as a rate (implicitly divided by 1 s);
and eq. 34 is not the inverse of the forward kinematics. The ``"sound"`` mapping keeps the
structure but fixes all three: ``v`` is the signed projection ``Ẋ_R`` (the robot slows when
the commanded direction is off its heading and backs up when it is behind), ``ω`` is the
heading error to the commanded direction (folded to ±90°, so reversing steers the right way)
times an explicit heading gain in 1/s, and the wheels come from the true inverse.
"""

from __future__ import annotations

import math
from typing import Literal

from core.messages import DriveCommand, WheelCommand
from core.robot import RobotModel, body_to_wheels, saturate_body, saturate_wheels

Mapping = Literal["sound", "thesis"]


def velocity_to_body(
    ux_mps: float, uy_mps: float, theta_rad: float, heading_gain_ps: float, mode: Mapping
) -> tuple[float, float]:
    """(v m/s, ω rad/s) that move a unicycle at heading ``theta_rad`` along (Ẋ, Ẏ).

    Args:
        ux_mps, uy_mps: commanded world-frame velocity.
        theta_rad: robot heading.
        heading_gain_ps: turn rate per radian of heading error (the thesis' implicit 1/s).
        mode: ``"sound"`` or the thesis' ``"thesis"`` (see the module docstring).
    """
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    fwd, left = c * ux_mps + s * uy_mps, -s * ux_mps + c * uy_mps
    if fwd == 0.0 and left == 0.0:
        return 0.0, 0.0
    # atan(left / fwd): the heading error to the commanded line of motion, in ±90°
    alpha = math.atan2(left, fwd)
    if alpha > math.pi / 2:
        alpha -= math.pi
    elif alpha < -math.pi / 2:
        alpha += math.pi
    if mode == "thesis":
        return math.hypot(fwd, left), heading_gain_ps * alpha
    return fwd, heading_gain_ps * alpha


def to_command(
    v_mps: float, omega_radps: float, model: RobotModel, wheels: Mapping
) -> DriveCommand | WheelCommand:
    """Saturate (v, ω) to the robot's limits (keeping curvature) and express it as a command.

    ``wheels="thesis"`` sends wheel speeds from the thesis' eq. 34 (with the model's track),
    clipped to the wheel limit; ``"sound"`` sends (v, ω).
    """
    v, w = saturate_body(v_mps, omega_radps, model)
    if wheels == "thesis":
        left, right = body_to_wheels(v_mps, omega_radps, model.track_m, mode="thesis")
        return WheelCommand(*saturate_wheels(left, right, model.max_wheel_speed_mps))
    return DriveCommand(v, w)


def saturation_ratio(v_mps: float, omega_radps: float, model: RobotModel) -> float:
    """How much :func:`saturate_body` shrinks (v, ω): 1 when within limits, < 1 when clipped."""
    v, w = saturate_body(v_mps, omega_radps, model)
    big = max(abs(v_mps), abs(omega_radps))
    return 1.0 if big == 0.0 else max(abs(v), abs(w)) / big
