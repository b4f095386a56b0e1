"""Costmap avoidance: sonar echoes marked over the static map, path checks, a speed limiter.

Unlike the impedance method, nothing here depends on returning to a time-indexed reference:
echoes are marked into a local obstacle layer over the static map (cleared along beams that
see past them, forgotten after a while, as ARIA's sonar buffer forgets), the navigator checks
the rest of its path against that layer and replans from where the robot is when the path is
blocked, and a collision monitor slows the robot near obstacles and stops it before a
contact (the slow-down and stop zones of Nav2's collision monitor).

ARIA's ``ArSonarDevice`` keeps cumulative readings within 3 m and forgets them after 15 s;
those are the defaults of :class:`CostmapOptions`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose
from core.maps.grid import FREE, OCCUPIED, OccupancyGrid
from core.messages import DriveCommand


@dataclass(frozen=True)
class CostmapOptions:
    """How sonar echoes enter and leave the obstacle layer.

    Args:
        mark_range_m: echoes farther than this are not marked (sonar is unreliable far out).
        forget_after_s: a mark not seen again for this long is dropped.
        clear_margin_m: a beam clears the cells along its axis up to this short of its echo.
        mark_radius_m: radius of the disc marked around each echo (the cone's spread).
    """

    mark_range_m: float = 3.0
    forget_after_s: float = 15.0
    clear_margin_m: float = 0.15
    mark_radius_m: float = 0.10


class ObstacleLayer:
    """Sonar echoes over a static map, each with the time it was last seen.

    Args:
        static: the navigation map (never changed here).
        options: marking and forgetting rules.
    """

    def __init__(self, static: OccupancyGrid, options: CostmapOptions | None = None) -> None:
        self.static = static
        self.options = options or CostmapOptions()
        self._seen_s = np.full(static.shape, -np.inf)
        self._t_s = 0.0
        self.version = 0  # bumps whenever the set of marked cells may have changed

    def clear(self) -> None:
        """Forget every echo."""
        self._seen_s[:] = -np.inf
        self.version += 1

    def _cells_on_segment(
        self, x0: float, y0: float, x1: float, y1: float
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        g = self.static
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / (0.5 * g.resolution_m)) + 1)
        xs = np.linspace(x0, x1, n)
        ys = np.linspace(y0, y1, n)
        ix = np.floor((xs - g.origin_xy[0]) / g.resolution_m).astype(np.intp)
        iy = np.floor((ys - g.origin_xy[1]) / g.resolution_m).astype(np.intp)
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
        """Mark the echoes of one sonar reading and clear what the beams saw through."""
        o, g = self.options, self.static
        self._t_s = t_s
        r = g.resolution_m
        mark_cells = max(0, round(o.mark_radius_m / r))
        changed = False
        for (sx, sy, sth), rng in zip(sonar_poses, ranges_m, strict=False):
            ox, oy = pose.transform_point(sx, sy)
            heading = pose.theta + sth
            reach = min(rng if math.isfinite(rng) else max_range_m, o.mark_range_m)
            clear_to = max(0.0, reach - o.clear_margin_m)
            ix, iy = self._cells_on_segment(
                ox, oy, ox + clear_to * math.cos(heading), oy + clear_to * math.sin(heading)
            )
            if ix.size and np.isfinite(self._seen_s[iy, ix]).any():
                self._seen_s[iy, ix] = -np.inf
                changed = True
            if math.isfinite(rng) and rng <= o.mark_range_m:
                hx, hy = ox + rng * math.cos(heading), oy + rng * math.sin(heading)
                cx, cy = g.world_to_cell(hx, hy)
                y0, y1 = max(0, cy - mark_cells), min(g.shape[0], cy + mark_cells + 1)
                x0, x1 = max(0, cx - mark_cells), min(g.shape[1], cx + mark_cells + 1)
                if y0 < y1 and x0 < x1:
                    was = np.isfinite(self._seen_s[y0:y1, x0:x1]).all()
                    self._seen_s[y0:y1, x0:x1] = t_s
                    changed = changed or not was
        if changed:
            self.version += 1

    def marked(self) -> NDArray[np.bool_]:
        """Cells holding an echo seen within ``forget_after_s``."""
        return np.asarray(self._t_s - self._seen_s <= self.options.forget_after_s)

    def combined(self) -> OccupancyGrid:
        """The static map with the live echoes added as occupied cells."""
        cells = self.static.cells.copy()
        cells[self.marked() & (cells == FREE)] = OCCUPIED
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
