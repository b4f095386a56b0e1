"""Shortest Dubins paths: forward-only curves of bounded curvature (Dubins 1957).

The shortest path between two poses with turning radius r is one of six words of at most three
segments, L(eft) / R(ight) arcs of radius r and S(traight) lines: LSL, RSR, LSR, RSL, RLR, LRL.
The closed forms below are the standard ones in the normalised frame where the start sits at
the origin and the goal at distance d = D / r along +x (Shkel & Lumelsky 2001; LaValle,
*Planning Algorithms* §15.3.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.geometry import Pose
from core.planning.curves import ChordCheck, Segment, end_pose, sample_segments

Word = Literal["LSL", "RSR", "LSR", "RSL", "RLR", "LRL"]
WORDS: tuple[Word, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_TWO_PI = 2.0 * math.pi
_TOL = 1e-10  # rounding slack at the borders where a word just exists (tangent circles)


@njit(cache=True)
def _mod2pi(a: float) -> float:
    """Wrap to [0, 2π), snapping rounding noise just below 2π to 0 (no spurious full loops)."""
    v = a % _TWO_PI
    return 0.0 if v > _TWO_PI - 1e-10 else v


@dataclass(frozen=True)
class DubinsPath:
    """One Dubins word from ``start``.

    Args:
        start: start pose.
        radius_m: turning radius r.
        word: the three letters.
        params: the three segment lengths divided by r (turn angles in rad for L/R).
    """

    start: Pose
    radius_m: float
    word: Word
    params: tuple[float, float, float]

    @property
    def length_m(self) -> float:
        """Length of the path."""
        return sum(self.params) * self.radius_m

    @property
    def segments(self) -> list[Segment]:
        """``(curvature, length)`` per letter."""
        k = {"L": 1.0 / self.radius_m, "R": -1.0 / self.radius_m, "S": 0.0}
        return [(k[c], p * self.radius_m) for c, p in zip(self.word, self.params, strict=True)]

    @property
    def end(self) -> Pose:
        """Pose at the end (equals the goal up to rounding)."""
        return end_pose(self.start, self.segments)

    def sample(self, step_m: float, chords_free: ChordCheck | None = None) -> NDArray[np.float64]:
        """(N, 3) poses at most ``step_m`` apart, both ends included; with ``chords_free`` (e.g.
        ``GridChecker.chords_free``) no chord touches what the curve does not
        (:func:`core.planning.curves.sample_segments`)."""
        return sample_segments(self.start, self.segments, step_m, chords_free)

    def truncated(self, length_m: float) -> DubinsPath:
        """The first ``length_m`` metres of the path (all of it if longer)."""
        left = max(0.0, length_m) / self.radius_m
        cut = []
        for p in self.params:
            take = min(p, left)
            cut.append(take)
            left -= take
        return DubinsPath(self.start, self.radius_m, self.word, (cut[0], cut[1], cut[2]))


#: curvature sign of each letter of each word of :data:`WORDS` (L = +1, S = 0, R = -1), the
#: form the numba kernels read (Hybrid A*'s heuristic and analytic expansion)
WORD_SIGNS = np.array([[{"L": 1, "S": 0, "R": -1}[c] for c in w] for w in WORDS], dtype=np.int64)


@njit(cache=True)
def word_params(word: int, d: float, a: float, b: float) -> tuple[bool, float, float, float]:
    """Normalised (exists, t, p, q) of word ``WORDS[word]`` (compiled: Hybrid A* calls it per
    node)."""
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    if word == 0:  # LSL
        p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
        if p2 < -_TOL:
            return False, 0.0, 0.0, 0.0
        p2 = max(p2, 0.0)
        tmp = math.atan2(cb - ca, d + sa - sb)
        return True, _mod2pi(-a + tmp), math.sqrt(p2), _mod2pi(b - tmp)
    if word == 1:  # RSR
        p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
        if p2 < -_TOL:
            return False, 0.0, 0.0, 0.0
        p2 = max(p2, 0.0)
        tmp = math.atan2(ca - cb, d - sa + sb)
        return True, _mod2pi(a - tmp), math.sqrt(p2), _mod2pi(tmp - b)
    if word == 2:  # LSR
        p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
        if p2 < -_TOL:
            return False, 0.0, 0.0, 0.0
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        return True, _mod2pi(tmp - a), p, _mod2pi(tmp - b)
    if word == 3:  # RSL
        p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
        if p2 < -_TOL:
            return False, 0.0, 0.0, 0.0
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        return True, _mod2pi(a - tmp), p, _mod2pi(b - tmp)
    if word == 4:  # RLR
        c = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
        if abs(c) > 1 + _TOL:
            return False, 0.0, 0.0, 0.0
        c = min(max(c, -1.0), 1.0)
        p = _mod2pi(_TWO_PI - math.acos(c))
        t = _mod2pi(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        return True, t, p, _mod2pi(a - b - t + p)
    c = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8  # LRL
    if abs(c) > 1 + _TOL:
        return False, 0.0, 0.0, 0.0
    c = min(max(c, -1.0), 1.0)
    p = _mod2pi(_TWO_PI - math.acos(c))
    t = _mod2pi(-a + math.atan2(cb - ca, d + sa - sb) + p / 2)
    return True, t, p, _mod2pi(b - a - t + p)


def all_paths(start: Pose, goal: Pose, radius_m: float) -> list[DubinsPath]:
    """Every Dubins word that exists between the two poses, shortest first."""
    if not (radius_m > 0 and math.isfinite(radius_m)):
        raise ValueError(f"turning radius must be a positive number of metres; got {radius_m}")
    dx, dy = goal.x - start.x, goal.y - start.y
    d = math.hypot(dx, dy) / radius_m
    phi = math.atan2(dy, dx)
    a, b = _mod2pi(start.theta - phi), _mod2pi(goal.theta - phi)
    out = []
    for i, w in enumerate(WORDS):
        ok, t, p, q = word_params(i, d, a, b)
        if ok:
            out.append(DubinsPath(start, radius_m, w, (t, p, q)))
    out.sort(key=lambda p: p.length_m)
    return out


def shortest_path(start: Pose, goal: Pose, radius_m: float) -> DubinsPath:
    """The shortest Dubins path (LSL always exists, so there is one)."""
    return all_paths(start, goal, radius_m)[0]


def shortest_path_to_point(
    start: Pose, x_m: float, y_m: float, radius_m: float, headings: int = 16
) -> DubinsPath:
    """A short Dubins path to a point with any final heading: the best of ``headings`` evenly
    spaced headings and the direct bearing (a free-heading goal)."""
    bearing = math.atan2(y_m - start.y, x_m - start.x)
    cands = [bearing] + [bearing + _TWO_PI * k / headings for k in range(1, headings)]
    return min(
        (shortest_path(start, Pose(x_m, y_m, th), radius_m) for th in cands),
        key=lambda p: p.length_m,
    )
