import math

import pytest

from core.avoidance import ImpedanceAvoidance, ImpedanceParams

FAR = [math.inf] * 8


def test_no_echo_inside_d_div_leaves_the_command_alone() -> None:
    avoid = ImpedanceAvoidance()
    assert avoid.apply(0.3, 0.1, FAR) == (0.3, 0.1)
    assert avoid.apply(0.3, 0.1, [1.0] * 8) == (0.3, 0.1)


def test_obstacle_ahead_left_turns_right_and_slows() -> None:
    ranges = list(FAR)
    ranges[3] = 0.6  # sensor 3 looks 10° left of ahead
    dev = ImpedanceAvoidance().deviation(ranges)
    assert dev.active and dev.sensor == 3
    assert math.isclose(dev.phi_rad, -math.atan(8.0 / 0.15))
    vx, vy = ImpedanceAvoidance().apply(0.3, 0.0, ranges)
    assert math.isclose(math.hypot(vx, vy), 0.15) and vy < 0


def test_obstacle_on_the_right_turns_left() -> None:
    ranges = list(FAR)
    ranges[5] = 0.5
    dev = ImpedanceAvoidance().deviation(ranges)
    assert dev.active and dev.sensor == 5
    assert math.isclose(dev.phi_rad, math.atan(8.0 / 0.05))  # 0.5 m, 0.05 m past d_min


def test_smaller_k_turns_less() -> None:
    ranges = list(FAR)
    ranges[4] = 0.9
    wide = ImpedanceAvoidance(ImpedanceParams(d_div_m=(1.0,) * 8, k_m=8.0)).deviation(ranges)
    soft = ImpedanceAvoidance(ImpedanceParams(d_div_m=(1.0,) * 8, k_m=2.0)).deviation(ranges)
    assert abs(soft.phi_rad) < abs(wide.phi_rad) < math.pi / 2


def test_thesis_beta_of_4_5_is_refused() -> None:
    with pytest.raises(ValueError, match="beta"):
        ImpedanceParams(beta=4.5)
