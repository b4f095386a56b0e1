import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.control.design import (
    ProcessModel,
    design_pid,
    design_two_dof,
    natural_frequency,
    pi_pd_to_two_dof,
    thesis_pid,
    thesis_two_dof,
)


def test_thesis_pid_gains_to_the_printed_digits() -> None:
    g = thesis_pid()
    assert (round(g.kp, 2), round(g.ti_s, 2), round(g.td_s, 2)) == (0.64, 2.42, 0.65)


def test_thesis_pi_and_pd_to_the_printed_digits() -> None:
    g = thesis_two_dof()
    assert (round(g.pi_kp, 2), round(g.pi_ki, 2)) == (0.64, 2.42)
    assert (round(g.pd_kp, 2), round(g.pd_kd, 2)) == (0.98, 0.98)
    assert round(g.beta, 2) == 0.21 and g.gamma == 0.0


def test_thesis_two_dof_gains_are_what_eq_44_48_give() -> None:
    """Eq. 44-48 give 3.00 / 1.24 / 0.21; the thesis printed 2.99 / 1.25 / 0.20."""
    g = thesis_two_dof()
    assert g.kp == pytest.approx(2.99, abs=0.02)
    assert g.ti_s == pytest.approx(1.25, abs=0.015)
    assert g.td_s == pytest.approx(0.20, abs=0.01)


def test_no_rounding_of_the_printed_pi_pd_gives_the_printed_ti_and_td() -> None:
    """Nothing that prints 0.64, 2.42, 0.98 gives Td 0.20, nor Kp 2.99 with Ti 1.25."""
    for kp, ki, kd in itertools.product(
        np.linspace(0.635, 0.645, 5), np.linspace(2.415, 2.425, 5), np.linspace(0.975, 0.985, 5)
    ):
        kp2, ti, td, _, _ = pi_pd_to_two_dof(kp, ki, kd)
        assert td > 0.205
        assert not (kp2 < 2.995 and ti >= 1.245)


def _closed_loop_char(model: ProcessModel, kp: float, ti: float, td: float) -> np.ndarray:
    """den(G) · Ti s + num(G) · Kp (Ti Td s² + Ti s + 1), monic."""
    k, t1, t2 = model.gain, model.tau_s + model.delay_s, model.tau2_s
    den = {
        "lag": [t1, 1.0],
        "integrator_lag": [t1, 1.0, 0.0],
        "second_order": [t1 * t2, t1 + t2, 1.0],
    }[model.kind]
    char = np.polyadd(np.polymul(den, [ti, 0.0]), k * kp * np.array([ti * td, ti, 1.0]))
    return np.asarray(char / char[0], dtype=np.float64)


def _closed_loop_poles(model: ProcessModel, kp: float, ti: float, td: float) -> np.ndarray:
    """The closed loop's poles (roots of :func:`_closed_loop_char`)."""
    return np.sort_complex(np.roots(_closed_loop_char(model, kp, ti, td)))


@given(
    kind=st.sampled_from(["integrator_lag", "second_order"]),
    gain=st.floats(0.1, 50),
    tau=st.floats(0.05, 0.5),
    tau2=st.floats(1.0, 100),
    zeta=st.floats(0.6, 1.5),
    settling=st.floats(2.0, 8.0),
)
def test_design_places_the_poles(
    kind: str, gain: float, tau: float, tau2: float, zeta: float, settling: float
) -> None:
    model = ProcessModel(kind, gain, tau, tau2 if kind == "second_order" else 0.0)  # type: ignore[arg-type]
    g = design_pid(model, zeta, settling)
    wn = natural_frequency(zeta, settling)
    p = 1.0 / tau
    want = np.polymul([1, 2 * zeta * wn, wn * wn], [1, p])
    got = _closed_loop_char(model, g.kp, g.ti_s, g.td_s)
    # the same characteristic polynomial, so the same poles: compared as coefficients, since
    # the roots of a repeated pole (ζ = 1 with p = ω_n: a triple pole) are only computed to
    # about the cube root of the float precision (1e-5), whatever the design
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * float(np.max(np.abs(want)))), (got, want)


def test_design_of_a_lag_is_a_pi_placing_both_poles() -> None:
    model = ProcessModel("lag", 2.0, 0.5)
    g = design_pid(model, 1.0, 1.0)  # ω_n = 4: fast enough for a 0.5 s lag
    assert g.td_s == 0.0
    got = _closed_loop_poles(model, g.kp, g.ti_s, 0.0)
    assert np.allclose(got, [-4.0, -4.0], atol=1e-4)


def test_a_specification_the_model_cannot_meet_is_refused() -> None:
    with pytest.raises(ValueError, match="settling_s"):
        design_pid(ProcessModel("lag", 48.82, 0.23))  # the thesis' own spec on its own model


def test_two_dof_is_a_pi_pd_of_the_same_feedback() -> None:
    model = ProcessModel("integrator_lag", 1.0, 0.269, delay_s=0.228)
    g, pid = design_two_dof(model), design_pid(model)
    assert (g.kp, g.ti_s, g.td_s) == (pid.kp, pid.ti_s, pid.td_s)
    back = pi_pd_to_two_dof(g.pi_kp, g.pi_ki, g.pd_kd)
    assert back[:4] == pytest.approx((g.kp, g.ti_s, g.td_s, g.beta))
    # the gains pid2dof uses
    assert (round(g.kp, 2), round(g.ti_s, 2), round(g.td_s, 2), round(g.beta, 2)) == (
        1.92,
        3.00,
        0.41,
        0.17,
    )
