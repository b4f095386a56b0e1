"""PathReference.sample: knots hit exactly, speed consistent with the distance covered."""

import math

import numpy as np

from core.trajectory.path import time_parameterize

# an L-shaped route with a corner turned on the spot, then a gentle bend
POSES = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.5, math.pi / 2], [3.0, 2.5, 0.8]])


def test_the_reference_passes_every_knot_at_its_departure_time() -> None:
    ref = time_parameterize(POSES)
    for k in range(len(ref.points) - 1):
        s = ref.sample(float(ref.depart[k]))
        assert (s.x_m, s.y_m) == tuple(ref.points[k])  # exactly: no distance covered yet
    end = ref.sample(ref.duration_s + 5.0)
    assert (end.x_m, end.y_m) == tuple(ref.points[-1])
    assert math.isclose(end.theta_rad, 0.8, abs_tol=1e-12) and end.v_mps == 0.0


def test_the_distance_covered_between_samples_is_the_mean_speed_times_the_step() -> None:
    ref = time_parameterize(POSES)
    dt = 0.01
    times = np.arange(0.0, ref.duration_s, dt)
    samples = [ref.sample(float(t)) for t in times]
    for a, b in zip(samples, samples[1:], strict=False):
        moved = math.hypot(b.x_m - a.x_m, b.y_m - a.y_m)
        # constant acceleration within a piece: the trapezoid rule is exact there, and a
        # step across a knot errs by at most the change of speed times the step
        assert abs(moved - 0.5 * (abs(a.v_mps) + abs(b.v_mps)) * dt) < 2e-4
    assert all(type(s.x_m) is float and type(s.vx_mps) is float for s in samples)
