"""References derived from others: moved to another frame, or replayed at another rate."""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.geometry import Pose, rotate, wrap_angle
from core.trajectory.reference import Reference, ReferenceSample


@dataclass(frozen=True)
class AnchoredReference(Reference):
    """``inner`` moved so that its frame's origin lies at ``anchor`` (rigid transform).

    Args:
        inner: a reference in its own frame (the thesis' shapes start at the origin, heading +x).
        anchor: where that frame's origin sits in the world.
    """

    inner: Reference
    anchor: Pose

    @property
    def duration_s(self) -> float:
        return self.inner.duration_s

    def sample(self, t_s: float) -> ReferenceSample:
        s = self.inner.sample(t_s)
        a = self.anchor
        x, y = a.transform_point(s.x_m, s.y_m)
        vx, vy = rotate(s.vx_mps, s.vy_mps, a.theta)
        ax, ay = rotate(s.ax_mps2, s.ay_mps2, a.theta)
        theta = wrap_angle(s.theta_rad + a.theta) if math.isfinite(s.theta_rad) else s.theta_rad
        return ReferenceSample(s.t_s, x, y, vx, vy, ax, ay, theta, s.v_mps, s.omega_radps)


@dataclass(frozen=True)
class RetimedReference(Reference):
    """``inner`` played at ``rate`` × real time around the instant ``t0_s``.

    ``sample(t)`` is ``inner`` at ``t0 + rate·(t − t0)`` with velocities scaled by ``rate`` and
    accelerations by ``rate²``: what a controller should track while the navigator slows the
    reference clock (rate 1 plays it as planned, 0 holds it as a point at rest).
    """

    inner: Reference
    t0_s: float
    rate: float

    @property
    def duration_s(self) -> float:
        return self.inner.duration_s

    def sample(self, t_s: float) -> ReferenceSample:
        r = self.rate
        s = self.inner.sample(self.t0_s + r * (t_s - self.t0_s))
        r2 = r * r
        return ReferenceSample(
            t_s, s.x_m, s.y_m, r * s.vx_mps, r * s.vy_mps, r2 * s.ax_mps2, r2 * s.ay_mps2,
            s.theta_rad, r * s.v_mps, r * s.omega_radps,
        )  # fmt: skip
