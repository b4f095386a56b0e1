"""Ranges as the collision monitor should see them when obstacles walk toward the robot.

The monitor (:mod:`core.avoidance.monitor`) models a world that stands still; this shortens
each range by how far an approaching obstacle moves while the robot stops.

Per sonar the watch keeps the recent readings of one surface as *compensated* ranges, from
which the robot's own motion is taken out, and fits their slope over :data:`WINDOW_S`: toward
the sonar, above ``noise_mps``, it is how fast the surface itself comes nearer. The motion is
taken out with the change a world point on the beam's axis would show: a point S + r·u fixed
in the world, seen from a sonar at S heading u on a robot driving at (v, ω), changes its range
at ``ṙ = −v cos θ − ω (S_x sin θ − S_y cos θ)`` (the robot-frame velocity of a world point is
−v x̂ − ω ẑ × P, taken along u). This uses the odometry alone, so a correction of the
localized pose moves nothing.

A turning beam sweeps over a surface, and its nearest echo then changes in a way no single
point explains. For an echo the map explains (no nearer than its predicted range minus the
monitor's ``explain_tol_m``) the watch also fits ``range − predicted``, whose prediction
sweeps over the mapped surface as the beam does, and takes the smaller of the two speeds: a
person walking in comes nearer in both, a wall swept by a turning beam in one only (and a
correction of the localized pose, which moves the prediction, in the other only).

A reading off its history's prediction by more than :data:`SAME_SURFACE_M` plus what
:data:`MAX_APPROACH_MPS` covers in the time since the last one (another surface came into the
cone), or no echo, starts a new history. A fit over 4-6 readings 0.1 s apart has a noise of
about 0.05-0.09 m/s for 1-2 cm of range noise.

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
#: A reading this far (m) off its history's prediction, beyond what an approach at
#: :data:`MAX_APPROACH_MPS` covers since the last reading, is another surface.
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


class _Track:
    """One sonar's readings of one surface: (t_s, compensated range), and the last reading's
    time, range and compensation."""

    def __init__(self, t_s: float, r: float, offset: float) -> None:
        self.points: deque[tuple[float, float]] = deque([(t_s, r - offset)])
        self.t_s, self.r, self.offset = t_s, r, offset

    def follows(self, t_s: float, r: float, offset: float) -> bool:
        """Whether a reading at ``t_s`` of range ``r`` compensated by ``offset`` continues
        this surface (and then take it)."""
        if not t_s > self.t_s:
            return False
        expected = self.r + (offset - self.offset)
        if abs(r - expected) > SAME_SURFACE_M + MAX_APPROACH_MPS * (t_s - self.t_s):
            return False
        self.points.append((t_s, r - offset))
        self.t_s, self.r, self.offset = t_s, r, offset
        while self.points[0][0] < t_s - WINDOW_S - 1e-9:
            self.points.popleft()
        return True

    def approach_mps(self) -> float:
        """The least-squares slope of the compensated ranges, toward the sonar (m/s; NaN for
        too few readings)."""
        n = len(self.points)
        if n < MIN_READINGS:
            return math.nan
        # a handful of points per sonar and cycle, on the control loop: plain floats (numpy
        # arrays cost ten times as much at this size)
        t_mean = sum(p[0] for p in self.points) / n
        c_mean = sum(p[1] for p in self.points) / n
        stt = sct = 0.0
        for t, c in self.points:
            dt = t - t_mean
            stt += dt * dt
            sct += dt * (c - c_mean)
        return -sct / stt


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
        self._axis: dict[int, _Track] = {}  # per sonar, compensated by the odometry
        self._map: dict[int, _Track] = {}  # per sonar, against the map's prediction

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
        """Fold sonar ``k``'s reading into its tracks; its approach speed (m/s, 0: none)."""
        if not (math.isfinite(r) and r <= MAX_RANGE_M):
            self._axis.pop(k, None)
            self._map.pop(k, None)
            return 0.0
        axis = self._axis.get(k)
        if axis is None:
            axis = self._axis[k] = _Track(t_s, r, 0.0)
        else:
            offset = axis.offset + static_range_rate(sonar, v_mps, omega_radps) * (t_s - axis.t_s)
            if not axis.follows(t_s, r, offset):
                axis = self._axis[k] = _Track(t_s, r, 0.0)
        speed = axis.approach_mps()
        if math.isfinite(mapped) and r >= mapped - self.limits.explain_tol_m:
            by_map = self._map.get(k)
            if by_map is None or not by_map.follows(t_s, r, mapped):
                by_map = self._map[k] = _Track(t_s, r, mapped)
            along_map = by_map.approach_mps()
            if math.isfinite(along_map):  # too few readings yet: the axis alone
                speed = min(speed, along_map)
        else:
            self._map.pop(k, None)
        if not speed >= self.noise_mps:  # NaN included
            return 0.0
        return min(speed, MAX_APPROACH_MPS)
