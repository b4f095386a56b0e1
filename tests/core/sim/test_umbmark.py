"""UMBmark on the simulated P3-DX recovers the plant's E_d and E_b; the ARIA corrections."""

import math
from dataclasses import replace

import pytest

from core.calibration.square import PoseTruth, SquareOptions, drive_square, run_squares
from core.calibration.umbmark import (
    SquareNotCompleted,
    SquareRun,
    aria_corrections,
    estimate_errors,
    square_return_error,
)
from core.errors import InvalidParameter
from core.geometry import Pose
from core.messages import DriveCommand, Observation
from core.robot import P3DX
from core.sim.plant import DiffDrivePlant, PlantOptions, plant_profile

L_M = 4.0


def squares(options: PlantOptions, runs: int) -> tuple[SquareRun, ...]:
    plant = DiffDrivePlant(options=options)
    return run_squares(plant.step, PoseTruth(lambda: plant.true_pose), runs)


def test_the_ideal_plant_closes_the_square_and_measures_no_error() -> None:
    plant = DiffDrivePlant()
    end = drive_square(plant.step, "ccw", SquareOptions())
    assert math.hypot(end.x, end.y) < 0.01  # the controller returns to the start mark
    est = estimate_errors(squares(PlantOptions(), 1), L_M, P3DX.track_m)
    assert est.e_d == pytest.approx(1.0, abs=1e-5) and est.e_b == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("e_d, e_b", [(1.003, 1.015), (1.0, 1.02), (1.005, 1.0), (0.997, 0.985)])
def test_without_noise_the_exact_fit_recovers_the_plant_within_0_01_percent(
    e_d: float, e_b: float
) -> None:
    runs = squares(PlantOptions(wheel_diameter_ratio=e_d, track_scale=e_b), 1)
    for axes in ("x", "xy"):
        est = estimate_errors(runs, L_M, P3DX.track_m, axes)
        assert est.e_d == pytest.approx(e_d, rel=1e-4)
        assert est.e_b == pytest.approx(e_b, rel=1e-4)
        # signs: α > 0 when the true track is wider, β > 0 when the right wheel is larger
        assert est.alpha_rad * (e_b - 1) >= 0 and est.beta_rad * (e_d - 1) >= 0


def test_the_papers_first_order_formulas_misread_e_b_by_the_square_of_the_errors() -> None:
    runs = squares(PlantOptions(wheel_diameter_ratio=1.005), 1)
    paper = estimate_errors(runs, L_M, P3DX.track_m, "x", "paper")
    # β = 0.056 rad per leg: the β² terms move the centroids by about 2 cm, α by 0.27°
    assert paper.e_b == pytest.approx(0.997, abs=0.0005)
    assert paper.e_d == pytest.approx(1.005, rel=2e-4)


def test_with_noise_20_squares_each_way_recover_the_uncalibrated_plant() -> None:
    # over seeds 0-39 the errors scatter by 0.11 % (E_b) and 0.017 % (E_d), 1σ
    runs = squares(replace(plant_profile("uncalibrated"), seed=0), 20)
    est = estimate_errors(runs, L_M, P3DX.track_m)
    assert est.e_b == pytest.approx(1.015, rel=0.003)
    assert est.e_d == pytest.approx(1.003, rel=0.001)
    # the reported standard errors match that scatter, and cover the truth
    assert 0.0008 < est.e_b_stderr < 0.0015 and 0.00012 < est.e_d_stderr < 0.00022
    assert abs(est.e_b - 1.015) < 3 * est.e_b_stderr
    assert abs(est.e_d - 1.003) < 3 * est.e_d_stderr


def test_exact_return_errors_agree_with_the_first_order_model_for_small_errors() -> None:
    alpha, beta = 1e-4, -3e-4
    cw = square_return_error("cw", L_M, alpha, beta)
    ccw = square_return_error("ccw", L_M, alpha, beta)
    # second-order terms are of relative size α, β: below 0.1 % here
    assert cw == pytest.approx((-2 * L_M * (alpha + beta),) * 2, rel=1e-3)
    assert ccw == pytest.approx((2 * L_M * (beta - alpha), -2 * L_M * (beta - alpha)), rel=1e-3)
    runs = [SquareRun("cw", 0, (0.0, 0.0), cw), SquareRun("ccw", 0, (0.0, 0.0), ccw)]
    paper = estimate_errors(runs, L_M, P3DX.track_m, "x", "paper")
    assert paper.alpha_rad == pytest.approx(alpha, rel=1e-2)
    assert paper.beta_rad == pytest.approx(beta, rel=1e-2)
    assert paper.e_b == pytest.approx((math.pi / 2) / (math.pi / 2 - paper.alpha_rad))
    assert math.isnan(paper.e_b_stderr)  # one run per direction has no scatter


def test_one_direction_alone_is_refused() -> None:
    runs = [SquareRun("cw", i, (0.0, 0.0), (0.1, 0.1)) for i in range(3)]
    with pytest.raises(InvalidParameter, match="both directions; got 3 clockwise and 0"):
        estimate_errors(runs, L_M, P3DX.track_m)


def test_aria_corrections_drift_factor_and_rev_count() -> None:
    fix = aria_corrections(1.003, 1.015, P3DX.track_m, rev_count=1000)
    # the left count must shrink by 1/1.003: 8192 × (1/1.003 − 1) = −24.5
    assert fix.drift_factor == -25
    assert fix.rev_count == 1015 and fix.rev_count_scale == 1.015
    assert fix.track_m == pytest.approx(1.015 * P3DX.track_m)
    assert fix.left_wheel_factor == pytest.approx(2 / 2.003)
    assert fix.right_wheel_factor == pytest.approx(2 / (1 / 1.003 + 1))
    # measured with DriftFactor 100 in place: (1 + 100/8192)/1.003 − 1 = 75.2 units
    assert aria_corrections(1.003, 1.0, P3DX.track_m, drift_factor=100).drift_factor == 75
    assert aria_corrections(1.0, 1.0, P3DX.track_m).rev_count is None
    with pytest.raises(InvalidParameter, match="RevCount is a positive 16-bit"):
        aria_corrections(1.0, 1.0, P3DX.track_m, rev_count=0)
    with pytest.raises(InvalidParameter, match="e_d must be a ratio near 1.0"):
        aria_corrections(float("nan"), 1.0, P3DX.track_m)


def test_a_robot_that_does_not_move_stops_the_test_with_a_reason() -> None:
    t = [0.0]

    def stuck(cmd: DriveCommand) -> Observation:
        t[0] += 0.1
        return Observation(t_s=t[0], pose=Pose())

    with pytest.raises(SquareNotCompleted, match="a straight leg took longer than 60 s"):
        drive_square(stuck, "cw", SquareOptions())


def test_bad_square_options_are_refused() -> None:
    with pytest.raises(InvalidParameter, match="side_m must be positive"):
        SquareOptions(side_m=0.0)
    with pytest.raises(InvalidParameter, match="runs must be at least 1"):
        run_squares(DiffDrivePlant().step, PoseTruth(lambda: Pose()), 0)
