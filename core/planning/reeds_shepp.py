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
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose
from core.planning import dubins
from core.planning.curves import Segment, curve_length_m, end_pose, sample_segments

_PI = math.pi
_ZERO = -1e-10
Params = tuple[float, float, float]


def _mod_pi(a: float) -> float:
    """Wrap to [-π, π]."""
    v = math.fmod(a, 2 * _PI)
    if v < -_PI:
        v += 2 * _PI
    elif v > _PI:
        v -= 2 * _PI
    return v


def _lp_sp_lp(x: float, y: float, phi: float) -> Params | None:
    u, t = (
        math.hypot(x - math.sin(phi), y - 1 + math.cos(phi)),
        math.atan2(y - 1 + math.cos(phi), x - math.sin(phi)),
    )
    if t >= _ZERO:
        v = _mod_pi(phi - t)
        if v >= _ZERO:
            return t, u, v
    return None


def _lp_sp_rp(x: float, y: float, phi: float) -> Params | None:
    xx, yy = x + math.sin(phi), y - 1 - math.cos(phi)
    u1 = xx * xx + yy * yy
    if u1 < 4 - 1e-10:
        return None
    u = math.sqrt(max(u1 - 4, 0.0))
    t = _mod_pi(math.atan2(yy, xx) + math.atan2(2.0, u))
    v = _mod_pi(t - phi)
    if t >= _ZERO and v >= _ZERO:
        return t, u, v
    return None


def _lp_rm_l(x: float, y: float, phi: float) -> Params | None:
    xi, eta = x - math.sin(phi), y - 1 + math.cos(phi)
    u1 = math.hypot(xi, eta)
    if u1 > 4 + 1e-10:
        return None
    u = -2 * math.asin(min(u1 / 4, 1.0))
    t = _mod_pi(math.atan2(eta, xi) + 0.5 * u + _PI)
    v = _mod_pi(phi - t + u)
    if t >= _ZERO and u <= -_ZERO:
        return t, u, v
    return None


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

    def sample(self, step_m: float) -> NDArray[np.float64]:
        """(N, 3) poses at most ``step_m`` apart, both ends included."""
        return sample_segments(self.start, self.segments, step_m)


_Formula = Callable[[float, float, float], Params | None]


def _variants(
    formula: _Formula, word: str, x: float, y: float, phi: float, backwards: bool = False
) -> list[tuple[str, Params]]:
    """The formula under time-flip and reflection (and read backwards for CCC)."""
    flip = str.maketrans("LR", "RL")
    out: list[tuple[str, Params]] = []
    for tf in (False, True):
        for rf in (False, True):
            xx, yy, pp = (-x if tf else x), (-y if rf else y), (-phi if tf != rf else phi)
            p = formula(xx, yy, pp)
            if p is None:
                continue
            t, u, v = (-p[0], -p[1], -p[2]) if tf else p
            params = (v, u, t) if backwards else (t, u, v)
            out.append((word.translate(flip) if rf else word, params))
    return out


def all_paths(start: Pose, goal: Pose, radius_m: float) -> list[ReedsSheppPath]:
    """Every CSC and CCC word between the poses, shortest first."""
    if not (radius_m > 0 and math.isfinite(radius_m)):
        raise ValueError(f"turning radius must be a positive number of metres; got {radius_m}")
    dx, dy = goal.x - start.x, goal.y - start.y
    c, s = math.cos(start.theta), math.sin(start.theta)
    x, y = (c * dx + s * dy) / radius_m, (-s * dx + c * dy) / radius_m
    phi = _mod_pi(goal.theta - start.theta)
    cands = _variants(_lp_sp_lp, "LSL", x, y, phi) + _variants(_lp_sp_rp, "LSR", x, y, phi)
    cands += _variants(_lp_rm_l, "LRL", x, y, phi)
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    cands += _variants(_lp_rm_l, "LRL", xb, yb, phi, backwards=True)
    paths = [ReedsSheppPath(start, radius_m, w, p) for w, p in cands]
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
