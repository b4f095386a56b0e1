"""The collision monitor: slow down so the robot can always stop short of the nearest echo.

Like Nav2's collision monitor in its "approach" mode: each sonar echo is a point somewhere on
the arc of its cone; the monitor asks how far the robot can drive along its commanded arc
(curvature ω / v) before its footprint, grown by a margin, would touch the nearest such point,
and caps the forward speed at the speed from which it can still stop in that distance, given
the reaction time (command latency plus wheel lag) and the deceleration limit. Below a stop
distance forward motion stops; turning on the spot stays allowed. Echoes beside the path of
the footprint do not slow it, so a robot passes walls and parked obstacles at full speed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.geometry import wrap_angles
from core.messages import DriveCommand
from core.robot import P3DX


@dataclass(frozen=True)
class SpeedLimits:
    """The collision monitor's model.

    Args:
        radius_m: footprint radius (the P3-DX's bounding circle).
        margin_m: the footprint is grown by this (sonar range noise, odometry).
        stop_m: below this free travel forward motion stops.
        slow_m: free travel beyond this does not limit the speed at all.
        decel_mps2: deceleration the robot can count on.
        reaction_s: time from an echo to the wheels slowing (latency and wheel lag).
        cone_rad: the sonar's beam opening; the echo may lie anywhere on its arc.
        arc_points: points sampled on each echo's arc.
        blind_reverse_mps: reversing speed cap without sonars behind the axle.
        explain_tol_m: an echo no nearer than the map predicts minus this is the mapped surface.
        own_arc_m: an echo nearer than this, or (for a sonar within ``ahead_rad`` of the way
            the robot moves) than the distance it needs to stop from its measured speed
            (:meth:`stopping_m`), keeps its own arc even when the map explains it: that close,
            a few centimetres of pose error move the surface the map predicts by tens of
            degrees around the cone, and the robot has no room left to find out. Mission seed
            36 of ``carga bench missions``: an explained echo 0.11 m from a front-left sonar,
            checked at the map's point beside the path, let the robot drive into a rack 8 cm
            from where its estimate put it; with the fixed 0.3 m alone two legs of the 200-leg
            shift drove into racks at 0.4 m/s, turning; the stopping distance for the side
            sonars too lost 4 of the 200 missions and hit once.
        ahead_rad: see ``own_arc_m``.
        pass_margin_m: the slowdown zone: where the footprint grown by this would touch an
            echo within ``pass_ahead_m``, the speed is capped at ``pass_speed_mps`` (a robot
            that brushes past an obstacle has no room for a tracking error at full speed).
        pass_ahead_m: see ``pass_margin_m``.
        pass_speed_mps: see ``pass_margin_m``.
        brake_margin_mps: a robot faster than the safe speed of the arc it is on by more than
            this is told to stop at once.
    """

    radius_m: float = P3DX.radius_m
    margin_m: float = 0.03
    stop_m: float = 0.06
    slow_m: float = 2.0
    decel_mps2: float = 0.3
    reaction_s: float = 0.35
    cone_rad: float = math.radians(30.0)
    arc_points: int = 5
    blind_reverse_mps: float = 0.15
    explain_tol_m: float = 0.20
    own_arc_m: float = 0.3
    ahead_rad: float = math.radians(35.0)
    pass_margin_m: float = 0.12
    pass_ahead_m: float = 0.6
    pass_speed_mps: float = 0.3
    brake_margin_mps: float = 0.05

    def __post_init__(self) -> None:
        if not (self.decel_mps2 > 0 and self.reaction_s >= 0 and self.slow_m > self.stop_m >= 0):
            raise ValueError("need decel_mps2 > 0, reaction_s ≥ 0 and slow_m > stop_m ≥ 0")

    def stopping_m(self, v_mps: float) -> float:
        """Distance (m) the robot covers stopping from ``v_mps`` (the inverse of
        :meth:`safe_speed`, ``stop_m`` included)."""
        v = abs(v_mps)
        return self.stop_m + v * self.reaction_s + v * v / (2.0 * self.decel_mps2)

    def safe_speed(self, free_m: float) -> float:
        """Fastest speed (m/s) from which the robot stops within ``free_m`` less ``stop_m``."""
        room = free_m - self.stop_m
        if room <= 0:
            return 0.0
        a, t = self.decel_mps2, self.reaction_s
        return a * (math.sqrt(t * t + 2.0 * room / a) - t)


@dataclass(frozen=True, slots=True)
class Limited:
    """A command after the collision monitor: the command, its speed factor and the zone.

    ``free_m`` is the free travel along the commanded arc (``inf`` when nothing is in the way).
    """

    command: DriveCommand
    scale: float
    zone: str  # "clear", "slow" or "stop"
    free_m: float = math.inf


@lru_cache(maxsize=8)
def _arc_offsets(cone_rad: float, arc_points: int) -> NDArray[np.float64]:
    """Angles (rad, off the beam's axis) of the points sampled on an echo's arc."""
    if arc_points > 1:
        return np.linspace(-0.5 * cone_rad, 0.5 * cone_rad, arc_points)
    return np.zeros(1)


def echo_points(
    ranges_m: Sequence[float],
    sonar_poses: Sequence[tuple[float, float, float]],
    cone_rad: float,
    arc_points: int,
) -> NDArray[np.float64]:
    """(M, 2) points in the robot frame on the arcs of the finite echoes."""
    points, n_arcs = _echo_cloud(
        ranges_m, sonar_poses, cone_rad, arc_points, None, 0.0, np.zeros(len(sonar_poses))
    )
    return points[:n_arcs]


def _echo_cloud(
    ranges_m: Sequence[float],
    sonar_poses: Sequence[tuple[float, float, float]],
    cone_rad: float,
    arc_points: int,
    mapped: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    explain_tol_m: float,
    own_arc_m: NDArray[np.float64],
) -> tuple[NDArray[np.float64], int]:
    """The arc points of the echoes the map does not explain (or nearer than their sonar's
    ``own_arc_m``), then the mapped surface point of each echo it does (see
    :class:`_Echoes`), and how many points are arc points."""
    n = min(len(ranges_m), len(sonar_poses))
    sonar = np.asarray(sonar_poses[:n], dtype=np.float64).reshape(-1, 3)
    ranges = np.asarray(ranges_m[:n], dtype=np.float64)
    offsets = _arc_offsets(cone_rad, arc_points)
    m_r, m_off = mapped if mapped is not None else (_NONE, _NONE)
    out = np.empty((n * (len(offsets) + 1), 2))
    n_arcs, n_known = _echo_kernel(sonar, ranges, np.asarray(m_r, dtype=np.float64),
                                   np.asarray(m_off, dtype=np.float64), explain_tol_m, own_arc_m,
                                   offsets, out)  # fmt: skip
    return out[: n_arcs + n_known], n_arcs


_NONE = np.zeros(0)


def free_travel_m(points: NDArray[np.float64], curvature_pm: float, reach_m: float) -> float:
    """How far a disc of radius ``reach_m`` at the origin, heading +x, can drive along an arc
    of ``curvature_pm`` (1/m, + = left) before touching one of the robot-frame ``points``.

    Points the disc already overlaps count as 0 if the motion brings it closer to them and
    are ignored if it does not (a robot pinched against a wall may still drive along it or
    away); points it never meets within half a turn are ignored.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    reach = np.array([reach_m, reach_m**2, reach_m, reach_m**2])
    return _free_travel(pts, len(pts), curvature_pm, False, reach)


def _free_travel(
    points: NDArray[np.float64],
    n_first: int,
    curvature_pm: float,
    mirror: bool,
    reach: NDArray[np.float64],
) -> float:
    """:func:`free_travel_m` for two footprints at once: the first ``n_first`` points meet a
    disc of radius ``reach[0]`` (squared: ``reach[1]``), the others one of ``reach[2]``
    (``reach[3]``); with ``mirror`` the points are taken as (−x, −y).

    The squares come from the caller so that they are the very numbers the numpy version of
    this check used; so is the swept angle, taken with numpy's arctan2 (whose last bits differ
    from the C library's that compiled code calls)."""
    dy, dx, chord = (np.empty(len(points)) for _ in range(3))
    radius, m = _travel_kernel(points, n_first, curvature_pm, mirror, reach, dy, dx, chord)
    if m < 0:
        return radius  # decided without angles
    # angle swept from the robot (at −90° around the centre) to each point, counter-clockwise
    ang = np.mod(np.arctan2(dy[:m], dx[:m]) + math.pi / 2, 2 * math.pi)
    return _nearest_ahead(ang, chord[:m], radius)


class _Echoes:
    """The echo points of one reading: arcs (unexplained echoes, grown footprint) and single
    mapped surface points (echoes the map explains, bare footprint)."""

    def __init__(
        self,
        ranges_m: Sequence[float],
        sonar_poses: Sequence[tuple[float, float, float]],
        lim: SpeedLimits,
        mapped: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
        speed_mps: float = 0.0,
    ) -> None:
        headings = np.array([p[2] for p in sonar_poses], dtype=np.float64)
        way = 0.0 if speed_mps >= 0.0 else math.pi
        ahead = np.abs(wrap_angles(headings - way)) <= lim.ahead_rad
        stopping = max(lim.own_arc_m, lim.stopping_m(speed_mps))
        self.points, self._arcs = _echo_cloud(
            ranges_m,
            sonar_poses,
            lim.cone_rad,
            lim.arc_points,
            mapped,
            lim.explain_tol_m,
            np.where(ahead, stopping, lim.own_arc_m),
        )
        self.reach = lim.radius_m + lim.margin_m
        self.bare = lim.radius_m

    def free(self, v_mps: float, omega_radps: float, grow_m: float = 0.0) -> float:
        """Free travel along the arc of (v, ω) (of a footprint grown by ``grow_m``), forwards
        or (mirrored) backwards."""
        if v_mps == 0.0:
            return math.inf
        reach, bare = self.reach + grow_m, self.bare + grow_m
        footprints = np.array([reach, reach**2, bare, bare**2])
        kappa = omega_radps / v_mps
        if v_mps > 0:
            return _free_travel(self.points, self._arcs, kappa, False, footprints)
        return _free_travel(self.points, self._arcs, -kappa, True, footprints)


def limit_speed(
    cmd: DriveCommand,
    ranges_m: Sequence[float],
    sonar_poses: Sequence[tuple[float, float, float]],
    limits: SpeedLimits | None = None,
    moving: tuple[float, float] | None = None,
    mapped: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> Limited:
    """Cap the speed (keeping the curvature) by the free travel along the command.

    ``moving`` is the robot's measured (v, ω): the robot keeps going that way for a while
    whatever it is told, so the free travel is the shorter of the commanded arc's and the
    current arc's, and a robot already too fast for the current arc is told to stop.
    ``mapped`` is the map's prediction per sonar (range and ray angle, from
    :meth:`core.avoidance.costmap.ObstacleLayer.expected_ranges`): an echo it explains is that
    mapped surface point, which the plan already keeps clear of, instead of a whole arc of
    possible points, and is checked against the bare footprint; the point is taken at the
    echo's range when that is nearer than the map's (the estimate's pose error).
    Reversing is checked against the sonars behind the axle; with none (the front ring
    alone) it is blind and capped at ``blind_reverse_mps``.
    """
    lim = limits or SpeedLimits()
    v = cmd.v_mps
    echoes = _Echoes(ranges_m, sonar_poses, lim, mapped, moving[0] if moving else 0.0)
    now = math.inf
    if moving is not None and moving[0] != 0.0:
        now = echoes.free(moving[0], moving[1])
        too_fast = abs(moving[0]) > lim.safe_speed(now) + lim.brake_margin_mps
        if too_fast and (v == 0.0 or (v > 0) == (moving[0] > 0)):
            # already too fast to stop short along the way it is going: brake now
            return Limited(DriveCommand(0.0, cmd.omega_radps), 0.0, "stop", now)
    if v == 0.0:
        return Limited(cmd, 1.0, "clear", now)
    if v < 0 and not any(p[0] < 0 for p in sonar_poses):
        # blind: the robot backs only into the space its footprint has just swept, slowly
        if -v <= lim.blind_reverse_mps:
            return Limited(cmd, 1.0, "clear")
        scale = lim.blind_reverse_mps / -v
        return Limited(DriveCommand(v * scale, cmd.omega_radps * scale), scale, "slow")
    free = echoes.free(v, cmd.omega_radps)
    if moving is not None and (moving[0] > 0) == (v > 0):
        free = min(free, now)
    cap = lim.safe_speed(free) if free < lim.slow_m else math.inf
    if (
        cap > lim.pass_speed_mps
        and echoes.free(v, cmd.omega_radps, lim.pass_margin_m) < lim.pass_ahead_m
    ):
        cap = lim.pass_speed_mps  # passing close by something: slow, as in Nav2's slowdown zone
    if math.isinf(cap):
        return Limited(cmd, 1.0, "clear", free)
    if cap <= 0.0:
        return Limited(DriveCommand(0.0, cmd.omega_radps), 0.0, "stop", free)
    if abs(v) <= cap:
        return Limited(cmd, 1.0, "clear", free)
    scale = cap / abs(v)
    return Limited(DriveCommand(v * scale, cmd.omega_radps * scale), scale, "slow", free)


# -- compiled kernels: the numpy expressions they replaced, element by element -------------


@njit(cache=True)
def _echo_kernel(
    sonar: NDArray[np.float64],
    ranges: NDArray[np.float64],
    mapped_r: NDArray[np.float64],
    mapped_off: NDArray[np.float64],
    explain_tol_m: float,
    own_arc_m: NDArray[np.float64],
    offsets: NDArray[np.float64],
    out: NDArray[np.float64],
) -> tuple[int, int]:
    """Write the arc points of the unexplained finite echoes (and of every echo nearer than
    its sonar's ``own_arc_m``), then the mapped points of the explained ones, into ``out``;
    their two counts."""
    n = sonar.shape[0]
    known = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        r = ranges[i]
        known[i] = (
            i < mapped_r.shape[0]
            and math.isfinite(r)
            and r >= own_arc_m[i]
            and r >= mapped_r[i] - explain_tol_m
        )
    m = 0
    for i in range(n):
        r = ranges[i]
        if known[i] or not math.isfinite(r):
            continue
        for off in offsets:
            th = sonar[i, 2] + off
            out[m, 0] = sonar[i, 0] + r * math.cos(th)
            out[m, 1] = sonar[i, 1] + r * math.sin(th)
            m += 1
    n_arcs = m
    for i in range(n):
        if known[i]:
            # at the echo's range when nearer: the map's surface may be nearer than the pose
            # estimate puts it (a localized heading a few degrees off turns a rack ahead into
            # one beside the path)
            th = sonar[i, 2] + mapped_off[i]
            r = min(ranges[i], mapped_r[i])
            out[m, 0] = sonar[i, 0] + r * math.cos(th)
            out[m, 1] = sonar[i, 1] + r * math.sin(th)
            m += 1
    return n_arcs, m - n_arcs


@njit(cache=True)
def _travel_kernel(
    points: NDArray[np.float64],
    n_first: int,
    curvature_pm: float,
    mirror: bool,
    reach: NDArray[np.float64],
    dy: NDArray[np.float64],
    dx: NDArray[np.float64],
    chord: NDArray[np.float64],
) -> tuple[float, int]:
    """All of :func:`_free_travel` but the swept angles: ``(free travel, -1)`` when that is
    decided, else ``(turn radius, m)`` with the m candidate points' offsets from the turning
    centre in ``dy``, ``dx`` and their footprint half chords in ``chord``."""
    n = points.shape[0]
    if n == 0:
        return math.inf, -1
    sgn = -1.0 if mirror else 1.0
    inside = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        r = reach[0] if k < n_first else reach[2]
        inside[k] = math.hypot(sgn * points[k, 0], sgn * points[k, 1]) < r
    if inside.any():
        ds = 0.02  # a short step along the arc: does it close in on the overlapped points?
        th = curvature_pm * ds
        if abs(curvature_pm) < 1e-3:
            x1, y1 = ds, 0.0
        else:
            x1, y1 = math.sin(th) / curvature_pm, (1.0 - math.cos(th)) / curvature_pm
        for k in range(n):
            x, y = sgn * points[k, 0], sgn * points[k, 1]
            if inside[k] and math.hypot(x, y) - math.hypot(x - x1, y - y1) > 0.3 * ds:
                return 0.0, -1  # heading within about ±70° of the point
        if inside.all():
            return math.inf, -1
    straight = abs(curvature_pm) < 1e-3
    radius = 1.0 / abs(curvature_pm) if not straight else 0.0
    best, found, nan = math.inf, False, False
    m = 0
    for k in range(n):
        if inside[k]:
            continue
        r, r2 = (reach[0], reach[1]) if k < n_first else (reach[2], reach[3])
        x, y = sgn * points[k, 0], sgn * points[k, 1]
        if straight:
            lateral = abs(y)
            if lateral < r and x > -r:
                along = x - math.sqrt(r2 - lateral * lateral)
                nan |= along != along  # numpy's min would be nan, and max(0, nan) is 0
                best = min(best, along)
                found = True
            continue
        ys = y if curvature_pm > 0 else -y  # mirror right turns onto left turns
        rho = math.hypot(x, ys - radius)  # distance from the turning centre (0, R)
        if abs(rho - radius) < r:
            dy[m], dx[m] = ys - radius, x
            chord[m] = math.sqrt(max(r2 - (rho - radius) * (rho - radius), 0.0))
            m += 1
    if straight:
        return (0.0 if nan else max(0.0, best)) if found else math.inf, -1
    return (radius, m) if m else (math.inf, -1)


@njit(cache=True)
def _nearest_ahead(ang: NDArray[np.float64], chord: NDArray[np.float64], radius: float) -> float:
    """The shortest travel to a candidate within half a turn (``inf`` if none)."""
    best, found = math.inf, False
    for i in range(ang.shape[0]):
        if ang[i] <= math.pi:
            best = min(best, radius * ang[i] - chord[i])
            found = True
    return max(0.0, best) if found else math.inf
