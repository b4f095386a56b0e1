import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.control import CONTROLLERS, make_controller
from core.control.mapping import velocity_to_body
from core.control.predict import DrivePredictor
from core.errors import InvalidParameter
from core.geometry import Pose
from core.messages import DriveCommand
from core.robot import P3DX
from core.scenarios.tracking import run_tracking
from core.sim.plant import DiffDrivePlant
from core.trajectory import make_shape

#: steady error bounds on the 60 s circle (the thesis: PID 0.020 m, 2-DOF 0.010 m)
CIRCLE60_BOUND_M = {"pid": 0.03, "pid2dof": 0.015, "kanayama": 0.006, "kanayama-pred": 0.004}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_controller_tracks_a_circle_within_the_wheel_limits(name: str) -> None:
    run = run_tracking(make_shape("circle", 60, 1.0), make_controller(name), DiffDrivePlant())
    m = run.metrics()
    assert m.steady_max_error_m < CIRCLE60_BOUND_M[name]
    assert m.final_error_m < 0.03
    assert m.max_wheel_speed_mps <= P3DX.max_wheel_speed_mps


def test_stronger_laws_beat_the_thesis_laws_on_the_rose() -> None:
    ref = make_shape("rose", 40, 1.0)
    steady = {
        n: run_tracking(ref, make_controller(n), DiffDrivePlant()).metrics().steady_max_error_m
        for n in CONTROLLERS
    }
    assert steady["kanayama-pred"] < steady["kanayama"] < steady["pid2dof"] < steady["pid"]
    assert steady["kanayama-pred"] < 0.152 / 2  # half the thesis' 2-DOF value


@pytest.mark.parametrize("name", ["pid", "pid2dof"])
def test_anti_windup_recovers_from_being_held(name: str) -> None:
    """Held for 10 s while the circle runs on: the integral must not take the robot away."""

    def after_release(anti_windup: bool) -> float:
        ctl = make_controller(name, params={"anti_windup": anti_windup})
        run = run_tracking(
            make_shape("circle", 40, 1.0), ctl, DiffDrivePlant(), blocked=lambda t: 5 <= t < 15
        )
        return float(run.error_m[run.t_s >= 30].max())

    with_aw, without = after_release(True), after_release(False)
    assert with_aw < 0.2
    assert without > 3 * with_aw


def test_anti_windup_limits_the_overshoot_of_a_saturating_reference() -> None:
    ref = make_shape("line", 2.5, to_xy=(4.0, 0.0))  # 1.6 m/s asked, 1.2 m/s allowed

    def overshoot(anti_windup: bool) -> float:
        ctl = make_controller("pid", params={"anti_windup": anti_windup})
        run = run_tracking(ref, ctl, DiffDrivePlant(), tail_s=15)
        assert np.abs(run.cmd[:, 0]).max() <= P3DX.max_speed_mps + 1e-9
        return float(run.odom[:, 0].max() - 4.0)

    assert overshoot(True) < 0.5 * overshoot(False)


def test_literal_thesis_two_dof_gains_diverge_on_curves() -> None:
    """What pid2dof's docstring claims: Kp 2.99, Ti 1.25 s, Td 0.20 s lose the circle."""
    literal = {"kp": 2.99, "ti_s": 1.25, "td_s": 0.20, "beta": 0.21}
    ctl = make_controller("pid2dof", params=literal)
    run = run_tracking(make_shape("circle", 40, 1.0), ctl, DiffDrivePlant())
    assert run.metrics().steady_max_error_m > 0.3


def test_thesis_mapping_cannot_back_up_after_an_overshoot() -> None:
    """v = |U| (eq. 25) chases a target behind the robot forwards: the robot runs away."""
    ref = make_shape("circle", 40, 1.0)
    sound = run_tracking(ref, make_controller("pid"), DiffDrivePlant()).metrics()
    thesis = run_tracking(
        ref, make_controller("pid", params={"mapping": "thesis"}), DiffDrivePlant()
    ).metrics()
    assert sound.final_error_m < 0.05
    assert thesis.final_error_m > 0.5


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi), st.floats(0.1, 5))
def test_sound_mapping_moves_along_the_commanded_line(
    ux: float, uy: float, theta: float, gain: float
) -> None:
    v, w = velocity_to_body(ux, uy, theta, gain, "sound")
    # v is the projection on the heading; ω turns the heading toward the commanded line
    assert v == pytest.approx(ux * math.cos(theta) + uy * math.sin(theta), abs=1e-12)
    assert abs(w) <= gain * math.pi / 2 + 1e-12
    vt, _ = velocity_to_body(ux, uy, theta, gain, "thesis")
    assert vt == pytest.approx(math.hypot(ux, uy), abs=1e-12)


def test_mapping_turns_toward_the_commanded_direction() -> None:
    v, w = velocity_to_body(0.1, 0.1, 0.0, 1.0, "sound")
    assert v == pytest.approx(0.1) and w == pytest.approx(math.pi / 4)
    v, w = velocity_to_body(-0.1, 0.0, 0.0, 1.0, "sound")
    assert v == pytest.approx(-0.1) and w == 0.0  # behind: back up, no spin


def test_predictor_matches_the_default_plant() -> None:
    """The controller's drive model predicts the nominal plant to a millimetre over 2 s."""
    plant = DiffDrivePlant()
    pred = DrivePredictor(P3DX, 0.1, lag_s=0.25, latency_cycles=1)
    cmds = [(0.2, 0.0)] * 5 + [(0.3, math.radians(20))] * 10 + [(0.1, math.radians(-10))] * 5
    start = Pose()
    predicted, _ = pred.predict(start, [(v, w) for v, w in cmds])
    for v, w in cmds:
        plant.step(DriveCommand(v, w))
    assert plant.odom_pose.distance_to(predicted) < 1e-3
    assert abs(plant.odom_pose.theta - predicted.theta) < 1e-3


def test_bad_parameters_say_what_is_wrong() -> None:
    with pytest.raises(InvalidParameter, match="known: .*kp"):
        make_controller("pid", params={"kq": 1})
    with pytest.raises(InvalidParameter, match="finite float"):
        make_controller("pid", params={"kp": "fast"})
    with pytest.raises(InvalidParameter, match="sound, thesis"):
        make_controller("pid", params={"mapping": "best"})
    with pytest.raises(InvalidParameter, match="≥ 0"):
        make_controller("kanayama", params={"kx_ps": -1})
    with pytest.raises(InvalidParameter, match="choose one of"):
        make_controller("mpc")


def test_parameters_accept_cli_strings() -> None:
    ctl = make_controller("pid", params={"kp": "1.5", "anti_windup": "false"})
    assert ctl.p.kp == 1.5 and ctl.p.anti_windup is False  # type: ignore[attr-defined]


def test_every_controller_publishes_described_parameters() -> None:
    for spec in CONTROLLERS.values():
        assert spec.summary and spec.param_specs
        assert all(p.help for p in spec.param_specs)


def test_a_predictor_started_from_a_moving_robot_traces_its_braking_path() -> None:
    """Started from the measured speeds of a robot turning steadily (set-point and wheels
    settled), the predictor's cycle-by-cycle poses follow the plant through a command that
    reverses the turn and then a stop, to a centimetre."""
    plant = DiffDrivePlant()
    obs = None
    for _ in range(40):
        obs = plant.step(DriveCommand(0.5, 1.0))
    assert obs is not None
    start = plant.odom_pose
    pred = DrivePredictor(P3DX, 0.1, lag_s=0.25, latency_cycles=1)
    pred.start_moving(obs.v_mps, obs.omega_radps, sent=(0.5, 1.0))
    cmds = [(0.5, -1.5)] + [(0.0, -1.5)] * 30
    traced = pred.trace(start, cmds)
    assert len(traced) == len(cmds)
    worst_m = 0.0
    for (v, w), p in zip(cmds, traced, strict=True):
        plant.step(DriveCommand(v, w))
        worst_m = max(worst_m, plant.odom_pose.distance_to(p))
    assert worst_m < 0.01
    assert traced[-1].distance_to(pred.predict(start, cmds)[0]) == 0.0
