"""Dubins and Reeds–Shepp: known lengths, exact end poses, RS ≤ Dubins."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from core.geometry import Pose, angle_diff
from core.planning import dubins, reeds_shepp

coord = st.floats(-5.0, 5.0)
angle = st.floats(-math.pi, math.pi)
radius = st.floats(0.2, 2.0)


@pytest.mark.parametrize(
    ("goal", "r", "length"),
    [
        (Pose(3.0, 0.0, 0.0), 1.0, 3.0),  # straight ahead
        (Pose(1.0, 1.0, math.pi / 2), 1.0, math.pi / 2),  # quarter circle left
        (Pose(0.5, -0.5, -math.pi / 2), 0.5, math.pi / 4),  # quarter circle right
        (Pose(0.0, 2.0, math.pi), 1.0, math.pi),  # U-turn left
        (Pose(2.0, 2.0, 0.0), 1.0, math.pi),  # S-bend: L quarter, R quarter
        (Pose(1.0, 3.0, math.pi / 2), 1.0, math.pi / 2 + 2.0),  # quarter then 2 m straight
    ],
)
def test_dubins_known_lengths(goal: Pose, r: float, length: float) -> None:
    assert dubins.shortest_path(Pose(), goal, r).length_m == pytest.approx(length, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(coord, coord, angle, coord, coord, angle, radius)
@example(0.0, 0.0, 0.0, 3.9084937146448915e-09, 0.0, 0.0, 1.0)  # a goal 4 nm off: length 0
def test_every_dubins_word_ends_exactly_at_the_goal(
    x0: float, y0: float, t0: float, x1: float, y1: float, t1: float, r: float
) -> None:
    a, b = Pose(x0, y0, t0), Pose(x1, y1, t1)
    paths = dubins.all_paths(a, b, r)
    assert paths and paths[0].word == min(paths, key=lambda p: p.length_m).word
    for p in paths:
        e = p.end
        assert math.hypot(e.x - b.x, e.y - b.y) < 1e-8
        assert abs(angle_diff(e.theta, b.theta)) < 1e-8
        # no shorter than the straight line, less what the end may miss the goal by
        assert p.length_m >= math.hypot(x1 - x0, y1 - y0) - 1e-8
        assert all(q >= 0 for q in p.params)


@settings(max_examples=300, deadline=None)
@given(coord, coord, angle, coord, coord, angle, radius)
def test_every_reeds_shepp_word_ends_exactly_and_is_no_longer_than_dubins(
    x0: float, y0: float, t0: float, x1: float, y1: float, t1: float, r: float
) -> None:
    a, b = Pose(x0, y0, t0), Pose(x1, y1, t1)
    for p in reeds_shepp.all_paths(a, b, r):
        e = p.end
        assert math.hypot(e.x - b.x, e.y - b.y) < 1e-8
        assert abs(angle_diff(e.theta, b.theta)) < 1e-8
    rs = reeds_shepp.shortest_path(a, b, r)
    assert rs.length_m <= dubins.shortest_path(a, b, r).length_m + 1e-9


def test_reeds_shepp_backs_straight_up() -> None:
    p = reeds_shepp.shortest_path(Pose(), Pose(-2.0, 0.0, 0.0), 0.5)
    assert p.length_m == pytest.approx(2.0)
    assert min(p.params) < 0


def test_sampling_keeps_the_step_and_both_ends() -> None:
    p = dubins.shortest_path(Pose(0, 0, 0), Pose(2.0, 1.0, math.pi / 2), 0.5)
    s = p.sample(0.05)
    steps = [math.hypot(*(s[i + 1, :2] - s[i, :2])) for i in range(len(s) - 1)]
    assert max(steps) <= 0.05 + 1e-12
    assert s[0].tolist() == [0.0, 0.0, 0.0]
    assert s[-1, :2] == pytest.approx([2.0, 1.0], abs=1e-9)
    assert sum(steps) == pytest.approx(p.length_m, rel=1e-3)


def test_truncated_path_has_the_asked_length() -> None:
    p = dubins.shortest_path(Pose(), Pose(3.0, 2.0, 1.0), 0.5)
    assert p.truncated(1.3).length_m == pytest.approx(1.3)
    assert p.truncated(99.0).length_m == pytest.approx(p.length_m)
