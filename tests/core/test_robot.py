import math

from hypothesis import given
from hypothesis import strategies as st

from core.geometry import Pose
from core.robot import P3DX, body_to_wheels, integrate_arc, saturate_body, wheels_to_body

speeds = st.floats(-2.0, 2.0, allow_nan=False)
rates = st.floats(-6.0, 6.0, allow_nan=False)


@given(speeds, rates)
def test_forward_after_sound_inverse_is_identity(v: float, w: float) -> None:
    left, right = body_to_wheels(v, w, P3DX.track_m)
    v2, w2 = wheels_to_body(left, right, P3DX.track_m)
    assert math.isclose(v2, v, abs_tol=1e-12) and math.isclose(w2, w, abs_tol=1e-12)


def test_thesis_inverse_is_not_an_inverse() -> None:
    left, right = body_to_wheels(0.2, 0.5, 0.275, mode="thesis")
    v, w = wheels_to_body(left, right, 0.275)
    assert math.isclose(v, 0.1)  # half the commanded speed: the thesis' eq. 34 error
    assert not math.isclose(w, 0.5)


def test_track_comes_from_diffconvfactor() -> None:
    assert math.isclose(P3DX.track_m, 0.357, abs_tol=5e-4)
    assert len(P3DX.sonar_poses) == 16 and len(P3DX.front_sonar_poses) == 8


def test_arc_integration_closes_a_full_circle() -> None:
    pose = Pose()
    for _ in range(100):
        pose = integrate_arc(pose, 0.5, 2 * math.pi / 10.0, 0.1)
    assert math.hypot(pose.x, pose.y) < 1e-9


def test_quarter_turn_lands_on_the_circle() -> None:
    p = integrate_arc(Pose(), 1.0, 1.0, math.pi / 2)  # radius 1 m
    assert math.isclose(p.x, 1.0) and math.isclose(p.y, 1.0) and math.isclose(p.theta, math.pi / 2)


@given(speeds, rates)
def test_saturation_respects_limits_and_keeps_curvature(v: float, w: float) -> None:
    v2, w2 = saturate_body(v, w, P3DX)
    left, right = body_to_wheels(v2, w2, P3DX.track_m)
    assert abs(v2) <= P3DX.max_speed_mps + 1e-9
    assert abs(w2) <= P3DX.max_rot_speed_radps + 1e-9
    assert max(abs(left), abs(right)) <= P3DX.max_wheel_speed_mps + 1e-9
    if abs(v) > 1e-6 and abs(w) > 1e-6:
        assert math.isclose(w2 / v2, w / v, rel_tol=1e-6)
