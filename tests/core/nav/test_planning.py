"""compute_plan: the plain and the roomier inflation of one grid share its distance field."""

import numpy as np
import pytest

from core.geometry import Pose
from core.maps import OccupancyGrid
from core.nav.config import ReplanRequest
from core.nav.planning import compute_plan


def _room() -> OccupancyGrid:
    occ = np.zeros((80, 120), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[20:60, 60] = True  # a wall to go round
    return OccupancyGrid.from_array(occ, 0.05)


def test_both_inflations_of_a_plan_come_from_one_distance_field(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    grid = _room()
    calls: list[int] = []
    original = OccupancyGrid.distance_to_obstacle_m

    def counted(self: OccupancyGrid, unknown_is_occupied: bool = True) -> np.ndarray:
        calls.append(id(self))
        return original(self, unknown_is_occupied)

    monkeypatch.setattr(OccupancyGrid, "distance_to_obstacle_m", counted)
    request = ReplanRequest(
        grid, Pose(1.0, 2.0, 0.0), Pose(5.0, 2.0, 0.0), "astar", {"inflate_m": 0.3}, "test",
        clearance_m=0.15,
    )  # fmt: skip
    result = compute_plan(request)
    # the plain plan succeeded and a clearance was asked for, so the roomier attempt ran too
    # (it was taken: the room leaves space for it); the field was made once for both
    assert result.length_m > 0 and calls.count(id(grid)) == 1
