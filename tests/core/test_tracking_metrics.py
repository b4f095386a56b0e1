import math

import numpy as np
import pytest

from core.control import make_controller
from core.scenarios.metrics import path_length_m, tracking_errors_m, tracking_metrics
from core.scenarios.tracking import COLUMNS, TAIL_S, run_tracking
from core.sim.plant import DiffDrivePlant
from core.trajectory import make_shape


def test_metrics_of_a_known_error_signal() -> None:
    t = np.arange(0, 12.01, 1.0)
    ref = np.column_stack((t, np.zeros_like(t)))
    err = np.where(t < 5, 0.5, 0.1)
    err[-1] = 0.3  # after the reference's end (10 s)
    pos = ref + np.column_stack((np.zeros_like(t), err))
    wheels = np.column_stack((t * 0.01, -t * 0.02))
    m = tracking_metrics(t, ref, pos, wheels, steady_until_s=10.0)
    assert m.max_error_m == pytest.approx(0.5)
    assert m.steady_max_error_m == pytest.approx(0.1)
    assert m.final_error_m == pytest.approx(0.3)
    assert m.rms_error_m == pytest.approx(math.sqrt(np.mean(err**2)))
    assert m.max_wheel_speed_mps == pytest.approx(0.24)


def test_errors_and_length() -> None:
    assert tracking_errors_m([[0, 0], [1, 1]], [[3, 4], [1, 1]]) == pytest.approx([5, 0])
    assert path_length_m([[0, 0], [3, 4], [3, 5]]) == pytest.approx(6.0)
    assert path_length_m([[1, 1]]) == 0.0


def test_run_lasts_the_reference_plus_the_tail_and_starts_at_rest() -> None:
    ref = make_shape("circle", 40, 1.0)
    run = run_tracking(ref, make_controller("kanayama"), DiffDrivePlant())
    assert run.t_s[-1] == pytest.approx(40 + TAIL_S)
    assert run.table().shape == (len(run.t_s), len(COLUMNS))
    assert run.error_m[0] == 0.0 and np.all(run.wheels[0] == 0.0)
    # the circle is 2π m long (plus the start-up catch-up); odometry is the truth without slip
    assert run.metrics().path_length_m == pytest.approx(2 * math.pi, rel=0.05)
    assert np.abs(run.odom[:, :2] - run.true[:, :2]).max() < 1e-4
