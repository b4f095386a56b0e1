import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from core.geometry import Pose, angle_diff, apart_from_previous, wrap_angle

finite = st.floats(-1e3, 1e3, allow_nan=False)
angles = st.floats(-50.0, 50.0, allow_nan=False)


@given(angles)
def test_wrap_angle_lands_in_half_open_interval_and_keeps_direction(a: float) -> None:
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


@given(finite, finite, angles, finite, finite, angles)
def test_compose_with_inverse_is_identity(
    x: float, y: float, t: float, x2: float, y2: float, t2: float
) -> None:
    p, q = Pose(x, y, t), Pose(x2, y2, t2)
    back = p.compose(q.relative_to(p))
    assert math.isclose(back.x, q.x, abs_tol=1e-6)
    assert math.isclose(back.y, q.y, abs_tol=1e-6)
    assert abs(angle_diff(back.theta, q.theta)) < 1e-9


def test_compose_moves_a_point_ahead_of_a_rotated_robot() -> None:
    robot = Pose(1.0, 2.0, math.pi / 2)
    ahead = robot.compose(Pose(1.0, 0.0, 0.0))
    assert math.isclose(ahead.x, 1.0, abs_tol=1e-12) and math.isclose(ahead.y, 3.0)


def test_apart_from_previous_drops_repeated_points_and_keeps_the_first() -> None:
    pts = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 5e-7], [1.0, 1.0]])
    assert apart_from_previous(pts).tolist() == [True, False, True, True, True]
    assert apart_from_previous(pts, 1e-6).tolist() == [True, False, True, False, True]
