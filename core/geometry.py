"""Planar poses, angle wrapping and frame transforms (SI units: metres, radians)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * math.pi


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-π, π)."""
    return (angle_rad + math.pi) % TWO_PI - math.pi


def wrap_angles(angles_rad: ArrayLike) -> NDArray[np.float64]:
    """Vectorised :func:`wrap_angle` for an array of angles in radians."""
    a = np.asarray(angles_rad, dtype=np.float64)
    return np.asarray((a + math.pi) % TWO_PI - math.pi, dtype=np.float64)


def angle_diff(a_rad: float, b_rad: float) -> float:
    """Signed smallest rotation from ``b`` to ``a`` in [-π, π)."""
    return wrap_angle(a_rad - b_rad)


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose: position (m) and heading (rad, counter-clockwise from +x).

    Args:
        x: position along the world x axis in metres.
        y: position along the world y axis in metres.
        theta: heading in radians; kept as given (wrap with :meth:`wrapped`).
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def compose(self, other: Pose) -> Pose:
        """``self ⊕ other``: ``other`` expressed in this pose's frame, moved to the world frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def inverse(self) -> Pose:
        """The pose ``p`` such that ``self.compose(p)`` is the identity."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def relative_to(self, frame: Pose) -> Pose:
        """This pose expressed in ``frame`` (``frame⁻¹ ⊕ self``)."""
        return frame.inverse().compose(self)

    def carried(self, odom_then: Pose, odom_now: Pose) -> Pose:
        """This (map) pose moved as the odometry moved from ``odom_then`` to ``odom_now``
        (``self ⊕ (odom_then⁻¹ ⊕ odom_now)``): where it is now, if it was right then."""
        return self.compose(odom_now.relative_to(odom_then))

    def transform_point(self, x_m: float, y_m: float) -> tuple[float, float]:
        """Map a point given in this pose's frame to the world frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return self.x + c * x_m - s * y_m, self.y + s * x_m + c * y_m

    def distance_to(self, other: Pose) -> float:
        """Euclidean distance between the two positions in metres."""
        return math.hypot(other.x - self.x, other.y - self.y)

    def wrapped(self) -> Pose:
        """The same pose with its heading wrapped to [-π, π)."""
        return Pose(self.x, self.y, wrap_angle(self.theta))

    def as_array(self) -> NDArray[np.float64]:
        """``[x, y, theta]`` as a float array."""
        return np.array([self.x, self.y, self.theta], dtype=np.float64)

    @staticmethod
    def from_array(values: ArrayLike) -> Pose:
        """Build a pose from ``[x, y]`` or ``[x, y, theta]``."""
        v = np.asarray(values, dtype=np.float64).ravel()
        if v.size not in (2, 3):
            raise ValueError(f"a pose needs 2 or 3 numbers (x, y[, theta]); got {v.size}")
        return Pose(float(v[0]), float(v[1]), float(v[2]) if v.size == 3 else 0.0)


def rotate(x: float, y: float, angle_rad: float) -> tuple[float, float]:
    """Rotate the vector (x, y) counter-clockwise by ``angle_rad``."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return c * x - s * y, s * x + c * y


def transform_points(pose: Pose, points_m: ArrayLike) -> NDArray[np.float64]:
    """Map an (N, 2) array of points from the pose's frame to the world frame."""
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    out = np.empty_like(p)
    out[:, 0] = pose.x + c * p[:, 0] - s * p[:, 1]
    out[:, 1] = pose.y + s * p[:, 0] + c * p[:, 1]
    return out


def apart_from_previous(points: ArrayLike, tol_m: float = 1e-9) -> NDArray[np.bool_]:
    """Which of ``points`` (N, ≥ 2; x, y first) lie more than ``tol_m`` from the one before
    (the first always): the mask that drops repeated points from a path."""
    p = np.asarray(points, dtype=np.float64)
    step = np.hypot(*np.diff(p[:, :2], axis=0).T)
    return np.concatenate(([True], step > tol_m))
