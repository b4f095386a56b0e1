"""``OccupancyGrid``: a 2-D grid of free / occupied / unknown cells in world metres.

Convention: ``cells[i_y, i_x]``; row 0 is the lowest y; ``origin_xy`` is the outer lower-left
corner of cell (0, 0), so the centre of cell (i_x, i_y) is ``origin + (i + ½)·resolution``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

FREE: int = 0
OCCUPIED: int = 1
UNKNOWN: int = 2


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A grid map.

    Args:
        cells: (ny, nx) uint8 array of ``FREE``, ``OCCUPIED`` or ``UNKNOWN``.
        resolution_m: cell side in metres.
        origin_xy: world (x, y) in metres of the lower-left corner of cell (0, 0).
        stations: named poses on the map, name → (x_m, y_m, theta_rad).
        name: a label (usually the file stem).
    """

    cells: NDArray[np.uint8]
    resolution_m: float
    origin_xy: tuple[float, float] = (0.0, 0.0)
    stations: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    name: str = "map"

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
    ) -> OccupancyGrid:
        """Build a grid from a boolean array (True = occupied), row 0 at the lowest y."""
        occ = np.asarray(occupied, dtype=bool)
        cells = np.where(occ, OCCUPIED, FREE).astype(np.uint8)
        origin = (float(origin_xy[0]), float(origin_xy[1]))
        return OccupancyGrid(cells, float(resolution_m), origin, dict(stations or {}), name)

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
        """(i_x, i_y) of the cell containing the world point (may lie outside the grid)."""
        r = self.resolution_m
        return (
            math.floor((x_m - self.origin_xy[0]) / r),
            math.floor((y_m - self.origin_xy[1]) / r),
        )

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
        blocked = self.occupied(unknown_is_occupied)
        if not blocked.any():
            return np.full(self.shape, np.inf)
        return (
            np.asarray(ndimage.distance_transform_edt(~blocked), dtype=np.float64)
            * self.resolution_m
        )

    def inflate(self, radius_m: float, unknown_is_occupied: bool = True) -> OccupancyGrid:
        """A copy with every cell within ``radius_m`` of a blocked cell occupied.

        This is the configuration space of a circular robot of that radius (centre distances).
        """
        if radius_m < 0 or not math.isfinite(radius_m):
            raise ValueError(f"inflation radius must be a finite number ≥ 0; got {radius_m}")
        dist = self.distance_to_obstacle_m(unknown_is_occupied)
        cells = self.cells.copy()
        cells[(dist <= radius_m) & (cells == FREE)] = OCCUPIED
        return OccupancyGrid(
            cells, self.resolution_m, self.origin_xy, dict(self.stations), self.name
        )
