import math

import numpy as np
import pytest

from core.trajectory import make_shape


@pytest.mark.parametrize("shape", ["circle", "snail", "rose"])
def test_closed_shapes_start_and_end_at_origin_heading_plus_x(shape: str) -> None:
    ref = make_shape(shape, 40.0, radius_m=1.0)
    start, end = ref.sample(0.0), ref.sample(40.0)
    assert math.hypot(start.x_m, start.y_m) < 1e-12 and abs(start.theta_rad) < 1e-9
    assert math.hypot(end.x_m, end.y_m) < 1e-9
    assert start.omega_radps > 0  # counter-clockwise


def test_circle_has_radius_r_about_0_r() -> None:
    rows = make_shape("circle", 40.0, radius_m=1.0).sample_many(np.linspace(0, 40, 101))
    assert np.allclose(np.hypot(rows[:, 1], rows[:, 2] - 1.0), 1.0)
    assert math.isclose(make_shape("circle", 40.0).length_m(), 2 * math.pi, rel_tol=1e-4)


def test_velocity_is_the_derivative_of_position() -> None:
    ref = make_shape("rose", 40.0)
    h = 1e-5
    for t in (3.0, 11.0, 27.5):
        a, b, s = ref.sample(t - h), ref.sample(t + h), ref.sample(t)
        assert math.isclose((b.x_m - a.x_m) / (2 * h), s.vx_mps, abs_tol=1e-6)
        assert math.isclose((b.vy_mps - a.vy_mps) / (2 * h), s.ay_mps2, abs_tol=1e-5)
        assert math.isclose((b.theta_rad - a.theta_rad) / (2 * h), s.omega_radps, abs_tol=1e-4)


def test_snail_has_an_inner_loop() -> None:
    rows = make_shape("snail", 60.0).sample_many(np.linspace(0, 60, 2001))
    # the limaçon r = R(1/2 + cos φ) passes through its pole twice: a self-intersection
    pole = np.array([0.0, 1.5])  # the pole after placing φ=0 at the origin, rotated by -90°
    d = np.hypot(rows[:, 1] - pole[0], rows[:, 2] - pole[1])
    near = np.flatnonzero(d < 0.01)
    passes = np.split(near, np.flatnonzero(np.diff(near) > 1) + 1)
    assert len(passes) == 2  # two separate visits, not one long touch
    # at a third and two thirds of the 60 s lap (φ = ±2π/3, where 1/2 + cos φ = 0)
    times = [float(rows[p, 0].mean()) for p in passes]
    assert times == pytest.approx([20.0, 40.0], abs=0.1)


def test_line_reaches_its_end_in_t() -> None:
    ref = make_shape("line", 30.0, to_xy=(3.0, -2.0))
    end = ref.sample(30.0)
    assert (end.x_m, end.y_m) == (3.0, -2.0) and end.v_mps == 0.0
    assert math.isclose(ref.sample(10.0).v_mps, math.hypot(3, 2) / 30)


def test_bad_sizes_are_refused_with_a_message() -> None:
    with pytest.raises(ValueError, match="radius"):
        make_shape("circle", 40.0, radius_m=float("nan"))
    with pytest.raises(ValueError, match="unknown shape"):
        make_shape("square", 40.0)
