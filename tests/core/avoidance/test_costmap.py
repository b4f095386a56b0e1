import math

import numpy as np

from core.avoidance.costmap import CostmapOptions, ObstacleLayer
from core.avoidance.pathcheck import first_blocked_index
from core.geometry import Pose
from core.maps import OccupancyGrid
from core.robot import P3DX

FRONT = P3DX.front_sonar_poses
EMPTY = OccupancyGrid.from_array(np.zeros((100, 100), dtype=bool), 0.1)


def ranges_with(index: int, value: float) -> list[float]:
    r = [math.inf] * 8
    r[index] = value
    return r


def hit_point(pose: Pose, sensor: int, range_m: float, off_rad: float = 0.0) -> tuple[float, float]:
    sx, sy, th = FRONT[sensor]
    th += off_rad
    return pose.transform_point(sx + range_m * math.cos(th), sy + range_m * math.sin(th))


def test_repeated_echoes_mark_an_obstacle_that_fades_when_no_longer_seen() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    layer.update(0.0, pose, ranges_with(3, 1.0), FRONT)
    assert layer.combined().is_free(*hit_point(pose, 3, 1.0))  # one echo is not enough
    for k in range(1, 4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    assert not layer.combined().is_free(*hit_point(pose, 3, 1.0))
    layer.update(120.0, pose, [math.inf] * 8, [])
    assert layer.combined().is_free(*hit_point(pose, 3, 1.0))


def test_an_echo_marks_near_the_beam_axis_not_at_the_edge_of_the_cone() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(3):
        layer.update(0.1 * k, pose, ranges_with(0, 1.5), FRONT)  # the left side sonar
    grid = layer.combined()
    assert not grid.is_free(*hit_point(pose, 0, 1.5))
    assert grid.is_free(*hit_point(pose, 0, 1.5, math.radians(14.0)))


def test_beams_that_see_farther_clear_an_obstacle_that_left() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    v = layer.version
    for k in range(4, 12):
        layer.update(0.1 * k, pose, ranges_with(3, 2.5), FRONT)
    assert layer.version > v
    assert layer.combined().is_free(*hit_point(pose, 3, 1.0))


def test_echoes_of_a_mapped_wall_mark_nothing() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[:, 40:] = True  # a wall at x = 4 m
    wall = OccupancyGrid.from_array(occ, 0.1)
    layer = ObstacleLayer(wall)
    pose = Pose(3.0, 5.0, 0.0)
    reading = 1.0 - FRONT[3][0]  # sonar 3 sees the wall where the map has it
    for k in range(5):
        layer.update(0.1 * k, pose, ranges_with(3, reading), FRONT)
    assert not layer.marked().any()
    for k in range(5, 10):  # something 0.5 m nearer than the wall is marked
        layer.update(0.1 * k, pose, ranges_with(3, reading - 0.5), FRONT)
    assert layer.marked().any()


def test_far_echoes_are_not_marked() -> None:
    layer = ObstacleLayer(EMPTY)
    layer.update(0.0, Pose(2.0, 5.0, 0.0), ranges_with(3, 4.0), FRONT)
    assert not layer.marked().any()


def test_grown_echoes_keep_a_margin_for_replanning() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    x, y = hit_point(pose, 3, 1.0)
    assert layer.combined().is_free(x + 0.25, y)
    assert not layer.combined(grow_m=0.4).is_free(x + 0.25, y)


def test_first_blocked_index_finds_the_pose_entering_an_obstacle() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[40:60, 50:55] = True
    inflated = OccupancyGrid.from_array(occ, 0.1).inflate(0.25)
    xs = np.linspace(1.0, 9.0, 81)
    poses = np.stack([xs, np.full_like(xs, 5.0), np.zeros_like(xs)], axis=1)
    i = first_blocked_index(inflated, poses)
    assert i is not None and math.isclose(poses[i, 0], 4.8, abs_tol=0.11)
    assert first_blocked_index(inflated, poses[:30]) is None


def test_a_pinned_obstacle_outlasts_the_fading_until_a_beam_sees_through_it() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    x, y = hit_point(pose, 3, 1.0)
    layer.pin(x, y, 0.5, duration_s=120.0)
    layer.update(60.0, pose, [math.inf] * 8, [])  # a minute later, unseen: faded but held
    assert not layer.combined().is_free(x, y)
    layer.update(60.1, pose, ranges_with(3, 2.5), FRONT)  # seen through
    assert layer.combined().is_free(x, y)


def test_a_pin_holds_against_rays_that_end_on_the_obstacle_just_behind_or_pass_far_off() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    x, y = hit_point(pose, 3, 1.0)
    layer.pin(x, y, 0.5, duration_s=120.0)
    # the echo 0.3 m farther: the ray crosses the marked cells and ends on what stands behind
    layer.update(60.0, pose, ranges_with(3, 1.3), FRONT)
    assert not layer.combined().is_free(x, y)
    axis = FRONT[3][2]  # the ray sees 0.65 m past the cells, but from 1.7 m
    back = Pose(2.0 - 0.7 * math.cos(axis), 5.0 - 0.7 * math.sin(axis), 0.0)
    layer.update(60.1, back, ranges_with(3, 2.5), FRONT)
    assert not layer.combined().is_free(x, y)
    layer.update(60.2, pose, ranges_with(3, 1.0 + layer.options.unpin_beyond_m + 0.2), FRONT)
    assert layer.combined().is_free(x, y)  # seen through from near by and well past it


def test_shrinking_drops_an_arc_seen_from_one_place_but_keeps_the_map() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[:, 80:] = True
    layer = ObstacleLayer(OccupancyGrid.from_array(occ, 0.1))
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.1), FRONT)
    assert layer.marked().any()
    shrunk = layer.combined(grow_m=-0.1)
    assert shrunk.is_free(*hit_point(pose, 3, 1.1)) and not shrunk.is_free(9.0, 5.0)


def test_the_kept_mask_is_the_evidence_over_the_threshold_or_pinned_after_every_update() -> None:
    layer = ObstacleLayer(EMPTY)
    rng = np.random.default_rng(3)
    threshold = layer.options.occupied_logodds
    marked_ever = False
    for k in range(60):
        pose = Pose(2.0 + 0.01 * k, 5.0, 0.05 * math.sin(k))
        ranges = [float(r) if r < 2.5 else math.inf for r in rng.uniform(0.4, 3.0, 8)]
        ranges[3] = 1.0 if k < 30 else 2.5  # an obstacle ahead, then seen through
        layer.update(0.1 * k if k < 40 else k - 36.0, pose, ranges, FRONT)
        if k == 20:
            layer.pin(*hit_point(pose, 3, 1.0), 1.0, duration_s=25.0)
        held = layer._pinned_until > (layer._t_s or 0.0)
        expected = (layer._logodds >= threshold) | held
        assert np.array_equal(layer.marked(), expected), f"update {k}"
        assert np.abs(layer._logodds).max() <= layer.options.clamp_logodds
        marked_ever |= bool(expected.any())
    assert marked_ever  # the readings did mark something, so the comparison meant something


def test_changing_the_returned_mask_does_not_change_the_layer() -> None:
    layer = ObstacleLayer(EMPTY)
    pose = Pose(2.0, 5.0, 0.0)
    for k in range(4):
        layer.update(0.1 * k, pose, ranges_with(3, 1.0), FRONT)
    mask = layer.marked()
    count = int(mask.sum())
    mask[:] = False
    assert int(layer.marked().sum()) == count > 0


def test_shrunk_echoes_keep_only_the_cells_deeper_inside_than_the_shrink() -> None:
    layer = ObstacleLayer(EMPTY)  # 0.1 m cells
    marked = np.zeros(EMPTY.shape, dtype=bool)
    marked[40:47, 40:47] = True  # 7 × 7 cells of echoes
    layer._marked = marked  # as the layer's updates would leave them
    # a cell's depth is the distance to the nearest unmarked cell centre: 0.1 m on the rim,
    # 0.4 m at the centre; shrinking by 0.25 m keeps the cells deeper than that (the 3 × 3 core)
    shrunk = layer.combined(grow_m=-0.25).occupied()
    expected = np.zeros(EMPTY.shape, dtype=bool)
    expected[42:45, 42:45] = True
    np.testing.assert_array_equal(shrunk, expected)
    # echoes that cover the whole map have no rim to shrink from: they all stay
    layer._marked = np.ones(EMPTY.shape, dtype=bool)
    assert layer.combined(grow_m=-0.25).occupied().all()


def _stare(layer: ObstacleLayer, pose: Pose, sensor: int, range_m: float, n: int) -> None:
    """``n`` readings 0.1 s apart of one sonar alone (no neighbour clears its arc) from one
    pose, all the same echo."""
    t0 = layer._t_s or 0.0
    for k in range(n):
        layer.update(t0 + 0.1 * (k + 1), pose, [range_m], [FRONT[sensor]])


def test_one_viewpoint_marks_the_beam_axis_however_long_it_looks_not_the_arc() -> None:
    pose = Pose(2.0, 5.0, 0.0)
    capped, uncapped = ObstacleLayer(EMPTY), ObstacleLayer(EMPTY, CostmapOptions(
        view_cap_logodds=math.inf))  # fmt: skip
    for layer in (capped, uncapped):
        _stare(layer, pose, 3, 1.5, 50)  # five seconds in front of one object
    flank = hit_point(pose, 3, 1.5, math.radians(8.0))
    assert not capped.combined().is_free(*hit_point(pose, 3, 1.5))  # refreshed, still there
    assert capped.combined().is_free(*flank)
    assert not uncapped.combined().is_free(*flank)  # each look added to the last


def test_a_robot_driving_by_marks_an_object_as_often_as_it_sees_it_from_somewhere_new() -> None:
    fine = OccupancyGrid.from_array(np.zeros((200, 200), dtype=bool), 0.05)
    obj = (4.025, 5.275)  # a post (a cell centre), the front sonar 3 (10° left) sees it
    # marked only past three looks' evidence: what one view gives (two looks) is not enough
    strict = CostmapOptions(occupied_logodds=2.6)
    layers = ObstacleLayer(fine, strict), ObstacleLayer(fine, CostmapOptions(
        occupied_logodds=2.6, view_cap_logodds=math.inf))  # fmt: skip
    sx, sy, sth = FRONT[3]
    for k in range(30):  # 0.3 m/s: 3 cm a reading, a new view every other reading
        pose = Pose(2.0 + 0.03 * k, 5.0, 0.0)
        ox, oy = pose.transform_point(sx, sy)
        r = math.dist((ox, oy), obj)
        off = abs(math.remainder(math.atan2(obj[1] - oy, obj[0] - ox) - sth, math.tau))
        for layer in layers:
            layer.update(0.1 * k, pose, [r if off <= math.radians(15.0) else math.inf], [FRONT[3]])
    assert not any(layer.combined().is_free(*obj) for layer in layers)


def test_a_capped_look_and_a_new_views_weak_one_do_not_add_up() -> None:
    # sonar 3 stares at a steady echo (its looks capped); the neighbouring sonar 4, whose
    # echo flickers by 7 cm, is a new view every reading and reaches the same cells weakly
    fine = OccupancyGrid.from_array(np.zeros((200, 200), dtype=bool), 0.05)
    layer, pose = ObstacleLayer(fine), Pose(2.0, 5.0, 0.0)
    for i in range(60):
        layer.update(0.1 * (i + 1), pose, [1.5, 1.5 if i % 2 == 0 else 1.57], [FRONT[3], FRONT[4]])
    grid = layer.combined()
    assert not grid.is_free(*hit_point(pose, 3, 1.5))
    assert grid.is_free(*hit_point(pose, 3, 1.5, math.radians(-8.0)))  # 3.99 when they added
