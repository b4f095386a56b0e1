"""Paths made of constant-curvature segments: end poses, exact sampling, collision pieces.

A segment is ``(curvature_1pm, signed_length_m)``: the heading changes by
``curvature · signed_length``; a negative length drives backwards (Reeds–Shepp, Hybrid A*).
Dubins, Reeds–Shepp and Hybrid A* paths are lists of such segments from a start pose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose, wrap_angle, wrap_angles

Segment = tuple[float, float]


def _advance(
    x: float, y: float, th: float, kappa: float, s: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Poses after signed arc lengths ``s`` along one segment (exact arcs)."""
    if abs(kappa * (np.max(np.abs(s)) if s.size else 0.0)) < 1e-9:
        c, sn = math.cos(th), math.sin(th)
        return x + s * c, y + s * sn, np.full_like(s, th)
    th_s = th + kappa * s
    return (
        x + (np.sin(th_s) - math.sin(th)) / kappa,
        y - (np.cos(th_s) - math.cos(th)) / kappa,
        th_s,
    )


def end_pose(start: Pose, segments: Sequence[Segment]) -> Pose:
    """The pose at the end of the segments."""
    x, y, th = start.x, start.y, start.theta
    for kappa, length in segments:
        xs, ys, ts = _advance(x, y, th, kappa, np.array([length]))
        x, y, th = float(xs[0]), float(ys[0]), float(ts[0])
    return Pose(x, y, wrap_angle(th))


def curve_length_m(segments: Sequence[Segment]) -> float:
    """Total driven length (forward and reverse)."""
    return float(sum(abs(length) for _, length in segments))


def sample_segments(start: Pose, segments: Sequence[Segment], step_m: float) -> NDArray[np.float64]:
    """(N, 3) poses (robot heading) at most ``step_m`` apart, including both ends exactly."""
    rows = [np.array([[start.x, start.y, start.theta]])]
    x, y, th = start.x, start.y, start.theta
    for kappa, length in segments:
        if length == 0.0:
            continue
        n = max(1, math.ceil(abs(length) / step_m))
        s = np.linspace(0.0, length, n + 1)[1:]
        xs, ys, ts = _advance(x, y, th, kappa, s)
        rows.append(np.column_stack((xs, ys, ts)))
        x, y, th = float(xs[-1]), float(ys[-1]), float(ts[-1])
    out = np.concatenate(rows)
    out[:, 2] = wrap_angles(out[:, 2])
    return out


def collision_pieces(start: Pose, segments: Sequence[Segment]) -> NDArray[np.float64]:
    """Rows ``[x0, y0, travel_heading, travel_curvature, length]`` for
    :meth:`core.planning.collision.GridChecker.pieces_free` (reverse flips both)."""
    out = np.empty((len(segments), 5))
    x, y, th = start.x, start.y, start.theta
    for i, (kappa, length) in enumerate(segments):
        rev = length < 0
        out[i] = (x, y, th + math.pi if rev else th, -kappa if rev else kappa, abs(length))
        xs, ys, ts = _advance(x, y, th, kappa, np.array([length]))
        x, y, th = float(xs[0]), float(ys[0]), float(ts[0])
    return out
