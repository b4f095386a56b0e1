"""``OccupancyGrid``: a 2-D grid of free / occupied / unknown cells in world metres.

Convention: ``cells[i_y, i_x]``; row 0 is the lowest y; ``origin_xy`` is the outer lower-left
corner of cell (0, 0), so the centre of cell (i_x, i_y) is ``origin + (i + ½)·resolution``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.maps.edt import distance_cells
from core.maps.raycast import cast_fans, cast_rays

FREE: int = 0
OCCUPIED: int = 1
UNKNOWN: int = 2


#: Beyond this many cells a coordinate is "far off the map" (and still a valid int).
_FAR_CELLS = 2**40


def _cell_index(f: float) -> int:
    if not math.isfinite(f) or abs(f) > _FAR_CELLS:
        return _FAR_CELLS if not f < 0 else -_FAR_CELLS  # NaN counts as far positive
    return math.floor(f)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A grid map.

    Args:
        cells: (ny, nx) uint8 array of ``FREE``, ``OCCUPIED`` or ``UNKNOWN``.
        resolution_m: cell side in metres.
        origin_xy: world (x, y) in metres of the lower-left corner of cell (0, 0).
        stations: named poses on the map, name → (x_m, y_m, theta_rad).
        name: a label (usually the file stem).
        station_kinds: name → kind (``home``, ``dock``, ``pickup``, ``dropoff``, ``goal``) for
            the stations whose kind is known (see ``core.maps.stations``).
    """

    cells: NDArray[np.uint8]
    resolution_m: float
    origin_xy: tuple[float, float] = (0.0, 0.0)
    stations: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    name: str = "map"
    station_kinds: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.cells.ndim != 2 or self.cells.size == 0:
            raise ValueError(f"cells must be a non-empty 2-D array; got shape {self.cells.shape}")
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise ValueError(f"resolution_m must be a positive number; got {self.resolution_m}")

    @staticmethod
    def from_array(
        occupied: ArrayLike,
        resolution_m: float,
        origin_xy: tuple[float, float] = (0.0, 0.0),
        stations: dict[str, tuple[float, float, float]] | None = None,
        name: str = "map",
        station_kinds: dict[str, str] | None = None,
    ) -> OccupancyGrid:
        """Build a grid from a boolean array (True = occupied), row 0 at the lowest y."""
        occ = np.asarray(occupied, dtype=bool)
        cells = np.where(occ, OCCUPIED, FREE).astype(np.uint8)
        origin = (float(origin_xy[0]), float(origin_xy[1]))
        return OccupancyGrid(
            cells,
            float(resolution_m),
            origin,
            dict(stations or {}),
            name,
            dict(station_kinds or {}),
        )

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return (int(self.cells.shape[0]), int(self.cells.shape[1]))

    @property
    def width_m(self) -> float:
        """Extent along x in metres."""
        return self.cells.shape[1] * self.resolution_m

    @property
    def height_m(self) -> float:
        """Extent along y in metres."""
        return self.cells.shape[0] * self.resolution_m

    def occupied(self, unknown_is_occupied: bool = True) -> NDArray[np.bool_]:
        """Boolean mask of the cells a robot may not enter."""
        if unknown_is_occupied:
            return np.asarray(self.cells != FREE)
        return np.asarray(self.cells == OCCUPIED)

    def world_to_cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(i_x, i_y) of the cell containing the world point (may lie outside the grid).

        Points absurdly far away (or non-finite) map to an index far outside any grid.
        """
        r = self.resolution_m
        fx = (x_m - self.origin_xy[0]) / r
        fy = (y_m - self.origin_xy[1]) / r
        return _cell_index(fx), _cell_index(fy)

    def cell_to_world(self, i_x: int, i_y: int) -> tuple[float, float]:
        """World (x, y) of the centre of cell (i_x, i_y)."""
        r = self.resolution_m
        return self.origin_xy[0] + (i_x + 0.5) * r, self.origin_xy[1] + (i_y + 0.5) * r

    def in_bounds(self, i_x: int, i_y: int) -> bool:
        """Whether the cell index lies on the grid."""
        return 0 <= i_x < self.cells.shape[1] and 0 <= i_y < self.cells.shape[0]

    def contains(self, x_m: float, y_m: float) -> bool:
        """Whether the world point lies on the grid."""
        return self.in_bounds(*self.world_to_cell(x_m, y_m))

    def is_free(self, x_m: float, y_m: float, unknown_is_occupied: bool = True) -> bool:
        """Whether the world point lies in a free cell on the grid."""
        ix, iy = self.world_to_cell(x_m, y_m)
        if not self.in_bounds(ix, iy):
            return False
        c = int(self.cells[iy, ix])
        return c == FREE or (c == UNKNOWN and not unknown_is_occupied)

    def distance_to_obstacle_m(self, unknown_is_occupied: bool = True) -> NDArray[np.float64]:
        """Per cell, the distance in metres from its centre to the nearest blocked cell's centre."""
        return distance_cells(self.occupied(unknown_is_occupied)) * self.resolution_m

    def inflate(
        self,
        radius_m: float,
        unknown_is_occupied: bool = True,
        distance_m: NDArray[np.float64] | None = None,
    ) -> OccupancyGrid:
        """A copy with every cell within ``radius_m`` of a blocked cell occupied.

        This is the configuration space of a circular robot of that radius (centre distances).
        ``distance_m``: this grid's :meth:`distance_to_obstacle_m` (same ``unknown_is_occupied``)
        when the caller has it already, e.g. to inflate one grid by two radii.
        """
        if radius_m < 0 or not math.isfinite(radius_m):
            raise ValueError(f"inflation radius must be a finite number ≥ 0; got {radius_m}")
        if distance_m is not None and distance_m.shape != self.shape:
            raise ValueError(f"distance field shape {distance_m.shape} differs from {self.shape}")
        dist = (
            distance_m
            if distance_m is not None
            else self.distance_to_obstacle_m(unknown_is_occupied)
        )
        cells = self.cells.copy()
        cells[(dist <= radius_m) & (cells == FREE)] = OCCUPIED
        return self.with_cells(cells)

    def with_cells(self, cells: NDArray[np.uint8]) -> OccupancyGrid:
        """A copy with other cells of the same shape (stations, origin and name kept)."""
        if cells.shape != self.cells.shape:
            raise ValueError(f"cells shape {cells.shape} differs from the grid's {self.shape}")
        return replace(
            self,
            cells=np.ascontiguousarray(cells, dtype=np.uint8),
            stations=dict(self.stations),
            station_kinds=dict(self.station_kinds),
        )

    def cost_layer(
        self,
        inscribed_m: float,
        decay_per_m: float,
        cutoff_m: float | None = None,
        unknown_is_occupied: bool = True,
    ) -> NDArray[np.float64]:
        """Per-cell cost in [0, 1] that falls off with distance, like a costmap inflation layer.

        Cost is 1 on blocked cells and wherever the distance d to the nearest blocked cell
        (centre to centre, as in ``inflate``) is ≤ ``inscribed_m``; beyond it is
        ``exp(-decay_per_m · (d - inscribed_m))``, and 0 beyond ``cutoff_m`` if given. This is
        the shape of Nav2's inflation layer (cost_scaling_factor = ``decay_per_m``), scaled to 1.

        Args:
            inscribed_m: radius in metres within which a circular robot would collide.
            decay_per_m: exponential decay rate in 1/m (≥ 0).
            cutoff_m: distance in metres beyond which the cost is 0 (None: never cut).
            unknown_is_occupied: whether UNKNOWN cells count as obstacles.
        """
        if not (math.isfinite(inscribed_m) and inscribed_m >= 0):
            raise ValueError(f"inscribed_m must be a finite number ≥ 0; got {inscribed_m}")
        if not (math.isfinite(decay_per_m) and decay_per_m >= 0):
            raise ValueError(f"decay_per_m must be a finite number ≥ 0; got {decay_per_m}")
        dist = self.distance_to_obstacle_m(unknown_is_occupied)
        if not np.isfinite(dist).any():
            return np.zeros(self.shape)  # no obstacle anywhere: nothing to keep away from
        cost = np.exp(-decay_per_m * np.maximum(dist - inscribed_m, 0.0))
        cost[dist <= inscribed_m] = 1.0
        if cutoff_m is not None:
            cost[dist > cutoff_m] = 0.0
        return np.asarray(cost, dtype=np.float64)

    def collides_circle(
        self, x_m: float, y_m: float, radius_m: float, unknown_is_occupied: bool = True
    ) -> bool:
        """Whether a disc of ``radius_m`` centred at (x_m, y_m) overlaps a blocked cell.

        Exact for the grid's square cells: a cell collides when its closest point lies closer
        than ``radius_m`` to the centre, or contains the centre. Any part of the disc off the
        grid collides (the map says nothing about it).
        """
        if not (math.isfinite(radius_m) and radius_m >= 0):
            raise ValueError(f"radius_m must be a finite number ≥ 0; got {radius_m}")
        r = self.resolution_m
        # In cell units, the disc's centre and radius.
        cx = (x_m - self.origin_xy[0]) / r
        cy = (y_m - self.origin_xy[1]) / r
        rc = radius_m / r
        ny, nx = self.shape
        x0, x1 = math.floor(cx - rc), math.floor(cx + rc)
        y0, y1 = math.floor(cy - rc), math.floor(cy + rc)
        if x0 < 0 or y0 < 0 or x1 >= nx or y1 >= ny:
            return True
        sub = self.cells[y0 : y1 + 1, x0 : x1 + 1]
        window = (sub != FREE) if unknown_is_occupied else (sub == OCCUPIED)
        if not window.any():
            return False
        ix = np.arange(x0, x1 + 1, dtype=np.float64)
        iy = np.arange(y0, y1 + 1, dtype=np.float64)
        # Distance from the centre to the nearest point of each cell square, per axis.
        ddx = np.maximum(np.maximum(ix - cx, cx - (ix + 1)), 0.0)
        ddy = np.maximum(np.maximum(iy - cy, cy - (iy + 1)), 0.0)
        d2 = ddy[:, None] ** 2 + ddx[None, :] ** 2
        if bool((window & (d2 < rc * rc)).any()):
            return True
        return not self.is_free(x_m, y_m, unknown_is_occupied)

    def raycast(
        self,
        x_m: float,
        y_m: float,
        angle_rad: float,
        max_range_m: float,
        unknown_is_occupied: bool = True,
        outside_blocked: bool = False,
    ) -> float:
        """Distance in metres along the ray to the first blocked cell, at most ``max_range_m``.

        Exact grid traversal (Amanatides–Woo). 0 when the ray starts in a blocked cell. Leaving
        the grid returns ``max_range_m`` (no echo), or the distance to the edge when
        ``outside_blocked``.
        """
        return float(
            self.raycast_many(
                x_m, y_m, np.array([angle_rad]), max_range_m, unknown_is_occupied, outside_blocked
            )[0]
        )

    def raycast_many(
        self,
        x_m: ArrayLike,
        y_m: ArrayLike,
        angles_rad: ArrayLike,
        max_range_m: float,
        unknown_is_occupied: bool = True,
        outside_blocked: bool = False,
    ) -> NDArray[np.float64]:
        """``raycast`` for many rays in one compiled call; x, y and angles broadcast together.

        Returns an array of the broadcast shape, in metres.
        """
        if not (math.isfinite(max_range_m) and max_range_m >= 0):
            raise ValueError(f"max_range_m must be a finite number ≥ 0; got {max_range_m}")
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        angles = np.asarray(angles_rad, dtype=np.float64)
        r = self.resolution_m
        if angles.ndim == 2 and x.shape == y.shape == (len(angles), 1):
            # a fan of rays from each point (the sonar cones): no broadcast arrays to build
            frame = (*self.origin_xy, r, max_range_m)
            return cast_fans(self.cells, unknown_is_occupied, x[:, 0], y[:, 0], angles, frame,
                             outside_blocked)  # fmt: skip
        xs, ys, angs = np.broadcast_arrays(x, y, angles)
        hits = cast_rays(
            self.cells,
            unknown_is_occupied,
            ((xs - self.origin_xy[0]) / r).ravel(),
            ((ys - self.origin_xy[1]) / r).ravel(),
            angs.ravel(),
            max_range_m / r,
            outside_blocked,
        )
        return np.minimum(hits * r, max_range_m).reshape(xs.shape)
