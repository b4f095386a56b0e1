"""The odometry motion model: how far each hypothesis moved, given what the encoders said.

Thrun, Burgard and Fox, *Probabilistic Robotics* (2005), ``sample_motion_model_odometry``:
the odometric step between two poses is split into a turn (rot1), a straight move (trans)
and a second turn (rot2); each part gets zero-mean Gaussian noise whose *variance* grows
with the motion (``sample(b²)`` in the book), then the noisy step is applied to every particle
in its own frame. Two details follow Nav2's differential model (``nav2_amcl``
``differential_motion_model.cpp``): below 1 cm of travel rot1 is taken as 0 (a turn on the
spot has no meaningful direction of travel), and a step driven backwards gets the rotation
noise of the equivalent forward step (rot1 near π is not a half turn).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter
from core.geometry import Pose, wrap_angle, wrap_angles

#: Below this travel a step is a turn on the spot (Nav2's differential model uses 1 cm).
MIN_TRAVEL_FOR_HEADING_M = 0.01


@dataclass(frozen=True, slots=True)
class MotionNoise:
    """The four noise parameters of the odometry motion model (variances per squared motion).

    Defaults cover the ``uncalibrated`` plant with a margin, measured on the warehouse loop
    (``bench/localization_speed.py``): about 7 % 1σ of each rotation (the 1.5 % track error
    and the encoder noise), 3 % of the distance and 2.2° of heading per metre driven (the
    0.3 % wheel-diameter error curves 0.5°/m). The localization notes' wider start (§6: 10 %
    and 3.6°/m, SONARNL's 5 % and 2.5°/m widened) let the cloud random-walk along the aisles,
    where the sonars see only side walls: error p95 0.11–0.13 m against 0.09–0.10 m.

    Args:
        rot_from_rot: α1, heading variance per squared rotation (rad²/rad²).
        rot_from_trans: α2, heading variance per squared distance (rad²/m²).
        trans_from_trans: α3, distance variance per squared distance (m²/m²).
        trans_from_rot: α4, distance variance per squared rotation (m²/rad²).
    """

    rot_from_rot: float = 0.005
    rot_from_trans: float = 0.0015
    trans_from_trans: float = 0.001
    trans_from_rot: float = 0.002

    def __post_init__(self) -> None:
        for name in ("rot_from_rot", "rot_from_trans", "trans_from_trans", "trans_from_rot"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InvalidParameter(
                    f"motion noise {name} must be a variance ≥ 0; got {value} "
                    "(0 trusts the odometry exactly)"
                )


@dataclass(frozen=True, slots=True)
class OdometryStep:
    """One odometric step in the rot1–trans–rot2 form (rad, m, rad)."""

    rot1_rad: float
    trans_m: float
    rot2_rad: float

    @staticmethod
    def between(odom_from: Pose, odom_to: Pose) -> OdometryStep:
        """The step that takes the odometric pose ``odom_from`` to ``odom_to``."""
        dx, dy = odom_to.x - odom_from.x, odom_to.y - odom_from.y
        trans = math.hypot(dx, dy)
        rot1 = (
            0.0
            if trans < MIN_TRAVEL_FOR_HEADING_M
            else wrap_angle(math.atan2(dy, dx) - odom_from.theta)
        )
        rot2 = wrap_angle(odom_to.theta - odom_from.theta - rot1)
        return OdometryStep(rot1, trans, rot2)

    def noise_std(self, noise: MotionNoise) -> tuple[float, float, float]:
        """Standard deviations of (rot1, trans, rot2) under ``noise``."""
        r1, r2 = _forward_equivalent(self.rot1_rad), _forward_equivalent(self.rot2_rad)
        t2 = self.trans_m * self.trans_m
        sd_rot1 = math.sqrt(noise.rot_from_rot * r1 * r1 + noise.rot_from_trans * t2)
        sd_trans = math.sqrt(
            noise.trans_from_trans * t2 + noise.trans_from_rot * (r1 * r1 + r2 * r2)
        )
        sd_rot2 = math.sqrt(noise.rot_from_rot * r2 * r2 + noise.rot_from_trans * t2)
        return sd_rot1, sd_trans, sd_rot2


def _forward_equivalent(rot_rad: float) -> float:
    """The smaller of the turn and the turn of the same step driven the other way."""
    a = abs(wrap_angle(rot_rad))
    return min(a, math.pi - a)


def sample_odometry_motion(
    particles: NDArray[np.float64],
    odom_from: Pose,
    odom_to: Pose,
    noise: MotionNoise,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Move every particle by a noisy copy of the odometric step ``odom_from → odom_to``.

    Deterministic for the generator's state: it draws one (N, 3) block of standard normals.
    With all four parameters 0 every particle moves exactly as the odometry did (in its own
    frame).

    Args:
        particles: (N, 3) map poses (x m, y m, θ rad); not modified.
        odom_from: odometric pose at the particles' time.
        odom_to: odometric pose now.
        noise: the α parameters.
        rng: the generator the noise is drawn from.

    Returns:
        (N, 3) moved particles, headings wrapped to [-π, π).
    """
    step = OdometryStep.between(odom_from, odom_to)
    sd = np.array(step.noise_std(noise), dtype=np.float64)
    n = particles.shape[0]
    draws = rng.standard_normal((n, 3)) * sd if n else np.zeros((0, 3))
    rot1 = step.rot1_rad + draws[:, 0]
    trans = step.trans_m + draws[:, 1]
    rot2 = step.rot2_rad + draws[:, 2]
    return _apply(particles, rot1, trans, rot2)


def _apply(
    particles: NDArray[np.float64],
    rot1: NDArray[np.float64] | float,
    trans: NDArray[np.float64] | float,
    rot2: NDArray[np.float64] | float,
) -> NDArray[np.float64]:
    out = np.empty_like(particles)
    heading = particles[:, 2] + rot1
    out[:, 0] = particles[:, 0] + trans * np.cos(heading)
    out[:, 1] = particles[:, 1] + trans * np.sin(heading)
    out[:, 2] = wrap_angles(heading + rot2)
    return out


def apply_odometry_motion(
    particles: NDArray[np.float64], odom_from: Pose, odom_to: Pose
) -> NDArray[np.float64]:
    """Move every particle exactly as the odometry moved (no noise), in its own frame."""
    step = OdometryStep.between(odom_from, odom_to)
    return _apply(particles, step.rot1_rad, step.trans_m, step.rot2_rad)
