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
#: per chord of an (N, 2+) polyline, whether it is free (``GridChecker.chords_free``)
ChordCheck = Callable[[NDArray[np.float64]], NDArray[np.bool_]]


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
    chords_free: ChordCheck | None = None,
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
    x0, y0, th0 = _starts(start, moving)
    kappas = np.array([k for k, _ in moving], dtype=np.float64)
    lengths = np.array([length for _, length in moving], dtype=np.float64)
    counts = np.maximum(1, np.ceil(np.abs(lengths) / step_m)).astype(np.int64)
    seg = np.repeat(np.arange(len(moving)), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    s = (np.arange(len(seg)) - first + 1) / counts[seg] * lengths[seg]  # the last one is exact
    straight = np.abs(kappas * lengths) < 1e-9  # as in _advance
    for _ in range(_MAX_HALVINGS + 1):
        out = np.empty((len(s) + 1, 3))
        out[0] = start.x, start.y, start.theta
        out[1:] = _along(x0[seg], y0[seg], th0[seg], kappas[seg], straight[seg], s)
        if chords_free is None:
            break
        bad = np.flatnonzero(~chords_free(out))  # chord j ends at sample j
        if bad.size == 0:
            break
        prev = np.where((bad > 0) & (seg[bad - 1] == seg[bad]), s[bad - 1], 0.0)
        seg = np.concatenate((seg, seg[bad]))
        s = np.concatenate((s, 0.5 * (prev + s[bad])))
        order = np.lexsort((np.abs(s), seg))  # along the drive (s < 0 when reversing)
        seg, s = seg[order], s[order]
    out[:, 2] = wrap_angles(out[:, 2])
    return out


def _starts(
    start: Pose, segments: Sequence[Segment]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The pose each segment leaves from (the end of the one before), as x, y, θ arrays."""
    x, y, th = [start.x], [start.y], [start.theta]
    for kappa, length in segments[:-1] if segments else ():
        xs, ys, ts = _advance(x[-1], y[-1], th[-1], kappa, np.array([length]))
        x.append(float(xs[0]))
        y.append(float(ys[0]))
        th.append(float(ts[0]))
    return np.array(x), np.array(y), np.array(th)


def _along(
    x0: NDArray[np.float64],
    y0: NDArray[np.float64],
    th0: NDArray[np.float64],
    kappa: NDArray[np.float64],
    straight: NDArray[np.bool_],
    s: NDArray[np.float64],
) -> NDArray[np.float64]:
    """(N, 3) poses after arc length ``s`` from each (x0, y0, th0) at curvature ``kappa``, as a
    line where ``straight`` (element-wise: :func:`_advance` for many segments at once)."""
    th = th0 + kappa * s
    k = np.where(straight, 1.0, kappa)
    return np.column_stack(
        (
            np.where(straight, x0 + s * np.cos(th0), x0 + (np.sin(th) - np.sin(th0)) / k),
            np.where(straight, y0 + s * np.sin(th0), y0 - (np.cos(th) - np.cos(th0)) / k),
            np.where(straight, th0, th),
        )
    )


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
