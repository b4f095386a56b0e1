"""The sonar model on a known room: best at the true pose, tolerant of unmapped things."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.geometry import Pose
from core.localization.sonar_model import (
    SonarLikelihoodField,
    SonarModelOptions,
    beams_from_ranges,
)
from core.maps.grid import OccupancyGrid
from core.robot import P3DX

RES_M = 0.05


def room(extra_box: bool = False) -> OccupancyGrid:
    """A 6 × 4 m room with a 1 × 0.6 m block off-centre (and optionally an unmapped box)."""
    occ = np.zeros((80, 120), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[50:62, 80:100] = True  # block at x 4.0-5.0, y 2.5-3.1
    if extra_box:
        occ[20:28, 50:58] = True  # box at x 2.5-2.9, y 1.0-1.4
    return OccupancyGrid.from_array(occ, RES_M)


def cone_ranges(grid: OccupancyGrid, pose: Pose) -> tuple[float, ...]:
    """Noise-free sonar ranges: the nearest hit of 7 rays across each 30° cone, inf past 5 m."""
    out = []
    for sx, sy, sh in P3DX.sonar_poses:
        x, y = pose.transform_point(sx, sy)
        angles = pose.theta + sh + np.linspace(-math.radians(15), math.radians(15), 7)
        hit = float(grid.raycast_many(x, y, angles, 5.0).min())
        out.append(hit if hit < 5.0 else math.inf)
    return tuple(out)


def test_likelihood_is_highest_at_the_true_pose() -> None:
    grid = room()
    model = SonarLikelihoodField(grid)
    truth = Pose(2.0, 1.8, math.radians(30.0))
    beams = beams_from_ranges(P3DX.sonar_poses, cone_ranges(grid, truth))
    offsets = list(
        itertools.product(
            np.arange(-0.3, 0.31, 0.1), np.arange(-0.3, 0.31, 0.1), np.radians([-15, -5, 0, 5, 15])
        )
    )
    poses = np.array([[truth.x + dx, truth.y + dy, truth.theta + dt] for dx, dy, dt in offsets])
    ll = model.score(poses, beams).log_likelihood
    best = poses[int(np.argmax(ll))]
    assert best[0] == pytest.approx(truth.x, abs=1e-9)
    assert best[1] == pytest.approx(truth.y, abs=1e-9)
    assert best[2] == pytest.approx(truth.theta, abs=1e-9)
    # and clearly so: 0.3 m off scores at least a factor e⁴ worse
    far = [i for i, (dx, dy, _) in enumerate(offsets) if math.hypot(dx, dy) > 0.29]
    assert ll.max() - ll[far].max() >= 4.0


def test_unmapped_box_costs_a_bounded_penalty_not_zero() -> None:
    mapped = room()
    model = SonarLikelihoodField(mapped)
    o = model.options
    truth = Pose(1.6, 1.2, 0.0)  # the unmapped box is 0.9 m ahead
    clean = cone_ranges(mapped, truth)
    seen = cone_ranges(room(extra_box=True), truth)
    changed = [i for i, (a, b) in enumerate(zip(clean, seen, strict=True)) if b < a - 0.3]
    assert changed, "the box must shorten some readings for this test to mean anything"
    p = np.array([[truth.x, truth.y, truth.theta]])
    ll_clean = model.score(p, beams_from_ranges(P3DX.sonar_poses, clean)).log_likelihood[0]
    ll_seen = model.score(p, beams_from_ranges(P3DX.sonar_poses, seen)).log_likelihood[0]
    # each short reading costs at most log(hit / (short + rand)), not -inf
    worst = len(changed) * math.log((o.z_hit + o.z_rand) / (o.z_short + o.z_rand))
    assert ll_clean - worst - 1e-9 <= ll_seen < ll_clean


def test_an_unmapped_box_shortens_readings_and_none_reads_through_the_map() -> None:
    mapped = room()
    model = SonarLikelihoodField(mapped)
    truth = Pose(1.6, 1.2, 0.0)  # the unmapped box is 0.9 m ahead
    seen = cone_ranges(room(extra_box=True), truth)
    scores = model.score(np.array([[truth.x, truth.y, truth.theta]]), _beams(seen))
    assert scores.short[0] >= 1
    assert scores.through[0] == 0


def test_from_a_wrong_pose_echoes_read_through_mapped_walls() -> None:
    """Readings from the open middle of the room, scored 2 m north beside the block and the
    north wall: the east- and north-looking echoes come from beyond mapped surfaces."""
    grid = room()
    model = SonarLikelihoodField(grid)
    truth, wrong = Pose(2.0, 1.0, 0.0), Pose(2.0, 3.0, 0.0)
    beams = _beams(cone_ranges(grid, truth))
    poses = np.array([[truth.x, truth.y, truth.theta], [wrong.x, wrong.y, wrong.theta]])
    scores = model.score(poses, beams)
    assert scores.through[0] == 0
    assert scores.through[1] >= 3


def _walls_behind_walls() -> OccupancyGrid:
    """A 4 × 3 m room with a one-cell wall at x = 2.0 m and another 0.4 m behind it."""
    occ = np.zeros((60, 80), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[10:50, 40] = True  # x 2.00-2.05, y 0.5-2.5
    occ[10:50, 48] = True  # x 2.40-2.45
    return OccupancyGrid.from_array(occ, RES_M)


@pytest.mark.parametrize("occlusion_tol_m", [0.15, math.inf])
def test_an_echo_ending_behind_a_wall_explains_nothing(occlusion_tol_m: float) -> None:
    """One beam from 1 m before the first wall, facing it: a reading of 1.4 m ends on the
    second wall, which every ray of the cone meets only through the first; the bare
    likelihood field (no occlusion check) counts it as a hit."""
    model = SonarLikelihoodField(
        _walls_behind_walls(), SonarModelOptions(occlusion_tol_m=occlusion_tol_m)
    )
    pose = np.array([[1.0, 1.5, 0.0]])
    first, behind = (model.score(pose, np.array([[0.0, 0.0, 0.0, r]])) for r in (1.0, 1.4))
    assert first.explained[0] == 1
    if math.isinf(occlusion_tol_m):
        assert behind.explained[0] == 1
        assert behind.log_likelihood[0] >= -0.5  # a hit (measured -0.29; z_rand alone: -3.0)
    else:
        assert behind.explained[0] == 0
        o = SonarModelOptions()
        assert behind.log_likelihood[0] == pytest.approx(math.log(o.z_rand), abs=1e-6)


def test_a_blocked_ray_gives_way_to_a_clear_one_of_the_same_cone() -> None:
    """A stub of wall 0.5 m ahead blocks the cone's middle rays (the nearest end points, on the
    wall behind it) but not its edge rays, whose end points lie 5 cm from that wall."""
    occ = np.zeros((60, 80), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[28:32, 30] = True  # x 1.50-1.55, y 1.4-1.6
    occ[10:50, 48] = True  # x 2.40-2.45
    model = SonarLikelihoodField(OccupancyGrid.from_array(occ, RES_M))
    scores = model.score(np.array([[1.0, 1.5, 0.0]]), np.array([[0.0, 0.0, 0.0, 1.4]]))
    assert scores.explained[0] == 1
    assert scores.log_likelihood[0] >= -0.5  # a hit (z_rand alone: -3.0)


def _beams(ranges: tuple[float, ...]) -> np.ndarray:
    return beams_from_ranges(P3DX.sonar_poses, ranges)


def test_no_echo_is_likely_in_the_open_and_unlikely_facing_a_near_wall() -> None:
    grid = room()
    model = SonarLikelihoodField(grid)
    o = model.options
    beam = np.array([[0.0, 0.0, 0.0, math.inf]])  # one sonar looking along +x
    near_wall = np.array([[5.4, 1.0, 0.0]])  # 0.55 m from the east wall
    big = OccupancyGrid.from_array(np.zeros((20, 400), dtype=bool), RES_M)  # 20 m, no walls
    open_floor = SonarLikelihoodField(big)
    assert model.score(near_wall, beam).log_likelihood[0] == pytest.approx(math.log(o.z_miss))
    assert open_floor.score(np.array([[1.0, 0.5, 0.0]]), beam).log_likelihood[0] == pytest.approx(
        0.0
    )


def test_a_particle_in_a_wall_is_flagged() -> None:
    grid = room()
    model = SonarLikelihoodField(grid)
    beams = beams_from_ranges(P3DX.sonar_poses, (math.inf,) * 16)
    scores = model.score(np.array([[4.5, 2.8, 0.0], [2.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]), beams)
    assert scores.inside_obstacle.tolist() == [True, False, True]


def test_wrong_number_of_ranges_says_what_to_fix() -> None:
    with pytest.raises(ValueError, match="one reading per sonar"):
        beams_from_ranges(P3DX.sonar_poses, (1.0, 2.0))


def test_even_ray_count_is_refused() -> None:
    with pytest.raises(InvalidParameter, match="rays_per_cone"):
        SonarModelOptions(rays_per_cone=4)


def test_more_rays_than_the_kernel_can_mark_are_refused() -> None:
    with pytest.raises(InvalidParameter, match="rays_per_cone"):
        SonarModelOptions(rays_per_cone=65)


@pytest.mark.parametrize("tol_m", [-0.1, math.nan])
def test_a_negative_or_missing_occlusion_tolerance_is_refused(tol_m: float) -> None:
    with pytest.raises(InvalidParameter, match="occlusion_tol_m"):
        SonarModelOptions(occlusion_tol_m=tol_m)
