"""Costmap avoidance: sonar echoes marked over the static map, path checks, a speed limiter.

Unlike the impedance method, nothing here depends on returning to a time-indexed reference:
echoes are marked into a local obstacle layer over the static map (cleared along beams that
see past them, forgotten after a while, as ARIA's sonar buffer forgets), the navigator checks
the rest of its path against that layer and replans from where the robot is when the path is
blocked, and a collision monitor slows the robot near obstacles and stops it before a
contact (the slow-down and stop zones of Nav2's collision monitor).

ARIA's ``ArSonarDevice`` keeps cumulative readings within 3 m and forgets them after 15 s. We
forget after 15 s too but mark only within 2 m: an echo is placed on the beam's axis while the
object may lie anywhere in the 30° cone, and that smear grows with range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from core.geometry import Pose
from core.maps.grid import FREE, OCCUPIED, OccupancyGrid
from core.messages import DriveCommand


@dataclass(frozen=True)
class CostmapOptions:
    """How sonar echoes enter and leave the obstacle layer.

    Args:
        mark_range_m: echoes farther than this are not marked (sonar is unreliable far out).
        forget_after_s: time constant with which evidence fades back to "unknown".
        clear_margin_m: a cone counts as free up to this short of its echo.
        mark_radius_m: how far from an echo cell a mapped obstacle explains it (see
            the navigator's filter).
        cone_rad: the sonar's beam opening.
        clear_rays: rays that sample the cone.
        occ_logodds: evidence added to the cells of an echo's arc.
        free_logodds: evidence added to the cells a cone saw through (negative).
        occupied_logodds: a cell at or above this counts as an obstacle.
        clamp_logodds: evidence is kept within ± this, so the layer can change its mind.
    """

    mark_range_m: float = 2.0
    forget_after_s: float = 15.0
    clear_margin_m: float = 0.15
    mark_radius_m: float = 0.10
    cone_rad: float = math.radians(30.0)
    clear_rays: int = 7
    occ_logodds: float = 0.85
    free_logodds: float = -0.4
    occupied_logodds: float = 1.5
    clamp_logodds: float = 4.0


class ObstacleLayer:
    """Sonar echoes over a static map, each with the time it was last seen.

    Args:
        static: the navigation map (never changed here).
        options: marking and forgetting rules.
    """

    def __init__(self, static: OccupancyGrid, options: CostmapOptions | None = None) -> None:
        self.static = static
        self.options = options or CostmapOptions()
        self._logodds = np.zeros(static.shape)  # log-odds of occupancy, 0 = unknown
        self._t_s = 0.0
        self.version = 0  # bumps whenever the set of marked cells may have changed

    def clear(self) -> None:
        """Forget every echo."""
        self._logodds[:] = 0.0
        self.version += 1

    def _cells_on_rays(
        self, ox: float, oy: float, headings: NDArray[np.float64], length_m: float
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """Cells under rays of ``length_m`` from (ox, oy) at ``headings``."""
        g = self.static
        n = max(2, int(length_m / (0.5 * g.resolution_m)) + 1)
        dist = np.linspace(0.0, length_m, n)
        xs = ox + np.outer(np.cos(headings), dist)
        ys = oy + np.outer(np.sin(headings), dist)
        ix = np.floor((xs.ravel() - g.origin_xy[0]) / g.resolution_m).astype(np.intp)
        iy = np.floor((ys.ravel() - g.origin_xy[1]) / g.resolution_m).astype(np.intp)
        ny, nx = g.shape
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        return ix[ok], iy[ok]

    def update(
        self,
        t_s: float,
        pose: Pose,
        ranges_m: Sequence[float],
        sonar_poses: Sequence[tuple[float, float, float]],
        max_range_m: float = 5.0,
    ) -> None:
        """Fold one sonar reading into the layer (log-odds occupancy, the sonar cone model).

        A sonar reports the nearest echo anywhere in its cone: the cone nearer than the echo
        is evidence of free space, and the arc at the echo's range evidence of an obstacle
        somewhere on it. Arcs seen from several places agree only where the obstacle is, and
        beams of neighbouring sonars see through the rest, so phantoms fade (Moravec and
        Elfes 1985; Thrun, Burgard and Fox, *Probabilistic Robotics*, ch. 9).
        """
        o, g = self.options, self.static
        dt = max(0.0, t_s - self._t_s)
        self._t_s = t_s
        if dt > 0:
            self._logodds *= math.exp(-dt / o.forget_after_s)
        offsets = np.linspace(-0.5 * o.cone_rad, 0.5 * o.cone_rad, o.clear_rays)
        free_x: list[NDArray[np.intp]] = []
        free_y: list[NDArray[np.intp]] = []
        occ_x: list[NDArray[np.intp]] = []
        occ_y: list[NDArray[np.intp]] = []
        for (sx, sy, sth), rng in zip(sonar_poses, ranges_m, strict=False):
            ox, oy = pose.transform_point(sx, sy)
            headings = pose.theta + sth + offsets
            reach = min(rng if math.isfinite(rng) else max_range_m, o.mark_range_m + 0.5)
            clear_to = reach - o.clear_margin_m
            if clear_to > 0:
                ix, iy = self._cells_on_rays(ox, oy, headings, clear_to)
                free_x.append(ix)
                free_y.append(iy)
            if math.isfinite(rng) and rng <= o.mark_range_m:
                hx = ox + rng * np.cos(headings)
                hy = oy + rng * np.sin(headings)
                ix = np.floor((hx - g.origin_xy[0]) / g.resolution_m).astype(np.intp)
                iy = np.floor((hy - g.origin_xy[1]) / g.resolution_m).astype(np.intp)
                ok = (ix >= 0) & (ix < g.shape[1]) & (iy >= 0) & (iy < g.shape[0])
                occ_x.append(ix[ok])
                occ_y.append(iy[ok])
        before = self.marked()
        for xs, ys, delta in ((free_x, free_y, o.free_logodds), (occ_x, occ_y, o.occ_logodds)):
            if xs:
                flat = np.unique(np.concatenate(ys) * g.shape[1] + np.concatenate(xs))
                self._logodds.flat[flat] += delta
        np.clip(self._logodds, -o.clamp_logodds, o.clamp_logodds, out=self._logodds)
        if not np.array_equal(before, self.marked()):
            self.version += 1

    def marked(self) -> NDArray[np.bool_]:
        """Cells more likely occupied than the threshold says."""
        return np.asarray(self._logodds >= self.options.occupied_logodds)

    def combined(self, grow_m: float = 0.0) -> OccupancyGrid:
        """The static map with the live echoes, grown by ``grow_m``, added as occupied cells.

        Growing the echoes for planning, but not for the path check, gives hysteresis: a
        new path keeps a margin from the echoes that made the old one blocked.
        """
        marked = self.marked()
        if grow_m > 0 and marked.any():
            free_dist = ndimage.distance_transform_edt(~marked) * self.static.resolution_m
            marked = free_dist <= grow_m
        cells = self.static.cells.copy()
        cells[marked & (cells == FREE)] = OCCUPIED
        return self.static.with_cells(cells)


def first_blocked_index(
    inflated: OccupancyGrid, poses: NDArray[np.float64], start_index: int = 0
) -> int | None:
    """Index of the first pose from ``start_index`` in an occupied cell of ``inflated``.

    ``inflated`` is the obstacle grid inflated by the robot's radius (its configuration
    space), so a pose in a free cell is a footprint clear of obstacles. Off-map is blocked.
    """
    if start_index >= len(poses):
        return None
    g = inflated
    ix = np.floor((poses[start_index:, 0] - g.origin_xy[0]) / g.resolution_m).astype(np.intp)
    iy = np.floor((poses[start_index:, 1] - g.origin_xy[1]) / g.resolution_m).astype(np.intp)
    ny, nx = g.shape
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    blocked = ~inside
    blocked[inside] = g.cells[iy[inside], ix[inside]] != FREE
    hits = np.flatnonzero(blocked)
    return int(start_index + hits[0]) if hits.size else None


@dataclass(frozen=True)
class SpeedLimits:
    """The collision monitor's zones, measured from the sonar transducers.

    Args:
        slow_m: below this range ahead the forward speed is scaled down linearly.
        stop_m: below this range ahead forward motion stops (turning in place stays allowed).
        min_scale: the speed factor at the edge of the stop zone.
        cone_rad: sonars whose heading lies within this of straight ahead count as "ahead".
    """

    slow_m: float = 0.9
    stop_m: float = 0.25
    min_scale: float = 0.25
    cone_rad: float = math.radians(55.0)


@dataclass(frozen=True, slots=True)
class Limited:
    """A command after the collision monitor: the command, its speed factor and the zone."""

    command: DriveCommand
    scale: float
    zone: str  # "clear", "slow" or "stop"


def limit_speed(
    cmd: DriveCommand,
    ranges_m: Sequence[float],
    sonar_poses: Sequence[tuple[float, float, float]],
    limits: SpeedLimits | None = None,
) -> Limited:
    """Scale the forward speed by the nearest echo in the direction of travel."""
    lim = limits or SpeedLimits()
    if cmd.v_mps <= 0.0:
        return Limited(cmd, 1.0, "clear")  # the front ring says nothing about reversing
    ahead = [
        r
        for (_, _, th), r in zip(sonar_poses, ranges_m, strict=False)
        if abs(th) <= lim.cone_rad and math.isfinite(r)
    ]
    nearest = min(ahead, default=math.inf)
    if nearest >= lim.slow_m:
        return Limited(cmd, 1.0, "clear")
    if nearest <= lim.stop_m:
        return Limited(DriveCommand(0.0, cmd.omega_radps), 0.0, "stop")
    frac = (nearest - lim.stop_m) / (lim.slow_m - lim.stop_m)
    scale = lim.min_scale + (1.0 - lim.min_scale) * frac
    return Limited(DriveCommand(cmd.v_mps * scale, cmd.omega_radps * scale), scale, "slow")
