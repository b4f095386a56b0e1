import numpy as np
import pytest

from core.control import make_controller
from core.control.design import ProcessModel
from core.control.ident import fit_model, nrmse_fit_percent, simulate
from core.scenarios.tracking import COLUMNS, run_tracking
from core.sim.plant import DiffDrivePlant
from core.trajectory import make_shape


def _excitation(n: int, dt: float) -> np.ndarray:
    t = np.arange(n) * dt
    return np.where((t % 6) < 3, 0.2, -0.1) + 0.05 * np.sin(1.3 * t)


@pytest.mark.parametrize(
    "truth",
    [
        ProcessModel("integrator_lag", 1.2, 0.3, delay_s=0.15),
        ProcessModel("second_order", 2.0, 1.5, 0.2, delay_s=0.1),
        ProcessModel("lag", 0.8, 0.6, delay_s=0.3),
    ],
)
def test_fit_recovers_known_parameters_from_a_noisy_log(truth: ProcessModel) -> None:
    dt = 0.1
    u = _excitation(400, dt)
    y = simulate(truth, u, dt) + np.random.default_rng(1).normal(0.0, 0.002, len(u))
    res = fit_model(u, y, dt, truth.kind)
    assert res.fit_percent > 95
    m = res.model
    assert m.gain == pytest.approx(truth.gain, rel=0.05)
    assert sorted((m.tau_s, m.tau2_s)) == pytest.approx(
        sorted((truth.tau_s, truth.tau2_s)), abs=0.05
    )
    assert m.delay_s == pytest.approx(truth.delay_s, abs=0.03)


def test_simulated_integrator_is_the_running_sum() -> None:
    u = np.full(20, 0.5)
    y = simulate(ProcessModel("integrator_lag", 1.0, 1e-4), u, 0.1)
    assert y[0] == 0.0 and y[10] == pytest.approx(0.5, abs=1e-3)


def test_nrmse_fit_definition() -> None:
    y = np.array([0.0, 1.0, 2.0, 3.0])
    assert nrmse_fit_percent(y, y) == 100.0
    assert nrmse_fit_percent(y, np.full(4, y.mean())) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="constant"):
        nrmse_fit_percent(np.ones(4), np.ones(4))


def test_the_plant_identifies_as_an_integrator_with_a_lag() -> None:
    """The thesis' open-loop experiment on the simulator: 3 m in 30 s, feed-forward only."""
    ol = make_controller("pid", params={"kp": 0, "ti_s": 0, "td_s": 0})
    run = run_tracking(make_shape("line", 30, to_xy=(3.0, 0.0)), ol, DiffDrivePlant())
    tab = run.table()
    col = {n: i for i, n in enumerate(COLUMNS)}
    res = fit_model(tab[:, col["cmd_vx_mps"]], tab[:, col["odom_x_m"]], 0.1, "integrator_lag")
    assert res.fit_percent > 99
    assert res.model.gain == pytest.approx(1.0, rel=0.01)
    # the 0.25 s wheel lag, with the latency and the ramp mostly in the dead time
    assert 0.2 < res.model.tau_s < 0.35 and 0.1 < res.model.delay_s < 0.35


def test_bad_logs_are_refused() -> None:
    with pytest.raises(ValueError, match="same length"):
        fit_model(np.zeros(20), np.zeros(19), 0.1, "lag")
    with pytest.raises(ValueError, match="kind"):
        fit_model(np.zeros(20), np.zeros(20), 0.1, "p3")  # type: ignore[arg-type]
