"""``Reference``: a trajectory giving position, velocity, acceleration, heading, v, ω at any t."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """The reference state at one instant (world frame, SI units).

    Args:
        t_s: time since the start of the reference.
        x_m, y_m: position.
        vx_mps, vy_mps: velocity.
        ax_mps2, ay_mps2: acceleration.
        theta_rad: heading of the velocity (the path tangent).
        v_mps: speed along the path (≥ 0 for forward motion, < 0 when reversing).
        omega_radps: heading rate.
    """

    t_s: float
    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    ax_mps2: float
    ay_mps2: float
    theta_rad: float
    v_mps: float
    omega_radps: float

    @property
    def pose(self) -> Pose:
        """The reference pose (position and tangent heading)."""
        return Pose(self.x_m, self.y_m, self.theta_rad)


def sample_from_derivatives(
    t_s: float,
    p: tuple[float, float],
    dp: tuple[float, float],
    ddp: tuple[float, float],
    fallback_heading_rad: float,
    reverse: bool = False,
) -> ReferenceSample:
    """Build a sample from position and its first two time derivatives.

    The heading is the tangent direction (flipped by π when ``reverse``); where the speed
    vanishes the heading falls back to ``fallback_heading_rad`` and ω to 0.
    """
    vx, vy = dp
    ax, ay = ddp
    speed = math.hypot(vx, vy)
    if speed > 1e-9:
        heading = math.atan2(vy, vx)
        omega = (vx * ay - vy * ax) / (speed * speed)
    else:
        heading, omega = fallback_heading_rad, 0.0
    v = speed
    if reverse:
        heading += math.pi
        v = -speed
    return ReferenceSample(
        t_s, p[0], p[1], vx, vy, ax, ay, math.remainder(heading, 2 * math.pi), v, omega
    )


class Reference(ABC):
    """A time-indexed reference trajectory on [0, ``duration_s``].

    Before 0 it holds the start state and after ``duration_s`` the final position at rest.
    """

    @property
    @abstractmethod
    def duration_s(self) -> float:
        """Length of the reference in seconds."""

    @abstractmethod
    def sample(self, t_s: float) -> ReferenceSample:
        """The reference state at ``t_s`` (clamped to the reference's time span)."""

    @property
    def start_pose(self) -> Pose:
        """Pose at t = 0 (position and initial tangent)."""
        return self.sample(0.0).pose

    @property
    def end_pose(self) -> Pose:
        """Pose at the end."""
        return self.sample(self.duration_s).pose

    def sample_many(self, times_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rows ``[t, x, y, vx, vy, ax, ay, theta, v, omega]`` for each time."""
        out = np.empty((len(times_s), 10))
        for i, t in enumerate(times_s):
            s = self.sample(float(t))
            out[i] = (
                s.t_s,
                s.x_m,
                s.y_m,
                s.vx_mps,
                s.vy_mps,
                s.ax_mps2,
                s.ay_mps2,
                s.theta_rad,
                s.v_mps,
                s.omega_radps,
            )
        return out

    def length_m(self, step_s: float = 0.01) -> float:
        """Path length, by summing chords at ``step_s``."""
        n = max(2, int(math.ceil(self.duration_s / step_s)) + 1)
        rows = self.sample_many(np.linspace(0.0, self.duration_s, n))
        return float(np.hypot(np.diff(rows[:, 1]), np.diff(rows[:, 2])).sum())
