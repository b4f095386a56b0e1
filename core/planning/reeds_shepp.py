"""Reeds–Shepp paths (forward and reverse, bounded curvature): the CSC and CCC families.

Reeds & Shepp (1990) show the shortest path is one of 48 words in nine families. We implement
the two families Hybrid A*'s analytic expansion needs most, with their time-flip and reflection
symmetries: CSC (formulas 8.1 L+S+L+ and 8.2 L+S+R+) and C|C|C / CC|C / C|CC (formula 8.3
L+R−L and its backwards variant). The six forward-only Dubins words join the candidates, so
:func:`shortest_path` always returns a path; it is the shortest *within these families*, which
may be longer than the global Reeds–Shepp optimum (families with four or five segments are
left out).

Normalised frame: the goal relative to the start, lengths divided by r. A word's parameters
are signed: a negative value drives that segment backwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.geometry import Pose
from core.planning import dubins
from core.planning.curves import ChordCheck, Segment, curve_length_m, end_pose, sample_segments

_PI = math.pi
_ZERO = -1e-10
Params = tuple[float, float, float]


@njit(cache=True)
def _mod_pi(a: float) -> float:
    """Wrap to [-π, π]."""
    v = np.fmod(a, 2 * _PI)  # C fmod (numba has no math.fmod)
    if v < -_PI:
        v += 2 * _PI
    elif v > _PI:
        v -= 2 * _PI
    return v


#: (exists, t, u, v) of one formula; numba reads tuples, not None
Found = tuple[bool, float, float, float]


@njit(cache=True)
def _lp_sp_lp(x: float, y: float, phi: float) -> Found:
    u, t = (
        math.hypot(x - math.sin(phi), y - 1 + math.cos(phi)),
        math.atan2(y - 1 + math.cos(phi), x - math.sin(phi)),
    )
    if t >= _ZERO:
        v = _mod_pi(phi - t)
        if v >= _ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lp_sp_rp(x: float, y: float, phi: float) -> Found:
    xx, yy = x + math.sin(phi), y - 1 - math.cos(phi)
    u1 = xx * xx + yy * yy
    if u1 < 4 - 1e-10:
        return False, 0.0, 0.0, 0.0
    u = math.sqrt(max(u1 - 4, 0.0))
    t = _mod_pi(math.atan2(yy, xx) + math.atan2(2.0, u))
    v = _mod_pi(t - phi)
    if t >= _ZERO and v >= _ZERO:
        return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lp_rm_l(x: float, y: float, phi: float) -> Found:
    xi, eta = x - math.sin(phi), y - 1 + math.cos(phi)
    u1 = math.hypot(xi, eta)
    if u1 > 4 + 1e-10:
        return False, 0.0, 0.0, 0.0
    u = -2 * math.asin(min(u1 / 4, 1.0))
    t = _mod_pi(math.atan2(eta, xi) + 0.5 * u + _PI)
    v = _mod_pi(phi - t + u)
    if t >= _ZERO and u <= -_ZERO:
        return True, t, u, v
    return False, 0.0, 0.0, 0.0


#: letters of the formulas' words as curvature signs (L = +1, S = 0, R = -1): LSL, LSR, LRL
_FORMULA_SIGNS = ((1, 0, 1), (1, 0, -1), (1, -1, 1))
#: the most words :func:`csc_ccc_words` writes: 4 formulas (CCC twice) × 4 symmetries
MAX_WORDS = 16


@njit(cache=True)
def csc_ccc_words(
    x: float,
    y: float,
    phi: float,
    signs: NDArray[np.int64],
    params: NDArray[np.float64],
    at: int,
) -> int:
    """Every CSC and CCC word to the goal at (x, y, phi) in the start's normalised frame: rows
    of curvature signs and signed normalised lengths written into ``signs`` and ``params``
    (:data:`MAX_WORDS` rows from row ``at`` on at most); returns the next free row (compiled:
    Hybrid A* calls it per node)."""
    n = at
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for f in range(4):
        backwards = f == 3
        for tf in (False, True):
            for rf in (False, True):
                bx, by = (xb, yb) if backwards else (x, y)
                xx, yy, pp = (-bx if tf else bx), (-by if rf else by), (-phi if tf != rf else phi)
                if f == 0:
                    ok, t, u, v = _lp_sp_lp(xx, yy, pp)
                elif f == 1:
                    ok, t, u, v = _lp_sp_rp(xx, yy, pp)
                else:
                    ok, t, u, v = _lp_rm_l(xx, yy, pp)
                if not ok:
                    continue
                if tf:
                    t, u, v = -t, -u, -v
                if backwards:
                    t, v = v, t
                word = _FORMULA_SIGNS[min(f, 2)]
                for k in range(3):
                    signs[n, k] = -word[k] if rf else word[k]
                params[n, 0], params[n, 1], params[n, 2] = t, u, v
                n += 1
    return n


@dataclass(frozen=True)
class ReedsSheppPath:
    """One Reeds–Shepp word from ``start``.

    Args:
        start: start pose.
        radius_m: turning radius r.
        word: three letters from L, S, R.
        params: signed segment lengths divided by r (negative = reverse).
    """

    start: Pose
    radius_m: float
    word: str
    params: Params

    @property
    def segments(self) -> list[Segment]:
        """``(curvature, signed length)`` per letter."""
        k = {"L": 1.0 / self.radius_m, "R": -1.0 / self.radius_m, "S": 0.0}
        return [(k[c], p * self.radius_m) for c, p in zip(self.word, self.params, strict=True)]

    @property
    def length_m(self) -> float:
        """Driven length, forward plus reverse."""
        return curve_length_m(self.segments)

    @property
    def end(self) -> Pose:
        """Pose at the end (equals the goal up to rounding)."""
        return end_pose(self.start, self.segments)

    def sample(self, step_m: float, chords_free: ChordCheck | None = None) -> NDArray[np.float64]:
        """(N, 3) poses at most ``step_m`` apart, both ends included; with ``chords_free`` (e.g.
        ``GridChecker.chords_free``) no chord touches what the curve does not
        (:func:`core.planning.curves.sample_segments`)."""
        return sample_segments(self.start, self.segments, step_m, chords_free)


def all_paths(start: Pose, goal: Pose, radius_m: float) -> list[ReedsSheppPath]:
    """Every CSC and CCC word between the poses, shortest first."""
    if not (radius_m > 0 and math.isfinite(radius_m)):
        raise ValueError(f"turning radius must be a positive number of metres; got {radius_m}")
    dx, dy = goal.x - start.x, goal.y - start.y
    c, s = math.cos(start.theta), math.sin(start.theta)
    x, y = (c * dx + s * dy) / radius_m, (-s * dx + c * dy) / radius_m
    phi = _mod_pi(goal.theta - start.theta)
    signs = np.empty((MAX_WORDS, 3), dtype=np.int64)
    params = np.empty((MAX_WORDS, 3))
    n = csc_ccc_words(x, y, phi, signs, params, 0)
    letter = {1: "L", 0: "S", -1: "R"}
    paths = [
        ReedsSheppPath(
            start,
            radius_m,
            "".join(letter[int(c)] for c in signs[i]),
            (float(params[i, 0]), float(params[i, 1]), float(params[i, 2])),
        )
        for i in range(n)
    ]
    # forward-only Dubins words are Reeds–Shepp paths too and always exist
    paths += [
        ReedsSheppPath(start, radius_m, d.word, d.params)
        for d in dubins.all_paths(start, goal, radius_m)
    ]
    paths.sort(key=lambda p: p.length_m)
    return paths


def shortest_path(start: Pose, goal: Pose, radius_m: float) -> ReedsSheppPath:
    """The shortest CSC / CCC Reeds–Shepp path between the poses."""
    return all_paths(start, goal, radius_m)[0]
