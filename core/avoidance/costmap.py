"""Costmap avoidance: sonar echoes marked over the static map into a local obstacle layer.

Unlike the impedance method, nothing here depends on returning to a time-indexed reference:
echoes are marked into an obstacle layer over the static map (cleared along beams that see
past them, forgotten after a while, as ARIA's sonar buffer forgets), the navigator checks the
rest of its path against that layer (:mod:`core.avoidance.pathcheck`) and replans when it is
blocked, and a collision monitor (:mod:`core.avoidance.monitor`) slows the robot near
obstacles and stops it before a contact.

ARIA's ``ArSonarDevice`` keeps cumulative readings within 3 m and forgets them after 15 s. We
mark only within 2 m: a sonar reports the nearest echo anywhere in its 30° cone, so where on
the arc the object lies is uncertain, and that smear grows with range. Evidence fades with a
30 s time constant: with 15 s a robot that meets a second obstacle on its detour forgets the
first and swings back to it (measured on the mission benchmark: 96 % reached with 30 s,
fewer with 15 s and with 60 s, where the trail a walking person leaves blocks aisles).

Repeated looks from one place are not independent evidence: a robot that stands before an
object for seconds would otherwise pile the whole of each echo's arc, 30° wide, up to
certainty, and close the gap beside the object (mission seeds 77 and 81 of ``carga bench
missions``: a door beside an unmapped box, given up). A sonar's echo from its current view
(within ``view_move_m``, ``view_turn_rad`` and ``view_range_m`` of the view's first echo)
refreshes its arc to what two looks give and no higher; looks from new places add up as
before, and where their arcs cross is where the object is.

An echo that the static map explains - the map predicts a surface in the cone at about the
reported range or nearer - marks nothing: the planner already keeps off mapped obstacles, and
the arc of such an echo would smear phantoms into the free space around them (narrow
passages, cluttered courses). Only echoes clearly nearer than the map predicts mark.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.avoidance._costmap_passes import fade, fold, see
from core.geometry import Pose
from core.maps.edt import distance_cells
from core.maps.grid import FREE, OCCUPIED, OccupancyGrid


@dataclass(frozen=True)
class CostmapOptions:
    """How sonar echoes enter and leave the obstacle layer.

    Args:
        mark_range_m: echoes farther than this are not marked (sonar is unreliable far out).
        forget_after_s: time constant with which evidence fades back to "unknown".
        clear_margin_m: a cone counts as free up to this short of its echo.
        explain_tol_m: an echo no nearer than the map's predicted range minus this is the
            mapped obstacle (covers range noise and odometry drift).
        cone_rad: the sonar's beam opening.
        clear_rays: rays that sample the cone.
        occ_logodds: evidence added to the cells of an echo's arc.
        free_logodds: evidence added to the cells a cone saw through (negative).
        occupied_logodds: a cell at or above this counts as an obstacle.
        clamp_logodds: evidence is kept within ± this, so the layer can change its mind.
        unpin_range_m: a pinned cell is let go only by a ray that passes it within this of
            the sonar ...
        unpin_beyond_m: ... and sees free at least this far past it (a ray whose echo is
            the pinned obstacle itself, just behind the marked cells, does not).
        view_move_m, view_turn_rad, view_range_m: a sonar's echo within these of the first
            echo of its current view (its position, its heading, the range) is the same look
            again: it refreshes the arc but cannot raise a cell above
            ``view_cap_logodds`` × the cell's weight on the arc ...
        view_cap_logodds: ... which is what two looks give the beam's axis, so one viewpoint
            marks the axis and leaves the rest of the arc to other viewpoints.
    """

    mark_range_m: float = 2.0
    forget_after_s: float = 30.0
    clear_margin_m: float = 0.15
    explain_tol_m: float = 0.20
    cone_rad: float = math.radians(30.0)
    clear_rays: int = 7
    occ_logodds: float = 0.85
    free_logodds: float = -0.4
    occupied_logodds: float = 1.5
    clamp_logodds: float = 4.0
    unpin_range_m: float = 1.5
    unpin_beyond_m: float = 0.5
    view_move_m: float = 0.05
    view_turn_rad: float = math.radians(3.0)
    view_range_m: float = 0.06
    view_cap_logodds: float = 1.7

    def __post_init__(self) -> None:
        if self.clear_rays < 1:
            raise ValueError(f"clear_rays must be ≥ 1; got {self.clear_rays}")
        if not (self.forget_after_s > 0 and self.occupied_logodds > 0 and self.occ_logodds > 0):
            raise ValueError("forget_after_s, occupied_logodds and occ_logodds must be > 0")


_NO_CELLS = np.zeros(0, dtype=np.intp)
_NO_EVIDENCE = np.zeros(0)


class ObstacleLayer:
    """Sonar echoes over a static map as log-odds of occupancy per cell.

    Args:
        static: the navigation map (never changed here).
        options: marking and forgetting rules.
    """

    def __init__(self, static: OccupancyGrid, options: CostmapOptions | None = None) -> None:
        self.static = static
        self.options = options or CostmapOptions()
        self._logodds = np.zeros(static.shape)  # log-odds of occupancy, 0 = unknown
        self._t_s: float | None = None
        self._pinned_until = np.full(static.shape, -np.inf)  # see pin()
        self._scratch = np.zeros(static.cells.size, dtype=bool)  # cells seen free this reading
        self._unpins = np.zeros(static.cells.size, dtype=bool)  # ... and seen past (see see())
        self._marked = np.zeros(static.shape, dtype=bool)  # marked(), kept up to date
        # per row, the columns [start, end) that may hold evidence: starts, then ends
        self._row_span = np.zeros(2 * static.shape[0], dtype=np.intp)
        self._row_span[: static.shape[0]] = static.shape[1]
        # the windows pin() held, with the latest time each holds a cell to
        self._pins: list[tuple[slice, slice, float]] = []
        g = static
        self._grid = np.array([*g.origin_xy, g.resolution_m, g.shape[1], g.shape[0]], dtype=float)
        self._arc_shapes: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        # the last expected_ranges question (pose, range and sonar poses, as bytes) and answer
        self._last_cast: tuple[bytes, tuple[NDArray[np.float64], NDArray[np.float64]]] | None
        self._last_cast = None
        o = self.options
        self._offsets = (
            np.linspace(-0.5 * o.cone_rad, 0.5 * o.cone_rad, o.clear_rays)
            if o.clear_rays > 1
            else np.zeros(1)
        )
        self.version = 0  # bumps whenever the set of marked cells may have changed
        #: per sonar, the first echo of its current view: (x, y, heading, range)
        self._views: dict[int, tuple[float, float, float, float]] = {}
        #: the map's predicted ranges and ray angles at the last update (see expected_ranges)
        self.last_expected: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def clear(self) -> None:
        """Forget every echo."""
        self._logodds[:] = 0.0
        self._pinned_until[:] = -np.inf
        self._marked[:] = False
        self._row_span[: self.static.shape[0]] = self.static.shape[1]
        self._row_span[self.static.shape[0] :] = 0
        self._pins.clear()
        self._views.clear()
        self.version += 1

    def pin(self, x_m: float, y_m: float, radius_m: float, duration_s: float) -> None:
        """Keep the marked cells within ``radius_m`` of (x, y) marked for ``duration_s`` more,
        however the evidence fades, until a ray sees through them from near by and well past
        them (``unpin_range_m``, ``unpin_beyond_m``): a ray that merely crosses marked cells
        may end on the very obstacle just behind them.

        For obstacles that blocked a route: a robot that detours round one side of a building
        must not forget, while it is away, the obstacle that sent it there, or it swings back
        (fading stays right for what it saw only in passing, such as the trail of a walker).
        """
        g = self.static
        n = math.ceil(radius_m / g.resolution_m)
        cx, cy = g.world_to_cell(x_m, y_m)
        y0, y1 = max(cy - n, 0), min(cy + n + 1, g.shape[0])
        x0, x1 = max(cx - n, 0), min(cx + n + 1, g.shape[1])
        if y0 >= y1 or x0 >= x1:
            return
        ys, xs = np.mgrid[y0:y1, x0:x1]
        near = np.hypot(xs - cx, ys - cy) * g.resolution_m <= radius_m
        near &= self.marked()[y0:y1, x0:x1]
        until = (self._t_s or 0.0) + duration_s
        window = self._pinned_until[y0:y1, x0:x1]
        window[near] = np.maximum(window[near], until)
        if near.any():
            self._pins.append((slice(y0, y1), slice(x0, x1), until))

    def _cells(
        self, xs: NDArray[np.float64], ys: NDArray[np.float64]
    ) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
        """Flat indices of the in-map cells under the points, and which points are in the map."""
        g = self.static
        ix = np.floor((xs.ravel() - g.origin_xy[0]) / g.resolution_m).astype(np.intp)
        iy = np.floor((ys.ravel() - g.origin_xy[1]) / g.resolution_m).astype(np.intp)
        ny, nx = g.shape
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        return np.asarray(iy[ok] * nx + ix[ok], dtype=np.intp), ok

    def _arc(
        self, ox: float, oy: float, heading: float, range_m: float
    ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Cells on an echo's arc and the weight of each, a Gaussian of the angle α off the
        beam's axis with σ a third of the half cone (after the angular model of ROS's
        range_sensor_layer): an echo is likelier near the axis, where the transducer is most
        sensitive."""
        half = 0.5 * self.options.cone_rad
        n = max(3, 2 * math.ceil(range_m * half / (0.5 * self.static.resolution_m)) + 1)
        shape = self._arc_shapes.get(n)
        if shape is None:  # the angles and weights depend only on n: made once per n
            alpha = np.linspace(-half, half, n) if half > 0 else np.zeros(1)
            weight = np.exp(-0.5 * (alpha / (half / 3.0)) ** 2) if half > 0 else np.ones(1)
            shape = self._arc_shapes[n] = (alpha, weight)
        alpha, weight = shape
        cells, ok = self._cells(
            ox + range_m * np.cos(heading + alpha), oy + range_m * np.sin(heading + alpha)
        )
        return cells, weight[ok]

    def expected_ranges(
        self,
        pose: Pose,
        sonar_poses: Sequence[tuple[float, float, float]] | NDArray[np.float64],
        max_range_m: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per sonar, the nearest mapped surface in its cone (m; ``max_range_m`` if none) and
        the angle (rad, off the beam's axis) of the ray that meets it.

        The static map never changes, so the answer to the same question as the last one is
        given again (the navigator asks before each update, which asks too).
        """
        p = np.asarray(sonar_poses, dtype=np.float64).reshape(-1, 3)
        key = np.array([pose.x, pose.y, pose.theta, max_range_m]).tobytes() + p.tobytes()
        if self._last_cast is not None and self._last_cast[0] == key:
            return self._last_cast[1]
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        ox = pose.x + c * p[:, 0] - s * p[:, 1]
        oy = pose.y + s * p[:, 0] + c * p[:, 1]
        angles = pose.theta + p[:, 2:3] + self._offsets[None, :]
        hits = self.static.raycast_many(ox[:, None], oy[:, None], angles, max_range_m, False)
        nearest = np.argmin(hits, axis=1)
        rows = np.arange(len(p))
        answer = (
            np.asarray(hits[rows, nearest], dtype=np.float64),
            np.asarray(self._offsets[nearest], dtype=np.float64),
        )
        for a in answer:  # handed out more than once: nobody may change them
            a.flags.writeable = False
        self._last_cast = (key, answer)
        return answer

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
        somewhere on it (Moravec and Elfes 1985; Thrun, Burgard and Fox, *Probabilistic
        Robotics*, ch. 9). Within one reading a cell that some beam saw through is not also
        marked by another beam's arc: the arcs of neighbouring sonars overlap, and the beam
        that sees past a cell says the arc's obstacle is elsewhere on it.
        """
        o = self.options
        n = min(len(sonar_poses), len(ranges_m))
        factor = 1.0
        if self._t_s is not None and t_s > self._t_s:
            factor = math.exp(-(t_s - self._t_s) / o.forget_after_s)
        self._t_s = t_s
        flat = self._logodds.reshape(-1)
        marked = self._marked.reshape(-1)
        fade(flat, marked, self._row_span, factor, o.occupied_logodds)
        self._hold_pins(t_s)
        if n == 0:
            return
        poses = np.asarray(sonar_poses[:n], dtype=np.float64).reshape(-1, 3)
        expected, offsets = self.expected_ranges(pose, poses, max_range_m)
        self.last_expected = (expected, offsets)
        rng = np.asarray(ranges_m[:n], dtype=np.float64)
        step = 0.5 * self.static.resolution_m  # free space sampled every half cell
        geometry = np.array([pose.x, pose.y, math.cos(pose.theta), math.sin(pose.theta),
                             pose.theta, max_range_m, o.mark_range_m + 0.5, o.clear_margin_m,
                             step, o.mark_range_m, o.explain_tol_m, o.unpin_range_m,
                             o.unpin_beyond_m])  # fmt: skip
        seen = self._scratch
        samples = math.ceil((max(o.mark_range_m + 0.5, max_range_m, 0.0) + step) / step) + 1
        seen_cells = np.empty(min(seen.size, n * len(self._offsets) * samples), dtype=np.intp)
        beams = np.empty((n, 5))
        n_seen = see(poses, rng, expected, self._offsets, geometry, self._grid, seen,
                      seen_cells, beams, self._unpins)  # fmt: skip
        occ: list[NDArray[np.intp]] = []
        occ_w: list[NDArray[np.float64]] = []
        occ_c: list[NDArray[np.float64]] = []
        for k in np.flatnonzero(beams[:, 3]):
            ox, oy, heading = beams[k, :3].tolist()
            r = float(rng[k])
            cells, weight = self._arc(ox, oy, heading, r)
            occ.append(cells)
            occ_w.append(weight)
            again = self._same_view(int(k), ox, oy, heading, r)
            occ_c.append(o.view_cap_logodds * weight if again else np.full(weight.shape, np.inf))
        occ_cells, occ_add = _NO_CELLS, _NO_EVIDENCE
        if occ:
            idx, w, cap = np.concatenate(occ), np.concatenate(occ_w), np.concatenate(occ_c)
            keep = ~seen[idx]  # seen through in this reading: the arc's obstacle is elsewhere
            idx, w, cap = idx[keep], w[keep], cap[keep]
            if idx.size:
                # each beam's own result for a cell (its look added, no higher than its cap
                # unless the cell is there already), the best of them kept: a capped look and
                # a new view's weak one must not combine into more than either gives
                now = flat[idx]
                after = np.minimum(now + o.occ_logodds * w, np.maximum(now, cap))
                order = np.argsort(idx, kind="stable")
                idx, after, now = idx[order], after[order], now[order]
                occ_cells, first = np.unique(idx, return_index=True)
                occ_add = np.maximum.reduceat(after, first) - now[first]
        rule = np.array([o.free_logodds, o.clamp_logodds, o.occupied_logodds, t_s])
        pinned = self._pinned_until.reshape(-1)
        if fold(flat, pinned, marked, seen, self._unpins, seen_cells, n_seen, occ_cells,
                 occ_add, rule, self._row_span):  # fmt: skip
            self.version += 1

    def _same_view(self, k: int, x: float, y: float, heading: float, range_m: float) -> bool:
        """Whether sonar ``k``'s echo is its current view again (see ``view_move_m``); if
        not, the echo starts a new view."""
        o, view = self.options, self._views.get(k)
        if view is not None:
            vx, vy, vh, vr = view
            turn = abs(math.remainder(heading - vh, math.tau))
            if (math.hypot(x - vx, y - vy) <= o.view_move_m and turn <= o.view_turn_rad
                    and abs(range_m - vr) <= o.view_range_m):  # fmt: skip
                return True
        self._views[k] = (x, y, heading, range_m)
        return False

    def _hold_pins(self, t_s: float) -> None:
        """Mark the pinned cells still held at ``t_s``; forget the pins that have run out (a
        cell held longer is in a later pin's window)."""
        self._pins = [p for p in self._pins if p[2] > t_s]
        for rows, cols, _ in self._pins:
            self._marked[rows, cols] |= self._pinned_until[rows, cols] > t_s

    def marked(self) -> NDArray[np.bool_]:
        """Cells more likely occupied than the threshold says, or pinned (see :meth:`pin`).

        A copy of the mask that :meth:`update` keeps (the caller may change it freely).
        """
        return self._marked.copy()

    def combined(self, grow_m: float = 0.0) -> OccupancyGrid:
        """The static map with the live echoes, grown by ``grow_m``, added as occupied cells.

        Growing the echoes for planning, but not for the path check, gives hysteresis: a
        new path keeps a margin from the echoes that made the old one blocked. A negative
        ``grow_m`` shrinks them (cells farther than that inside a marked region stay).
        """
        marked = self.marked()
        res = self.static.resolution_m
        if grow_m > 0 and marked.any():
            marked = distance_cells(marked) * res <= grow_m
        elif grow_m < 0 and marked.any():
            marked = distance_cells(~marked) * res > -grow_m  # depth inside the echoes
        cells = self.static.cells.copy()
        cells[marked & (cells == FREE)] = OCCUPIED
        return self.static.with_cells(cells)
