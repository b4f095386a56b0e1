"""The reverse guard: a robot backing toward what the map holds stops within its stopping
distance, whether or not it has rear sonars (they miss a wall met at a grazing angle)."""

import numpy as np
import pytest

from core.avoidance.costmap import ObstacleLayer
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation
from core.nav.avoidance import CostmapAvoidance
from core.nav.config import NavigatorConfig
from core.robot import P3DX


def room_with_wall_at_x(x_m: float) -> OccupancyGrid:
    """10 × 5 m at 0.05 m, a wall from x = 0 to ``x_m`` (the rest free)."""
    occ = np.zeros((100, 200), dtype=bool)
    occ[:, : round(x_m / 0.05)] = True
    return OccupancyGrid.from_array(occ, 0.05)


@pytest.fixture
def avoidance() -> CostmapAvoidance:
    grid = room_with_wall_at_x(1.5)
    return CostmapAvoidance(NavigatorConfig(), grid, ObstacleLayer(grid), P3DX)


@pytest.fixture(params=["front", "all"])
def sonar(request: pytest.FixtureRequest) -> tuple[tuple[float, float, float], ...]:
    """The front ring alone, or all 16 sonars (rear ones too)."""
    return P3DX.front_sonar_poses if request.param == "front" else P3DX.sonar_poses


def test_backing_toward_a_mapped_wall_stops_with_or_without_rear_sonars(
    avoidance: CostmapAvoidance, sonar: tuple[tuple[float, float, float], ...]
) -> None:
    # the footprint's back 0.25 m from the wall; at 0.5 m/s the robot needs ~0.6 m to stop
    obs = Observation(t_s=0.0, pose=Pose(2.0, 2.5, 0.0), v_mps=-0.5)
    cmd, stopped = avoidance.guard_reverse(DriveCommand(-0.5, 0.3), obs, sonar)
    assert stopped and cmd == DriveCommand(0.0, 0.3)  # the turn is left as it was


def test_backing_in_the_open_and_driving_forward_pass(
    avoidance: CostmapAvoidance, sonar: tuple[tuple[float, float, float], ...]
) -> None:
    far = Observation(t_s=0.0, pose=Pose(6.0, 2.5, 0.0), v_mps=-0.5)
    assert avoidance.guard_reverse(DriveCommand(-0.5, 0.3), far, sonar) == (
        DriveCommand(-0.5, 0.3), False)  # fmt: skip
    near = Observation(t_s=0.0, pose=Pose(2.0, 2.5, 0.0), v_mps=0.3)
    assert avoidance.guard_reverse(DriveCommand(0.3, 0.0), near, sonar) == (
        DriveCommand(0.3, 0.0), False)  # fmt: skip
