"""Paths made of constant-curvature segments: end poses, exact sampling, collision pieces.

A segment is ``(curvature_1pm, signed_length_m)``: the heading changes by
``curvature · signed_length``; a negative length drives backwards (Reeds–Shepp, Hybrid A*).
Dubins, Reeds–Shepp and Hybrid A* paths are lists of such segments from a start pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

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


#: halvings of a chord that touches a blocked cell its arc does not (each cuts the chord's
#: sagitta ℓ²/8r by 4; 30 take 0.04 m chords on r = 0.5 m below 1e-21 m)
_MAX_HALVINGS = 30


def sample_segments(
    start: Pose,
    segments: Sequence[Segment],
    step_m: float,
    chords_free: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None = None,
) -> NDArray[np.float64]:
    """(N, 3) poses (robot heading) at most ``step_m`` apart, including both ends exactly.

    Args:
        start: the pose the segments leave from.
        segments: (curvature 1/m, signed length m) pieces.
        step_m: the largest distance along the curve between two samples.
        chords_free: per chord of an (N, 2+) polyline, whether it is free (e.g.
            :meth:`core.planning.collision.GridChecker.chords_free`). A chord cuts inside its
            arc by up to ℓ²/8r, so an arc that passes a blocked corner closer than that has a
            chord that touches it; each such chord is halved until it is free (the arc's own
            clearance is positive when it is free, so this ends), and a follower that takes
            the poses as a polyline stays as free as the arcs. A chord still touching after
            ``_MAX_HALVINGS`` stays: the caller checks the result.
    """
    moving = [(kappa, length) for kappa, length in segments if length != 0.0]
    starts = [(start.x, start.y, start.theta)]
    for kappa, length in moving:
        xs, ys, ts = _advance(*starts[-1], kappa, np.array([length]))
        starts.append((float(xs[0]), float(ys[0]), float(ts[0])))
    params = [
        np.linspace(0.0, length, max(1, math.ceil(abs(length) / step_m)) + 1)[1:]
        for _, length in moving
    ]
    for _ in range(_MAX_HALVINGS + 1):
        rows = [np.array([[start.x, start.y, start.theta]])]
        for (kappa, _), s0, s in zip(moving, starts[:-1], params, strict=True):
            rows.append(np.column_stack(_advance(*s0, kappa, s)))
        out = np.concatenate(rows)
        if chords_free is None:
            break
        bad = np.flatnonzero(~chords_free(out))
        if bad.size == 0:
            break
        params = _halved(params, bad)
    out[:, 2] = wrap_angles(out[:, 2])
    return out


def _halved(
    params: list[NDArray[np.float64]], chords: NDArray[np.intp]
) -> list[NDArray[np.float64]]:
    """The arc-length samples per segment with a midpoint added inside each chord listed
    (chord j ends at sample j + 1 of the concatenated samples after the start pose)."""
    ends = np.cumsum([len(s) for s in params])
    out = []
    for k, s in enumerate(params):
        first = ends[k] - len(s)  # index of this segment's first sample among all
        local = chords[(chords >= first) & (chords < ends[k])] - first
        if local.size == 0:
            out.append(s)
            continue
        prev = np.concatenate(([0.0], s))  # the sample each chord leaves from
        merged = np.concatenate((s, 0.5 * (prev[local] + s[local])))
        out.append(merged[np.argsort(np.abs(merged))])  # along the drive (s < 0 reversing)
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
