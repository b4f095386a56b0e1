import math
from typing import Any

import numpy as np
import pytest

from core.geometry import Pose
from core.maps import OccupancyGrid
from core.sim.sonar import SonarOptions, SonarRing

EXACT: dict[str, Any] = {"noise_std_m": 0.0, "noise_frac": 0.0, "dropout_prob": 0.0}


def wall_at_x(x_m: float, size_m: float = 10.0, res: float = 0.05) -> OccupancyGrid:
    n = round(size_m / res)
    occ = np.zeros((n, n), dtype=bool)
    occ[:, round(x_m / res) :] = True
    return OccupancyGrid.from_array(occ, res)


def test_front_sonars_read_the_distance_to_a_wall_ahead() -> None:
    ring = SonarRing(SonarOptions(**EXACT))
    ranges = ring.exact_ranges(wall_at_x(6.0), Pose(5.0, 5.0, 0.0))
    # sonars 3 and 4 sit 0.166 m ahead of the centre; their cones include the wall's normal
    assert ranges[3] == pytest.approx(0.834, abs=1e-6) and ranges[4] == pytest.approx(
        0.834, abs=1e-6
    )
    assert all(r >= 0.834 - 1e-6 for r in ranges)


def test_a_surface_seen_at_grazing_incidence_gives_no_echo() -> None:
    one_ray = SonarOptions(poses=((0.0, 0.0, 0.0),), rays_per_cone=1, cone_rad=0.0, **EXACT)
    ring = SonarRing(one_ray)
    grid = wall_at_x(5.5)
    steep = ring.exact_ranges(grid, Pose(5.0, 5.0, math.radians(60)))[0]
    grazing = ring.exact_ranges(grid, Pose(5.0, 5.0, math.radians(80)))[0]
    assert steep == pytest.approx(0.5 / math.cos(math.radians(60)), abs=0.06)
    assert grazing == math.inf


def test_nothing_within_range_reads_infinity() -> None:
    ring = SonarRing(SonarOptions(**EXACT))
    ranges = ring.exact_ranges(wall_at_x(9.95, size_m=20.0), Pose(1.0, 10.0, 0.0))
    assert np.isinf(ranges).all()


def test_noise_and_dropouts_are_seeded() -> None:
    opts = SonarOptions(noise_std_m=0.01, noise_frac=0.0, dropout_prob=0.2)
    grid, pose = wall_at_x(6.0), Pose(5.0, 5.0, 0.0)
    a = [SonarRing(opts, seed=3).measure(grid, pose) for _ in range(2)]
    assert a[0] == a[1]
    ring = SonarRing(opts, seed=4)
    readings = np.array([ring.measure(grid, pose) for _ in range(300)])
    assert 0.12 < np.isinf(readings[:, 1:7]).mean() < 0.28  # 0 and 7 see the wall at grazing
    sonar3 = readings[:, 3][np.isfinite(readings[:, 3])]
    assert sonar3.std() == pytest.approx(0.01, rel=0.3) and sonar3.mean() == pytest.approx(
        0.834, abs=0.005
    )


def test_the_rear_ring_sees_what_is_behind_the_robot() -> None:
    from core.robot import P3DX

    ring = SonarRing(SonarOptions(poses=P3DX.sonar_poses, **EXACT))
    ranges = ring.exact_ranges(wall_at_x(6.0), Pose(5.0, 5.0, math.pi))  # the wall is behind
    assert len(ranges) == 16
    assert np.isinf(ranges[3]) and ranges[11] == pytest.approx(1.0 - 0.255, abs=1e-6)


def test_a_moving_obstacle_coming_closer_reads_shorter_ranges() -> None:
    from core.maps.world import Obstacle, World
    from core.sim.robot import MapWorld

    walker = Obstacle("walker", "circle", 9.0, 5.0, 1.7, radius_m=0.3, velocity_mps=(-0.5, 0.0))
    world = MapWorld(OccupancyGrid.from_array(np.zeros((200, 200), dtype=bool), 0.05),
                     World(obstacles=(walker,)))  # fmt: skip
    ring = SonarRing(SonarOptions(**EXACT))
    pose = Pose(5.0, 5.0, 0.0)
    ahead = [min(ring.exact_ranges(world.visible(t), pose)[3:5]) for t in (0.0, 2.0, 4.0)]
    assert ahead[0] == pytest.approx(9.0 - 0.3 - 5.166, abs=0.06)
    assert ahead[0] - ahead[1] == pytest.approx(1.0, abs=0.06)
    assert ahead[1] - ahead[2] == pytest.approx(1.0, abs=0.06)
