"""Ranges as the collision monitor should see them when obstacles walk toward the robot.

The monitor (:mod:`core.avoidance.monitor`) models a world that stands still; this shortens
each range by how far an approaching obstacle moves while the robot stops.

Per sonar the watch keeps the recent readings of one surface as *compensated* ranges, from
which the robot's own motion is taken out, and fits their slope over ``window_s``: toward the
sonar, above ``noise_mps``, it is how fast the surface itself comes nearer. Two ways to take
the motion out:

* an echo the map explains (no nearer than its predicted range minus ``explain_tol_m``) is
  compared with that prediction, ``range − predicted``: the prediction sweeps over the mapped
  surface exactly as the beam does while the robot turns;
* any other echo with the change a world point on the beam's axis would show: a point
  S + r·u fixed in the world, seen from a sonar at S heading u on a robot driving at (v, ω),
  changes its range at ``ṙ = −v cos θ − ω (S_x sin θ − S_y cos θ)`` (the robot-frame velocity
  of a world point is −v x̂ − ω ẑ × P, taken along u).

A reading that jumps by more than ``same_surface_m`` off its prediction (another surface came
into the cone), a change of the way it is compared, or no echo, starts a new history. The fit
over 5-6 readings 0.1 s apart has a noise of about 0.05 m/s for 1-2 cm of range noise.

Until session 15 the watch took one difference per cycle (its noise, about 0.2 m/s, smoothed)
and nothing at all while the robot turned faster than 0.3 rad/s, since a turning beam sweeps
over surfaces: the three contacts of seeds 1-1000 of ``carga bench missions`` (140, 804, 920)
were the aisles' walker meeting the front quarter of a robot that crept on, turning, at
0-0.22 m/s, its echoes 0.4 m/s nearer each second but beside the commanded arc.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core.avoidance.monitor import SpeedLimits

#: Readings over which a range rate is fitted (s) ...
WINDOW_S = 0.5
#: ... and fewer readings of one surface than this give no rate.
MIN_READINGS = 4
#: A reading this far (m) off its history's prediction is another surface.
SAME_SURFACE_M = 0.10
#: Echoes beyond this (m) are not watched: the monitor's concern is near.
MAX_RANGE_M = 2.5
#: An approach speed is capped here (m/s; a person walks at 1-1.5 m/s).
MAX_APPROACH_MPS = 1.5


def static_range_rate(sonar: tuple[float, float, float], v_mps: float, omega_radps: float) -> float:
    """The range rate (m/s) that a world point on the beam's axis shows from the robot's
    motion (see the module docstring)."""
    sx, sy, th = sonar
    return -v_mps * math.cos(th) - omega_radps * (sx * math.sin(th) - sy * math.cos(th))


class ApproachWatch:
    """Ranges shortened by how far an obstacle coming toward the robot moves while it stops.

    A person walking into the robot closes a range faster than the robot's own motion
    explains; that approach speed (per sonar, fitted, above a noise floor) times the time the
    robot needs to stop is taken off the range the monitor sees, so it stops early enough for
    both to meet at rest.

    Args:
        limits: the monitor's model (reaction time, deceleration, explain tolerance).
        noise_mps: approach speeds below this count as standing still.
    """

    def __init__(self, limits: SpeedLimits | None = None, noise_mps: float = 0.15) -> None:
        self.limits = limits or SpeedLimits()
        self.noise_mps = noise_mps
        # per sonar: (t_s, compensated range) of one surface; its last (t_s, range, offset,
        # whether it was compared with the map)
        self._history: dict[int, deque[tuple[float, float]]] = {}
        self._last: dict[int, tuple[float, float, float, bool]] = {}

    def update(
        self,
        t_s: float,
        ranges_m: Sequence[float],
        sonar_poses: Sequence[tuple[float, float, float]],
        v_mps: float,
        omega_radps: float = 0.0,
        mapped_m: Sequence[float] | NDArray[np.float64] | None = None,
    ) -> tuple[float, ...]:
        """This cycle's ranges as the monitor should see them, from the robot's measured
        speeds and (``mapped_m``) the map's predicted range per sonar."""
        lim = self.limits
        stop_s = lim.reaction_s + abs(v_mps) / lim.decel_mps2 + 0.3
        out = []
        for k, r in enumerate(ranges_m):
            speed = 0.0
            if k < len(sonar_poses):
                m = float(mapped_m[k]) if mapped_m is not None and k < len(mapped_m) else math.inf
                speed = self._approach(k, t_s, float(r), m, sonar_poses[k], v_mps, omega_radps)
            out.append(r - speed * stop_s if speed > 0.0 else r)
        return tuple(out)

    def _approach(
        self,
        k: int,
        t_s: float,
        r: float,
        mapped: float,
        sonar: tuple[float, float, float],
        v_mps: float,
        omega_radps: float,
    ) -> float:
        """Fold sonar ``k``'s reading into its history; its approach speed (m/s, 0: none)."""
        if not (math.isfinite(r) and r <= MAX_RANGE_M):
            self._history.pop(k, None)
            self._last.pop(k, None)
            return 0.0
        by_map = math.isfinite(mapped) and r >= mapped - self.limits.explain_tol_m
        hist, last = self._history.get(k), self._last.get(k)
        offset = mapped if by_map else 0.0
        if hist is not None and last is not None and t_s > last[0] and last[3] == by_map:
            if by_map:
                expected = last[1] + (mapped - last[2])
            else:
                offset = last[2] + static_range_rate(sonar, v_mps, omega_radps) * (t_s - last[0])
                expected = last[1] + (offset - last[2])
            if abs(r - expected) > SAME_SURFACE_M:
                hist = None
        else:
            hist = None
        if hist is None:
            hist = self._history[k] = deque()
            if not by_map:
                offset = 0.0
        hist.append((t_s, r - offset))
        self._last[k] = (t_s, r, offset, by_map)
        while hist[0][0] < t_s - WINDOW_S - 1e-9:
            hist.popleft()
        if len(hist) < MIN_READINGS:
            return 0.0
        t = np.array([h[0] for h in hist])
        c = np.array([h[1] for h in hist])
        t -= t.mean()
        speed = -float(t @ (c - c.mean())) / float(t @ t)
        return min(speed, MAX_APPROACH_MPS) if speed >= self.noise_mps else 0.0
