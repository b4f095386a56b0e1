"""Pole-placement design of PID and PI-PD (2-DOF PID) gains from a process model.

Process models (MATLAB ``ident`` "process models", :mod:`core.control.ident` fits them):

* ``lag``: ``K / (τ s + 1)``;
* ``integrator_lag``: ``K / (s (τ s + 1))`` (velocity command → position, a delay is lumped
  into τ for the design);
* ``second_order``: ``K / ((τ s + 1)(τ₂ s + 1))``.

The PID is ``C(s) = Kp (1 + 1/(Ti s) + Td s)``; the 2-DOF PID (thesis eq. 41) adds set-point
weights β (proportional) and γ (derivative); a PI-PD (PI on the error, PD on the output,
thesis Fig. 15) realizes it with γ = 0 through eq. 44-47.

What the thesis did (ch. 4.2-4.3), reconstructed from its equations:

* Its design model is the first-order lag ``G = 48.82 / (τ s + 1)``: the closed-loop
  polynomials (eq. 58, 69, 76) hold ``τ/K`` and ``1/K`` (5.24e-3 ⇒ τ = 0.256 s for the PID,
  4.71e-3 ⇒ τ = 0.23 s for the PI and PD, 0.02 ≈ 1/48.82) - not the integrator the
  velocity → position plant has.
* It matched the *unnormalized* closed-loop polynomial coefficient by coefficient to
  ``s² + 1.6 s + 0.64`` (ζ = 1, settling 5 s, ω_n = 0.8): Kp = 0.64, Ti = 1.6 / (0.02 + Kp)
  = 2.42. Eq. 64 as printed then gives Td = (1 − 5.24e-3 Ti) / (Kp Ti) = 0.637 s; the printed
  0.65 s follows when the lag term enters with the other sign, (1 + 5.24e-3 Ti) / (Kp Ti) =
  0.654 s, which :func:`thesis_pid` reproduces. For a lag plant the match is not a pole
  placement at all: the leading coefficient is not 1, and no positive gain can make the
  closed-loop poles as slow as the target (their sum is at least 1/τ = 4.3 s⁻¹).
* PI (eq. 67-71): the same matching, ignoring the s² coefficient: kp' = 0.64, ki' = 2.42.
  PD (eq. 72-79): kp = 0.02 · 48.82 = 0.98 from the static error constant; kd = 0.98 read
  off a root locus (Fig. 45); eq. 79 gives it for a pole at −1 s⁻¹ with kp = 0.96 (as the
  text says), not at the −0.8 it names.
* Eq. 44-48 turn (0.64, 2.42, 0.98) into Kp = 3.00, Ti = 1.24, Td = 0.21, β = 0.21, γ = 0;
  the thesis prints 2.99, 1.25, 0.20, 0.21. No inputs that print as 0.64, 2.42 and 0.98
  give Td < 0.205 (Td = kp' kd' / Kp ≥ 0.206), nor Kp = 2.99 together with Ti = 1.25, so the
  printed 2-DOF gains are not exactly those of its own formulas; :func:`thesis_two_dof`
  returns what the formulas give.

The sound designs (:func:`design_pid`, :func:`design_two_dof`) place the closed-loop poles
of the model for real: for an integrator plus lag the PID gives a third-order loop, placed
at ``(s² + 2ζω_n s + ω_n²)(s + p)`` with ``p`` the model's fastest lag pole unless given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

ModelKind = Literal["lag", "integrator_lag", "second_order"]
MODEL_KINDS: tuple[ModelKind, ...] = ("lag", "integrator_lag", "second_order")


@dataclass(frozen=True)
class ProcessModel:
    """A process model (time constants in s, delay in s).

    Args:
        kind: ``lag``, ``integrator_lag`` or ``second_order``.
        gain: K.
        tau_s: τ (the first lag).
        tau2_s: τ₂ (second order only).
        delay_s: dead time (lumped into τ by the designs).
    """

    kind: ModelKind
    gain: float
    tau_s: float
    tau2_s: float = 0.0
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in MODEL_KINDS:
            raise ValueError(f"model kind must be one of {', '.join(MODEL_KINDS)}")
        if not (self.gain > 0 and math.isfinite(self.gain)):
            raise ValueError(f"model gain must be a positive number; got {self.gain}")
        if min(self.tau_s, self.tau2_s, self.delay_s) < 0:
            raise ValueError("model time constants and delay must be ≥ 0")


#: The thesis' design models (eq. 58 for the PID; eq. 69, 73, 76 for the PI and PD).
THESIS_PID_MODEL = ProcessModel("lag", 48.82, 5.24e-3 * 48.82)
THESIS_MODEL = ProcessModel("lag", 48.82, 0.23)


@dataclass(frozen=True)
class PidGains:
    """``Kp (1 + 1/(Ti s) + Td s)``: Kp, Ti (s), Td (s)."""

    kp: float
    ti_s: float
    td_s: float


@dataclass(frozen=True)
class TwoDofGains:
    """A 2-DOF PID and the PI-PD it comes from.

    Args:
        kp, ti_s, td_s: the PID part (eq. 41).
        beta, gamma: set-point weights.
        pi_kp, pi_ki: the PI (kp', ki').
        pd_kp, pd_kd: the PD (kp, kd; eq. 44-47 use kd as kd'; 1 + kd' s has kp = 1).
    """

    kp: float
    ti_s: float
    td_s: float
    beta: float
    gamma: float
    pi_kp: float
    pi_ki: float
    pd_kp: float
    pd_kd: float


def natural_frequency(zeta: float, settling_s: float) -> float:
    """ω_n (rad/s) for a 2 % settling time ``4 / (ζ ω_n)`` (thesis eq. 62)."""
    if zeta <= 0 or settling_s <= 0:
        raise ValueError("zeta and settling_s must be positive")
    return 4.0 / (zeta * settling_s)


def pi_pd_to_two_dof(pi_kp: float, pi_ki: float, pd_kd: float) -> tuple[float, ...]:
    """Thesis eq. 44-48: PI (kp', ki') and PD (1 + kd' s) → (Kp, Ti, Td, β, γ)."""
    kp = pi_kp + pd_kd * pi_ki
    return kp, kp / pi_ki, pi_kp * pd_kd / kp, pi_kp / kp, 0.0


def thesis_pid(
    model: ProcessModel = THESIS_PID_MODEL, zeta: float = 1.0, settling_s: float = 5.0
) -> PidGains:
    """The thesis' PID arithmetic (eq. 56-66), its sign slip included (module docstring)."""
    wn = natural_frequency(zeta, settling_s)
    inv_k = round(1.0 / model.gain, 2)  # the thesis writes 1/48.82 as 0.02
    kp = wn * wn
    ti = 2 * zeta * wn / (inv_k + kp)
    td = (1.0 + model.tau_s / model.gain * ti) / (kp * ti)
    return PidGains(kp, ti, td)


def thesis_two_dof(
    model: ProcessModel = THESIS_MODEL,
    zeta: float = 1.0,
    settling_s: float = 5.0,
    pd_kp_root_locus: float = 0.96,
    pd_pole: float = 1.0,
) -> TwoDofGains:
    """The thesis' PI, PD and eq. 44-48 arithmetic (eq. 67-84; see the module docstring).

    Args:
        model: the design model (K = 48.82, τ = 0.23 s).
        zeta, settling_s: the closed-loop specification.
        pd_kp_root_locus: the PD's kp used for its root locus (the text says 0.96).
        pd_pole: the PD's closed-loop pole (1/s) that gives the thesis' kd.
    """
    wn = natural_frequency(zeta, settling_s)
    inv_k = round(1.0 / model.gain, 2)
    pi_kp = wn * wn
    pi_ki = 2 * zeta * wn / (inv_k + pi_kp)
    pd_kp = model.gain * inv_k  # eq. 77: K = kp / 0.02 with K the model's static gain
    # eq. 79: pole −(0.02 + kp) / (kd + τ/K)
    pd_kd = (inv_k + pd_kp_root_locus) / pd_pole - model.tau_s / model.gain
    kp, ti, td, beta, gamma = pi_pd_to_two_dof(pi_kp, pi_ki, pd_kd)
    return TwoDofGains(kp, ti, td, beta, gamma, pi_kp, pi_ki, pd_kp, pd_kd)


def design_pid(
    model: ProcessModel, zeta: float = 1.0, settling_s: float = 5.0, pole: float | None = None
) -> PidGains:
    """PID gains placing the closed-loop poles of ``model`` (sound pole placement).

    Args:
        model: the process model; its delay is added to τ.
        zeta, settling_s: the dominant pair ``s² + 2ζω_n s + ω_n²``.
        pole: the third closed-loop pole (1/s) for the third-order loops, default the
            model's fastest lag pole (1/τ, or 1/min(τ, τ₂) for a second-order model).
            A lag model gives a second-order loop: PI only (Td = 0).
    """
    wn = natural_frequency(zeta, settling_s)
    k, tau = model.gain, model.tau_s + model.delay_s
    if model.kind == "lag":
        kk = 2 * zeta * wn * tau - 1.0
        if kk <= 0:
            raise ValueError(
                f"a lag of τ = {tau:.3g} s cannot close as slowly as asked (2ζω_n τ = "
                f"{2 * zeta * wn * tau:.3g} must exceed 1): shorten settling_s"
            )
        return PidGains(kk / k, kk / (tau * wn * wn), 0.0)
    if tau <= 0:
        raise ValueError("the model needs a lag τ > 0 for a PID pole placement")
    fastest = min(tau, model.tau2_s) if model.kind == "second_order" else tau
    p = 1.0 / fastest if pole is None else pole
    c2, c1, c0 = 2 * zeta * wn + p, wn * wn + 2 * zeta * wn * p, wn * wn * p
    if model.kind == "integrator_lag":
        # s³ + (1 + K Kp Td)/τ s² + K Kp/τ s + K Kp/(τ Ti)
        lead, kk, td_num = tau, tau * c1, tau * c2 - 1.0
    else:
        # s³ + (τ + τ₂ + K Kp Td)/(τ τ₂) s² + (1 + K Kp)/(τ τ₂) s + K Kp/(τ τ₂ Ti)
        lead = tau * model.tau2_s
        if lead <= 0:
            raise ValueError("a second-order model needs τ₂ > 0")
        kk, td_num = c1 * lead - 1.0, c2 * lead - tau - model.tau2_s
    if kk <= 0 or td_num < 0:
        raise ValueError(
            "the specification is too slow for this model (it would need a negative gain); "
            "shorten settling_s or move the third pole"
        )
    return PidGains(kk / k, kk / (c0 * lead), td_num / kk)


def design_two_dof(
    model: ProcessModel, zeta: float = 1.0, settling_s: float = 5.0, pole: float | None = None
) -> TwoDofGains:
    """A 2-DOF PID realized as a PI-PD, with the feedback of :func:`design_pid`.

    The PI-PD realization ties β to the PID (eq. 44-47 imply ``β² − β + Td/Ti = 0``); the
    smaller root puts the set-point zero on the fast pole, so the reference sees the
    dominant pair alone. γ = 0 (no derivative kick), as in the thesis.
    """
    g = design_pid(model, zeta, settling_s, pole)
    disc = 1.0 - 4.0 * g.td_s / g.ti_s
    if disc < 0:
        raise ValueError(f"no PI-PD realizes Td/Ti = {g.td_s / g.ti_s:.3g} > 0.25; use design_pid")
    beta = 0.5 * (1.0 - math.sqrt(disc))
    kd = g.td_s / beta if beta > 0 else 0.0
    # the PD of a PI-PD is 1 + kd' s (Fig. 15): its proportional gain is 1
    return TwoDofGains(g.kp, g.ti_s, g.td_s, beta, 0.0, beta * g.kp, g.kp / g.ti_s, 1.0, kd)
