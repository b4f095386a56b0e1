"""Ranges as the collision monitor should see them when obstacles walk toward the robot.

The monitor (:mod:`core.avoidance.monitor`) models a world that stands still; this shortens
each range by how far an approaching obstacle moves while the robot stops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from core.avoidance.monitor import SpeedLimits


class ApproachWatch:
    """Ranges shortened by how far an obstacle coming toward the robot moves while it stops.

    The monitor's model is a world that stands still. A person walking into the robot closes
    each range faster than the robot's own motion explains; that excess closing speed (per
    sonar, smoothed, above a noise floor) times the time the robot needs to stop is taken off
    the range the monitor sees, so it stops early enough for both to meet at rest.
    """

    def __init__(self, limits: SpeedLimits | None = None, noise_mps: float = 0.15) -> None:
        self.limits = limits or SpeedLimits()
        self.noise_mps = noise_mps
        self._prev: tuple[float, tuple[float, ...]] | None = None
        self._closing: list[float] = []

    def update(
        self,
        t_s: float,
        ranges_m: Sequence[float],
        sonar_poses: Sequence[tuple[float, float, float]],
        v_mps: float,
        omega_radps: float = 0.0,
    ) -> tuple[float, ...]:
        """This cycle's ranges as the monitor should see them (the robot's measured speeds;
        while it turns the beams sweep over surfaces and range rates say nothing)."""
        ranges = tuple(ranges_m)
        prev, self._prev = self._prev, (t_s, ranges)
        if len(self._closing) != len(ranges):
            self._closing = [0.0] * len(ranges)
        if prev is None or not t_s > prev[0] or len(prev[1]) != len(ranges):
            return ranges
        dt = t_s - prev[0]
        lim = self.limits
        v = abs(v_mps)
        stop_s = lim.reaction_s + v / lim.decel_mps2 + 0.3
        out = []
        for k, ((_, _, th), r, r0) in enumerate(zip(sonar_poses, ranges, prev[1], strict=False)):
            steady = abs(omega_radps) < 0.3
            if steady and math.isfinite(r) and math.isfinite(r0) and abs(r0 - r) < 0.5:
                own = v_mps * math.cos(th)  # a still obstacle on the beam closes this fast
                self._closing[k] = 0.5 * self._closing[k] + 0.5 * ((r0 - r) / dt - own)
            else:
                self._closing[k] = 0.0
            extra = max(0.0, self._closing[k] - self.noise_mps)
            out.append(r - extra * stop_s if math.isfinite(r) else r)
        return tuple(out)
