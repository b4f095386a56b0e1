"""Time-parameterization: limits respected, ends at rest, reverse segments, corners."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.planning import plan
from core.robot import P3DX
from core.trajectory.path import time_parameterize
from tests.core.planning.grids import rectangles_grid

FLOOR = rectangles_grid([(3.0, 0.0, 0.6, 6.0), (6.5, 4.0, 0.6, 6.0)], 10.0, 0.1)


def _rows(poses: np.ndarray, **kw: float) -> tuple[np.ndarray, float]:
    ref = time_parameterize(poses, **kw)  # type: ignore[arg-type]
    t = np.linspace(0.0, ref.duration_s, 6000)
    return ref.sample_many(t), ref.duration_s


def _check_limits(rows: np.ndarray, a_lat: float = P3DX.accel_mps2) -> None:
    v, w = rows[:, 8], rows[:, 9]
    assert np.all(np.abs(v) <= P3DX.max_speed_mps + 1e-9)
    assert np.all(np.abs(w) <= P3DX.max_rot_speed_radps + 1e-9)
    half = P3DX.track_m / 2
    assert np.all(np.abs(v) + np.abs(w) * half <= P3DX.max_wheel_speed_mps + 1e-9)
    assert np.all(np.abs(v * w) <= a_lat + 1e-9)  # lateral acceleration v²κ = v ω
    dt = np.diff(rows[:, 0])
    acc = np.abs(np.diff(np.abs(v))) / dt
    assert np.all(acc <= P3DX.accel_mps2 * 1.01 + 1e-9)
    assert rows[0, 8] == 0.0 and rows[-1, 8] == 0.0


@pytest.mark.parametrize(
    ("name", "opts"),
    [
        ("astar", {}),
        ("astar", {"smooth": True, "connect": 3}),
        ("hybrid_astar", {}),
        ("rrtstar", {"seed": 4, "steering": "dubins", "iterations": 600}),
    ],
)
def test_limits_hold_along_planned_paths(name: str, opts: dict[str, object]) -> None:
    r = plan(FLOOR, (1.0, 1.0, 0.0), (9.0, 9.0, 0.0), planner=name, inflate_m=0.25, **opts)
    rows, duration = _rows(r.poses)
    _check_limits(rows)
    assert rows[-1, 1:3] == pytest.approx(r.poses[-1, :2], abs=1e-9)
    # no faster than the whole path at top speed
    assert duration > r.length_m / P3DX.max_speed_mps


def test_straight_line_is_a_trapezoid() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0]])
    ref = time_parameterize(poses)
    v, a = P3DX.max_speed_mps, P3DX.accel_mps2
    assert ref.duration_s == pytest.approx(6.0 / v + v / a, rel=1e-6)
    assert ref.sample(ref.duration_s / 2).v_mps == pytest.approx(v)
    assert ref.sample(0.0).theta_rad == 0.0


def test_corner_is_turned_on_the_spot() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, math.pi / 2]])
    ref = time_parameterize(poses)
    rows = ref.sample_many(np.linspace(0, ref.duration_s, 4000))
    _check_limits(rows)
    at_corner = np.hypot(rows[:, 1] - 2.0, rows[:, 2]) < 1e-9
    assert np.abs(rows[at_corner, 9]).max() > 0.5  # turning while standing
    assert np.all(rows[at_corner, 8] == 0.0)
    assert ref.length_m() == pytest.approx(4.0, abs=1e-6)


def test_reverse_segment_has_negative_speed_and_heading_against_travel() -> None:
    # drive 2 m forward along +x, then back up 1.5 m (heading stays 0)
    fwd = np.column_stack((np.linspace(0, 2, 21), np.zeros(21), np.zeros(21)))
    back = np.column_stack((np.linspace(2, 0.5, 16)[1:], np.zeros(15), np.zeros(15)))
    ref = time_parameterize(np.vstack((fwd, back)))
    rows = ref.sample_many(np.linspace(0, ref.duration_s, 3000))
    _check_limits(rows)
    assert rows[:, 8].min() < -0.3 and rows[:, 8].max() > 0.3
    assert np.allclose(np.remainder(rows[:, 7] + 1e-12, 2 * math.pi), 0.0, atol=1e-9)
    cusp = np.argmax(rows[:, 1])
    assert abs(rows[cusp, 8]) < 0.05  # stops at the cusp
    assert ref.end_pose.x == pytest.approx(0.5)


def test_tight_arc_is_slowed_by_lateral_acceleration() -> None:
    th = np.linspace(0, math.pi, 200)
    r = 0.5
    poses = np.column_stack((r * np.sin(th), r - r * np.cos(th), th))
    rows, _ = _rows(poses)
    _check_limits(rows)
    v_cap = math.sqrt(P3DX.accel_mps2 * r)
    assert np.abs(rows[:, 8]).max() == pytest.approx(v_cap, rel=0.02)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        time_parameterize(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="NaN"):
        time_parameterize(np.array([[0.0, 0.0, math.nan]]))
