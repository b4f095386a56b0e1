"""Tracking-quality numbers, as the thesis measured them (digest §8).

The tracking error is the Euclidean distance between the reference position and the
*odometric* position at each cycle (what the thesis logged). "Steady" means t ≥ 5 s, after
the start-up transient of a reference that starts at full speed, and up to the end of the
reference: the thesis' runs ended with the reference, so its table holds no stopping
transient, while ours run on for a settling tail whose error only enters ``max``, ``rms``
and ``final``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Start of the "steady" part of a run.
STEADY_FROM_S = 5.0


def tracking_errors_m(ref_xy: ArrayLike, pos_xy: ArrayLike) -> NDArray[np.float64]:
    """Distance between each reference point and the matching position, (n, 2) → (n,)."""
    d = np.asarray(ref_xy, dtype=np.float64) - np.asarray(pos_xy, dtype=np.float64)
    return np.asarray(np.hypot(d[:, 0], d[:, 1]), dtype=np.float64)


def path_length_m(xy: ArrayLike) -> float:
    """Length of a polyline of (n, 2) points."""
    p = np.asarray(xy, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


@dataclass(frozen=True)
class TrackingMetrics:
    """Summary of one tracking run (metres, m/s).

    Args:
        max_error_m: largest tracking error over the run.
        steady_max_error_m: largest error for :data:`STEADY_FROM_S` ≤ t ≤ the reference's end.
        rms_error_m: root-mean-square error over the run.
        final_error_m: error at the last sample (after the settling tail).
        path_length_m: length travelled (odometric).
        max_wheel_speed_mps: largest measured wheel speed magnitude.
    """

    max_error_m: float
    steady_max_error_m: float
    rms_error_m: float
    final_error_m: float
    path_length_m: float
    max_wheel_speed_mps: float


def tracking_metrics(
    t_s: ArrayLike,
    ref_xy: ArrayLike,
    pos_xy: ArrayLike,
    wheels_mps: ArrayLike,
    steady_from_s: float = STEADY_FROM_S,
    steady_until_s: float = float("inf"),
) -> TrackingMetrics:
    """The :class:`TrackingMetrics` of a run sampled at times ``t_s``.

    Args:
        t_s: sample times, (n,).
        ref_xy: reference positions, (n, 2).
        pos_xy: measured (odometric) positions, (n, 2).
        wheels_mps: wheel speeds (left, right), (n, 2).
        steady_from_s: start of the steady window.
        steady_until_s: end of the steady window (the reference's duration).
    """
    t = np.asarray(t_s, dtype=np.float64)
    err = tracking_errors_m(ref_xy, pos_xy)
    if len(err) == 0:
        raise ValueError("tracking_metrics needs at least one sample")
    steady = err[(t >= steady_from_s) & (t <= steady_until_s + 1e-9)]
    return TrackingMetrics(
        max_error_m=float(err.max()),
        steady_max_error_m=float(steady.max()) if len(steady) else float("nan"),
        rms_error_m=float(np.sqrt(np.mean(err**2))),
        final_error_m=float(err[-1]),
        path_length_m=path_length_m(pos_xy),
        max_wheel_speed_mps=float(np.abs(np.asarray(wheels_mps, dtype=np.float64)).max()),
    )
