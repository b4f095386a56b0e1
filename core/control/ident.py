"""Process-model identification from an input/output log (what MATLAB's ``ident`` did).

The thesis fed the commanded world velocity (Ẋ, sampled every 0.1 s) in and read the
odometric position (X) out, and fitted a "process model" (ch. 4.1). Here the same models as
:mod:`core.control.design` uses - ``K/(τs+1)``, ``K/(s(τs+1))``, ``K/((τs+1)(τ₂s+1))``, each
with a dead time - are fitted by least squares (``scipy.optimize.least_squares``) on their
simulated response to the logged input, held constant over each sample (zero-order hold,
MATLAB's default), from rest at the first output sample.

The quality is MATLAB's NRMSE "fit": ``100 (1 − ‖y − ŷ‖ / ‖y − mean(y)‖)`` percent.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.signal import BadCoefficients, cont2discrete, lfilter

from core.control.design import MODEL_KINDS, ModelKind, ProcessModel

#: Simulation steps per log sample (resolves the dead time below one sample).
_SUBSTEPS = 10


@dataclass(frozen=True)
class FitResult:
    """An identified model and how well it reproduces the log.

    Args:
        model: the fitted process model.
        fit_percent: MATLAB's NRMSE fit (100 = perfect).
        rms_error: root-mean-square output error, in the output's unit.
    """

    model: ProcessModel
    fit_percent: float
    rms_error: float


def nrmse_fit_percent(y: ArrayLike, y_hat: ArrayLike) -> float:
    """MATLAB's fit: ``100 (1 − ‖y − ŷ‖ / ‖y − mean(y)‖)``."""
    ya, yh = np.asarray(y, dtype=np.float64), np.asarray(y_hat, dtype=np.float64)
    spread = float(np.linalg.norm(ya - ya.mean()))
    if spread == 0.0:
        raise ValueError("the output is constant: nothing to identify (excite the plant)")
    return 100.0 * (1.0 - float(np.linalg.norm(ya - yh)) / spread)


def _transfer(model: ProcessModel) -> tuple[list[float], list[float]]:
    """Numerator and denominator of the model without its delay."""
    k, t1, t2 = model.gain, model.tau_s, model.tau2_s
    if model.kind == "lag":
        return [k], [t1, 1.0]
    if model.kind == "integrator_lag":
        return [k], [t1, 1.0, 0.0]
    return [k], [t1 * t2, t1 + t2, 1.0]


def simulate(model: ProcessModel, u: ArrayLike, dt_s: float) -> NDArray[np.float64]:
    """Response at each sample to ``u`` held over each sample, from rest, with the delay."""
    ua = np.asarray(u, dtype=np.float64)
    h = dt_s / _SUBSTEPS
    fine = np.repeat(ua, _SUBSTEPS)
    # dead time: shift by whole fine steps and interpolate the fraction linearly
    shift = model.delay_s / h
    m, f = int(math.floor(shift)), shift - math.floor(shift)
    padded = np.concatenate((np.zeros(m + 1), fine))
    delayed = (1.0 - f) * padded[1 : len(fine) + 1] + f * padded[: len(fine)]
    num, den = _transfer(model)
    with warnings.catch_warnings():
        # a slow pole next to a fast one leaves a tiny leading numerator term: harmless
        warnings.simplefilter("ignore", BadCoefficients)
        numd, dend, _ = cont2discrete((num, den), h, method="zoh")
    y = lfilter(np.ravel(numd), dend, delayed)
    # strictly proper: fine output j is the response at j·h, before input j acts
    return np.asarray(y[::_SUBSTEPS], dtype=np.float64)


def fit_model(
    u: ArrayLike, y: ArrayLike, dt_s: float, kind: ModelKind, fit_delay: bool = True
) -> FitResult:
    """Fit a process model of ``kind`` to input ``u`` and output ``y`` sampled every ``dt_s``.

    Args:
        u: input samples (e.g. commanded Ẋ, m/s).
        y: output samples (e.g. odometric X, m); the model starts at rest at ``y[0]``.
        dt_s: sample time.
        kind: ``lag``, ``integrator_lag`` or ``second_order``.
        fit_delay: also fit a dead time (else it is 0).
    """
    ua, ya = np.asarray(u, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if ua.shape != ya.shape or ua.ndim != 1 or len(ua) < 10:
        raise ValueError("u and y must be 1-D arrays of the same length, at least 10 samples")
    if kind not in MODEL_KINDS:
        raise ValueError(f"model kind must be one of {', '.join(MODEL_KINDS)}; got {kind!r}")
    if not (dt_s > 0 and np.all(np.isfinite(ua)) and np.all(np.isfinite(ya))):
        raise ValueError("dt_s must be positive and the log finite")
    y0 = ya[0]
    span = len(ua) * dt_s

    def model_of(x: NDArray[np.float64]) -> ProcessModel:
        k, t1 = math.exp(x[0]), math.exp(x[1])
        t2 = math.exp(x[2]) if kind == "second_order" else 0.0
        delay = x[-1] if fit_delay else 0.0
        return ProcessModel(kind, k, t1, t2, max(0.0, float(delay)))

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return simulate(model_of(x), ua, dt_s) + y0 - ya

    # starts: unit gain, a lag of a few samples; the second order starts with a slow pole
    starts = [[0.0, math.log(3 * dt_s)]]
    if kind == "second_order":
        starts = [[math.log(span), math.log(span), math.log(3 * dt_s)]]
    best = None
    for x0 in starts:
        # log-parameters: time constants from 1 ms; the delay within a quarter of the log
        lo = [-np.inf] + [math.log(1e-3)] * (len(x0) - 1)
        hi = [np.inf] * len(x0)
        if fit_delay:
            x0, lo, hi = x0 + [dt_s], lo + [0.0], hi + [min(2.0, span / 4)]
        sol = least_squares(residual, np.array(x0), bounds=(lo, hi), x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    model = model_of(best.x)
    y_hat = simulate(model, ua, dt_s) + y0
    rms = float(np.sqrt(np.mean((ya - y_hat) ** 2)))
    return FitResult(model, nrmse_fit_percent(ya, y_hat), rms)
