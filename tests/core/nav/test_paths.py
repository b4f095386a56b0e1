"""Polyline corners made drivable: gentle ones rounded within 2 cm, sharp ones rounded only
where the arc keeps the plan's clearance, so the robot drives through instead of stopping."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core.geometry import Pose, wrap_angles
from core.maps.grid import OccupancyGrid
from core.nav.navigator import Navigator, NavigatorConfig
from core.nav.paths import SHARP_RADII_M, SHARP_TURN_MAX_RAD, round_corners
from core.planning.base import PlanResult, poses_from_points
from core.robot import P3DX
from core.trajectory.path import PathReference, time_parameterize

#: An L: 3 m east, then 3 m north (a 90° left turn at (3, 0)).
ELL = poses_from_points(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]), math.pi / 2)


def always(x_m: float, y_m: float) -> bool:
    return True


def max_step_turn_rad(poses: np.ndarray) -> float:
    """The largest heading change between consecutive segments of ``poses``."""
    d = np.diff(poses[:, :2], axis=0)
    headings = np.arctan2(d[:, 1], d[:, 0])
    return float(np.abs(wrap_angles(np.diff(headings))).max())


def gap_m(poses: np.ndarray, point: tuple[float, float]) -> float:
    """How near the polyline ``poses`` passes to ``point``."""
    a, b = poses[:-1, :2], poses[1:, :2]
    ab, q = b - a, np.asarray(point)
    t = np.clip(((q - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-18), 0.0, 1.0)
    return float(np.hypot(*(a + t[:, None] * ab - q).T).min())


def corner_radius_m(poses: np.ndarray, vertex: tuple[float, float]) -> float:
    """How far the rounded path passes from the corner's ``vertex``, as the radius of the
    tangent arc that would pass there (90° corner: distance = r (√2 − 1))."""
    return gap_m(poses, vertex) / (math.sqrt(2.0) - 1.0)


def test_without_a_clearance_test_a_sharp_corner_stays_a_vertex_turned_on_the_spot() -> None:
    out = round_corners(ELL)
    assert [tuple(p) for p in out[:, :2]] == [(0.0, 0.0), (3.0, 0.0), (3.0, 3.0)]
    ref = time_parameterize(out, P3DX, max_speed_mps=0.5)
    assert int(np.count_nonzero(ref.turn)) == 1  # one turn on the spot, at the corner


def test_a_sharp_corner_in_the_open_gets_the_widest_arc_and_no_stop() -> None:
    out = round_corners(ELL, keeps_clear=always)
    assert corner_radius_m(out, (3.0, 0.0)) == pytest.approx(SHARP_RADII_M[0], abs=0.01)
    assert max_step_turn_rad(out) < 0.5  # every step is a gentle one: nothing to stop for
    plain = time_parameterize(round_corners(ELL), P3DX, max_speed_mps=0.5)
    rounded = time_parameterize(out, P3DX, max_speed_mps=0.5)
    assert int(np.count_nonzero(rounded.turn)) == 0
    # braking to rest, turning 90° and speeding up again costs more than the arc
    assert rounded.duration_s < plain.duration_s - 1.0


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_sharp_right_turn_is_rounded_like_a_left_one(side: float) -> None:
    ell = poses_from_points(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, side * 3.0]]), side * 1.57)
    out = round_corners(ell, keeps_clear=always)
    assert corner_radius_m(out, (3.0, 0.0)) == pytest.approx(SHARP_RADII_M[0], abs=0.01)
    assert np.all(side * out[:, 1] >= -1e-9)  # the arc bends the way the corner turns
    assert max_step_turn_rad(out) < 0.5


@pytest.mark.parametrize("side", [1.0, -1.0])
@pytest.mark.parametrize("leg_m", [0.5, 0.7, 0.9, 1.2])
def test_two_arcs_that_meet_on_a_short_leg_give_no_reverse_and_no_stop(
    leg_m: float, side: float
) -> None:
    # a U-turn whose middle leg is exactly twice a radius: each arc takes half of it and the two
    # meet in one point (given twice, it made a zero-length step whose heading, arctan2(0, 0),
    # the timing read as a reverse: two turns on the spot and 5 cm backwards), in 12 headings
    u = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, side * leg_m], [0.0, side * leg_m]])
    for k in range(12):
        a = 0.3 + k * math.pi / 6
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        out = round_corners(poses_from_points(u @ rot.T, a + math.pi), keeps_clear=always)
        ref = time_parameterize(out, P3DX, max_speed_mps=0.5)
        assert np.all(ref.direction > 0) and np.abs(ref.turn).max() < 1e-9, a  # no turn on the spot
        corner = tuple(rot @ np.array([3.0, 0.0]))
        assert corner_radius_m(out, corner) == pytest.approx(leg_m / 2, abs=0.01)


def test_an_arc_that_would_cut_toward_an_obstacle_is_narrowed_or_not_made() -> None:
    # a block inside the bend, its corner 0.3 m from the vertex along the bisector
    grid = OccupancyGrid.from_array(np.zeros((80, 80), dtype=bool), 0.05, origin_xy=(-0.5, -0.5))
    cells = grid.cells.copy()
    bx, by = 3.0 - 0.3 / math.sqrt(2.0), -0.2 + 0.3 / math.sqrt(2.0)  # up-left of the vertex
    ix, iy = int((bx - -0.5) / 0.05), int((by - -0.5) / 0.05)
    cells[iy:, :ix] = 100
    walled = OccupancyGrid(cells, 0.05, (-0.5, -0.5))
    inflate_m = 0.15

    def keeps_clear(x_m: float, y_m: float) -> bool:
        return not walled.collides_circle(x_m, y_m, inflate_m)

    ell = poses_from_points(np.array([[0.2, -0.2], [3.0, -0.2], [3.0, 1.0]]), math.pi / 2)
    out = round_corners(ell, keeps_clear=keeps_clear)
    assert all(keeps_clear(float(x), float(y)) for x, y in out[:, :2])
    open_room = round_corners(ell, keeps_clear=always)
    assert corner_radius_m(out, (3.0, -0.2)) < corner_radius_m(open_room, (3.0, -0.2)) - 0.1


def test_the_arc_shares_short_segments_with_the_neighbouring_corners() -> None:
    # a 0.6 m leg between two left turns: each arc may use half of it (0.3 m of tangent)
    zig = poses_from_points(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.6], [0.0, 0.6]]), math.pi)
    out = round_corners(zig, keeps_clear=always)
    radii = [r for r in SHARP_RADII_M if r <= 0.3]
    assert corner_radius_m(out, (2.0, 0.0)) == pytest.approx(radii[0], abs=0.01)
    assert max_step_turn_rad(out) < 0.5


def test_a_turn_sharper_than_the_limit_stays_a_vertex() -> None:
    def corner(turn_rad: float) -> np.ndarray:
        end = (3.0 + 3.0 * math.cos(turn_rad), 3.0 * math.sin(turn_rad))
        pts = np.array([[0.0, 0.0], [3.0, 0.0], end])
        return round_corners(poses_from_points(pts, turn_rad), keeps_clear=always)

    assert math.isclose(SHARP_TURN_MAX_RAD, math.radians(135.0))
    assert len(corner(math.radians(134.9))) > 3  # rounded, up to the limit
    back = corner(math.radians(135.1))
    assert len(back) == 3 and tuple(back[1, :2]) == (3.0, 0.0)


def test_gentle_corners_are_rounded_within_two_centimetres_as_before() -> None:
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.6]])  # a 16.7° bend
    for test in (None, always):
        out = round_corners(poses_from_points(pts, 0.29), keeps_clear=test)
        assert 0.019 < gap_m(out, (2.0, 0.0)) <= 0.0205  # the chords between 5 cm samples


def _l_plan() -> tuple[Pose, PlanResult]:
    """A polyline plan with one 90° corner at (6, 2): east from (2, 2), then north to (6, 6)."""
    pts = np.array([[2.0, 2.0], [6.0, 2.0], [6.0, 6.0]])
    return Pose(2.0, 2.0, 0.0), PlanResult(poses_from_points(pts, math.pi / 2), 8.0, "astar")


def _stops(nav: Navigator) -> int:
    ref = nav.reference
    assert isinstance(ref, PathReference)
    return int(np.count_nonzero(ref.turn))


def _walled(block_at: tuple[float, float]) -> OccupancyGrid:
    """A 10 m room (5 cm cells) with a 0.4 m block centred at ``block_at``."""
    occ = np.zeros((200, 200), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    x, y = round(block_at[0] / 0.05), round(block_at[1] / 0.05)
    occ[y - 4 : y + 4, x - 4 : x + 4] = True
    return OccupancyGrid.from_array(occ, 0.05)


#: A 0.4 m block inside the L's bend, its nearest corner 0.3 m from the L's corner along the
#: bisector: every arc (they pass 0.10-0.25 m from the L's corner) cuts into its inflation.
IN_THE_BEND = (6.0 - 0.3 / math.sqrt(2.0) - 0.2, 2.0 + 0.3 / math.sqrt(2.0) + 0.2)


def test_the_navigator_drives_round_an_open_corner_but_not_into_a_block_inside_it() -> None:
    start, plan = _l_plan()
    open_room = Navigator(_walled((9.0, 9.0)))
    open_room.prepare(Pose(6.0, 6.0, math.pi / 2))
    open_room.accept_plan(plan, start)
    assert _stops(open_room) == 0
    boxed = Navigator(_walled(IN_THE_BEND))
    boxed.prepare(Pose(6.0, 6.0, math.pi / 2))
    boxed.accept_plan(plan, start)
    assert _stops(boxed) == 1


def test_a_plan_made_on_a_fallback_grid_is_rounded_against_that_grid() -> None:
    start, plan = _l_plan()
    blocked, clear = _walled(IN_THE_BEND), _walled((9.0, 9.0))
    for fallback, stops in ((None, 1), (0, 1), (1, 0)):
        nav = Navigator(clear)
        request = nav.start_goal(Pose(6.0, 6.0, math.pi / 2), start)
        # the echoes made the request's own grid and its first fallback blocked in the bend;
        # the second fallback is clear
        nav._pending = replace(request, grid=blocked, fallback_grids=(blocked, clear))
        stats = {} if fallback is None else {"fallback": fallback}
        nav.accept_plan(replace(plan, stats=stats), start)
        assert _stops(nav) == stops, fallback


def test_an_arc_keeps_the_inflation_the_plan_was_made_with() -> None:
    # a block in the bend 0.64 m from the corner: the arcs keep 0.40 m or more from it, enough
    # for the default inflation (0.33 m) but not for a plan made with 0.6 m
    start, plan = _l_plan()
    grid = _walled((5.35, 2.65))
    for options, stops in (({}, 0), ({"inflate_m": 0.6}, 1)):
        nav = Navigator(grid, config=NavigatorConfig(planner="astar", planner_options=options))
        nav.start_goal(Pose(6.0, 6.0, math.pi / 2), start)
        nav.accept_plan(plan, start)
        assert _stops(nav) == stops, options
