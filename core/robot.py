"""The differential-drive robot: geometry, limits, sonar poses and kinematics.

Sources of the P3-DX numbers (see ``docs`` of the project and the ARIA parameter file
``params/p3dx.p``, with its built-in twin ``ArRobotP3DX`` in ``src/ArRobotTypes.cpp``):

* radius 250 mm, width 425 mm, length 511 mm (front 210 mm, rear 301 mm from the centre of
  rotation), 16 sonars at the poses of :data:`P3DX_SONAR_POSES`: ARIA ``p3dx.p``.
* track 357 mm: derived from ARIA's ``DiffConvFactor`` 0.0056, whose rotational-velocity
  fallback ``rotvel = deg((R - L) / 2 * 0.0056)`` means ``ω = (v_R - v_L) / (1 / 0.0028 mm)``.
  The thesis used 0.275 m, which does not match the robot.
* wheel radius 97.5 mm (195 mm wheels), 1.2 m/s and 300 °/s, 9 kg, 17 kg payload: the P3-DX
  spec sheet, as quoted in the thesis (digest §2). ARIA's absolute caps (2200 mm/s, 500 °/s)
  are higher than what the robot sustains.
* acceleration 300 mm/s² and 100 °/s²: an assumption (the ARCOS factory values are not in
  our sources; ARIA's fallback without CONFIG is 1000 mm/s² and 100 °/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

from core.geometry import Pose, wrap_angle

InverseKinematics = Literal["sound", "thesis"]

#: Sonar poses of the P3-DX, (x_m forward, y_m left, heading_rad), sonars 0-7 front, 8-15 rear.
#: Source: ARIA ``params/p3dx.p`` (SonarUnit lines), in mm and degrees there.
P3DX_SONAR_POSES: tuple[tuple[float, float, float], ...] = tuple(
    (x_mm / 1000.0, y_mm / 1000.0, math.radians(th_deg))
    for x_mm, y_mm, th_deg in (
        (69, 136, 90),
        (114, 119, 50),
        (148, 78, 30),
        (166, 27, 10),
        (166, -27, -10),
        (148, -78, -30),
        (114, -119, -50),
        (69, -136, -90),
        (-157, -136, -90),
        (-203, -119, -130),
        (-237, -78, -150),
        (-255, -27, -170),
        (-255, 27, 170),
        (-237, 78, 150),
        (-203, 119, 130),
        (-157, 136, 90),
    )
)


@dataclass(frozen=True, slots=True)
class RobotModel:
    """Geometry and limits of a differential-drive robot (SI units).

    Args:
        name: model name.
        wheel_radius_m: drive wheel radius.
        track_m: distance between the two drive wheels' contact points.
        radius_m: radius of the circle that bounds the footprint (for planning).
        width_m: footprint width.
        length_front_m: footprint extent ahead of the centre of rotation.
        length_rear_m: footprint extent behind the centre of rotation.
        max_speed_mps: translational speed limit.
        max_rot_speed_radps: rotational speed limit.
        max_wheel_speed_mps: per-wheel speed limit.
        accel_mps2: translational acceleration and deceleration limit.
        rot_accel_radps2: rotational acceleration and deceleration limit.
        mass_kg: robot mass without payload.
        max_payload_kg: rated payload.
        sonar_poses: (x_m, y_m, heading_rad) of each sonar in the robot frame.
    """

    name: str
    wheel_radius_m: float
    track_m: float
    radius_m: float
    width_m: float
    length_front_m: float
    length_rear_m: float
    max_speed_mps: float
    max_rot_speed_radps: float
    max_wheel_speed_mps: float
    accel_mps2: float
    rot_accel_radps2: float
    mass_kg: float
    max_payload_kg: float
    sonar_poses: tuple[tuple[float, float, float], ...] = field(default=())

    @property
    def front_sonar_poses(self) -> tuple[tuple[float, float, float], ...]:
        """The sonars that face forward (x > 0 heading within ±90°)."""
        return tuple(p for p in self.sonar_poses if abs(p[2]) <= math.pi / 2 and p[0] > 0)


P3DX = RobotModel(
    name="p3dx",
    wheel_radius_m=0.0975,
    track_m=1.0 / 2.8,  # 0.357 m, from DiffConvFactor 0.0056 (see module docstring)
    radius_m=0.250,
    width_m=0.425,
    length_front_m=0.210,
    length_rear_m=0.301,
    max_speed_mps=1.2,
    max_rot_speed_radps=math.radians(300.0),
    max_wheel_speed_mps=1.2,
    accel_mps2=0.3,
    rot_accel_radps2=math.radians(100.0),
    mass_kg=9.0,
    max_payload_kg=17.0,
    sonar_poses=P3DX_SONAR_POSES,
)

#: The geometry the thesis used (L = 0.275 m, r = 0.095 m), kept for faithful reproductions.
P3DX_THESIS = replace(P3DX, name="p3dx-thesis", track_m=0.275, wheel_radius_m=0.095)


def wheels_to_body(v_left_mps: float, v_right_mps: float, track_m: float) -> tuple[float, float]:
    """Forward kinematics (thesis eq. 15, 18): wheel speeds → (v m/s, ω rad/s)."""
    return 0.5 * (v_right_mps + v_left_mps), (v_right_mps - v_left_mps) / track_m


def body_to_wheels(
    v_mps: float, omega_radps: float, track_m: float, mode: InverseKinematics = "sound"
) -> tuple[float, float]:
    """Inverse kinematics: (v m/s, ω rad/s) → (v_left, v_right) m/s.

    ``"sound"`` is the true inverse of :func:`wheels_to_body`. ``"thesis"`` reproduces the
    thesis' eq. 34 (v_R = v/2 + ω/L, v_L = v/2 − ω/L), which is *not* an inverse: it halves
    the speed and scales the turn rate by 2/L²; it exists only to replay the thesis.
    """
    if mode == "sound":
        half = 0.5 * omega_radps * track_m
        return v_mps - half, v_mps + half
    if mode == "thesis":
        return 0.5 * v_mps - omega_radps / track_m, 0.5 * v_mps + omega_radps / track_m
    raise ValueError(f"unknown inverse kinematics {mode!r}; use 'sound' or 'thesis'")


def saturate_wheels(
    v_left_mps: float, v_right_mps: float, max_wheel_speed_mps: float
) -> tuple[float, float]:
    """Scale both wheel speeds by one factor so neither exceeds the limit (keeps curvature)."""
    peak = max(abs(v_left_mps), abs(v_right_mps))
    if peak <= max_wheel_speed_mps or peak == 0.0:
        return v_left_mps, v_right_mps
    k = max_wheel_speed_mps / peak
    return v_left_mps * k, v_right_mps * k


def saturate_body(v_mps: float, omega_radps: float, model: RobotModel) -> tuple[float, float]:
    """Limit (v, ω) to the model's speed, turn-rate and per-wheel limits, keeping curvature."""
    k = 1.0
    if abs(v_mps) > model.max_speed_mps:
        k = min(k, model.max_speed_mps / abs(v_mps))
    if abs(omega_radps) > model.max_rot_speed_radps:
        k = min(k, model.max_rot_speed_radps / abs(omega_radps))
    v, w = v_mps * k, omega_radps * k
    left, right = body_to_wheels(v, w, model.track_m)
    left, right = saturate_wheels(left, right, model.max_wheel_speed_mps)
    return wheels_to_body(left, right, model.track_m)


def integrate_arc(pose: Pose, v_mps: float, omega_radps: float, dt_s: float) -> Pose:
    """Exact pose after driving (v, ω) constant for ``dt_s`` (an arc, or a line when ω = 0)."""
    return Pose(*integrate_arc_xyt(pose.x, pose.y, pose.theta, v_mps, omega_radps, dt_s))


def integrate_arc_xyt(
    x_m: float, y_m: float, theta_rad: float, v_mps: float, omega_radps: float, dt_s: float
) -> tuple[float, float, float]:
    """:func:`integrate_arc` on bare (x, y, θ) floats, for loops that integrate many steps
    (a :class:`Pose` per step costs more than the arithmetic)."""
    dtheta = omega_radps * dt_s
    if abs(dtheta) < 1e-9:
        # second-order expansion of the arc, exact to rounding for tiny turns
        mid = theta_rad + 0.5 * dtheta
        d = v_mps * dt_s
        return x_m + d * math.cos(mid), y_m + d * math.sin(mid), wrap_angle(theta_rad + dtheta)
    r = v_mps / omega_radps
    th1 = theta_rad + dtheta
    return (
        x_m + r * (math.sin(th1) - math.sin(theta_rad)),
        y_m - r * (math.cos(th1) - math.cos(theta_rad)),
        wrap_angle(th1),
    )
