"""compute_plan: the plain and the roomier inflation of one grid share its distance field, and
each fallback grid gets its own."""

from typing import Any

import numpy as np
import pytest

from core.errors import NoPath
from core.geometry import Pose
from core.maps import OccupancyGrid
from core.nav.config import ReplanRequest
from core.nav.planning import compute_plan


def _room(wall_rows: slice = slice(20, 60)) -> OccupancyGrid:
    occ = np.zeros((80, 120), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[wall_rows, 60] = True  # a wall to go round (or, across the room, not)
    return OccupancyGrid.from_array(occ, 0.05)


def _request(grid: OccupancyGrid, fallbacks: tuple[OccupancyGrid, ...] = ()) -> ReplanRequest:
    return ReplanRequest(
        grid, Pose(1.0, 2.0, 0.0), Pose(5.0, 2.0, 0.0), "astar", {"inflate_m": 0.3}, "test",
        clearance_m=0.15, fallback_grids=fallbacks,
    )  # fmt: skip


def test_both_inflations_of_a_plan_come_from_one_distance_field(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    grid = _room()
    fields: list[int] = []
    inflations: list[tuple[float, int]] = []  # (radius, id of the field given)
    made, inflate = OccupancyGrid.distance_to_obstacle_m, OccupancyGrid.inflate

    def field(self: OccupancyGrid, unknown_is_occupied: bool = True) -> np.ndarray:
        out = made(self, unknown_is_occupied)
        if self is grid:
            fields.append(id(out))
        return out

    def inflated(self: OccupancyGrid, radius_m: float, *args: Any, **kw: Any) -> OccupancyGrid:
        if self is grid:
            inflations.append((radius_m, id(kw.get("distance_m"))))
        return inflate(self, radius_m, *args, **kw)

    monkeypatch.setattr(OccupancyGrid, "distance_to_obstacle_m", field)
    monkeypatch.setattr(OccupancyGrid, "inflate", inflated)
    result = compute_plan(_request(grid))
    assert result.length_m > 0
    # the plain attempt succeeded and a clearance was asked for, so the roomier one ran too,
    # both on the one field made for this grid
    assert len(fields) == 1
    assert inflations == [(0.3, fields[0]), (pytest.approx(0.45), fields[0])]


def test_a_fallback_grid_is_inflated_by_its_own_distance_field() -> None:
    walled = _room(slice(1, 79))  # the wall spans the room: no way on this grid
    with pytest.raises(NoPath):
        compute_plan(_request(walled))
    result = compute_plan(_request(walled, fallbacks=(_room(),)))  # the fallback has a way
    assert result.stats["fallback"] == 0 and result.length_m > 4.0
