"""The thesis' formula trajectories (digest §7), defined soundly.

Every shape starts at the origin with its tangent along +x and is traversed
counter-clockwise at a uniform angle rate φ = 2π t / T (the line at uniform speed):

* circle of radius R: centre (0, R);
* limaçon (the thesis' "snail") r = R(½ + cos φ), with its inner loop;
* four-petal rose r = R sin 2φ;
* straight line from the origin to (x, y).

The printed formulas of the thesis are garbled (its circle misses the origin and its
"snail" is a second rose); these are the curves its figures and wheel speeds describe.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from core.trajectory.reference import Reference, ReferenceSample, sample_from_derivatives

ShapeName = Literal["line", "circle", "snail", "rose"]
SHAPES: tuple[ShapeName, ...] = ("line", "circle", "snail", "rose")

Vec = tuple[float, float]
#: Polar curve: φ ↦ (r, dr/dφ, d²r/dφ²) for a size R of 1.
PolarFn = Callable[[float], tuple[float, float, float]]


def _polar_xy(r: float, dr: float, ddr: float, phi: float) -> tuple[Vec, Vec, Vec]:
    """Cartesian point and its φ-derivatives for a polar curve r(φ)."""
    c, s = math.cos(phi), math.sin(phi)
    p = (r * c, r * s)
    dp = (dr * c - r * s, dr * s + r * c)
    ddp = (ddr * c - 2 * dr * s - r * c, ddr * s + 2 * dr * c - r * s)
    return p, dp, ddp


@dataclass(frozen=True)
class PolarShape(Reference):
    """A closed polar curve placed to start at the origin with tangent +x, traversed once in T.

    Args:
        radial: the unit-size polar function.
        size_m: R, the scale of the curve.
        period_s: T, the time for one full turn of φ (0 → 2π).
        name: shape name for reports.
    """

    radial: PolarFn
    size_m: float
    period_s: float
    name: str

    def __post_init__(self) -> None:
        if not (self.size_m > 0 and math.isfinite(self.size_m)):
            raise ValueError(
                f"{self.name}: radius must be a positive number of metres; got {self.size_m}"
            )
        # the speed R·2π/T must be finite too (a duration of 1e-300 s is not a trajectory)
        if not (self.period_s > 0 and math.isfinite(2 * math.pi * self.size_m / self.period_s)):
            raise ValueError(
                f"{self.name}: duration must be a positive number of seconds; got {self.period_s}"
            )

    @property
    def duration_s(self) -> float:
        return self.period_s

    def _frame(self) -> tuple[Vec, float]:
        """Offset and rotation that bring φ = 0 to the origin with tangent +x."""
        r, dr, ddr = self.radial(0.0)
        p0, dp0, _ = _polar_xy(r, dr, ddr, 0.0)
        return p0, -math.atan2(dp0[1], dp0[0])

    def sample(self, t_s: float) -> ReferenceSample:
        t = min(max(t_s, 0.0), self.period_s)
        rate = 2 * math.pi / self.period_s
        phi = rate * t
        r, dr, ddr = self.radial(phi)
        p, dp, ddp = _polar_xy(r, dr, ddr, phi)
        (ox, oy), rot = self._frame()
        c, s = math.cos(rot), math.sin(rot)
        R = self.size_m
        px, py = p[0] - ox, p[1] - oy
        pos = (R * (c * px - s * py), R * (s * px + c * py))
        moving = 0.0 < t_s < self.period_s or t_s == 0.0
        k1 = R * rate if moving else 0.0
        k2 = R * rate * rate if moving else 0.0
        vel = (k1 * (c * dp[0] - s * dp[1]), k1 * (s * dp[0] + c * dp[1]))
        acc = (k2 * (c * ddp[0] - s * ddp[1]), k2 * (s * ddp[0] + c * ddp[1]))
        tangent = math.atan2(c * dp[1] + s * dp[0], c * dp[0] - s * dp[1])
        return sample_from_derivatives(t, pos, vel, acc, tangent)


def _circle(phi: float) -> tuple[float, float, float]:
    return 1.0, 0.0, 0.0


def _limacon(phi: float) -> tuple[float, float, float]:
    return 0.5 + math.cos(phi), -math.sin(phi), -math.cos(phi)


def _rose(phi: float) -> tuple[float, float, float]:
    return math.sin(2 * phi), 2 * math.cos(2 * phi), -4 * math.sin(2 * phi)


def circle(radius_m: float, duration_s: float) -> Reference:
    """Circle of radius R through the origin, centre (0, R), once counter-clockwise in T."""
    return PolarShape(_circle, radius_m, duration_s, "circle")


def snail(radius_m: float, duration_s: float) -> Reference:
    """Limaçon r = R(½ + cos φ) with its inner loop, once in T."""
    return PolarShape(_limacon, radius_m, duration_s, "snail")


def rose(radius_m: float, duration_s: float) -> Reference:
    """Four-petal rose r = R sin 2φ, all four petals in T."""
    return PolarShape(_rose, radius_m, duration_s, "rose")


@dataclass(frozen=True)
class LineReference(Reference):
    """Straight line from the origin to (x, y) at uniform speed in T (thesis: X = d·t/T).

    Args:
        to_xy: end point in metres.
        period_s: T in seconds.
    """

    to_xy: tuple[float, float]
    period_s: float
    name: str = "line"

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in self.to_xy) or math.hypot(*self.to_xy) == 0:
            raise ValueError(
                f"line: the end point must be finite and not the origin; got {self.to_xy}"
            )
        if not (self.period_s > 0 and math.isfinite(self.period_s)):
            raise ValueError(
                f"line: duration must be a positive number of seconds; got {self.period_s}"
            )

    @property
    def duration_s(self) -> float:
        return self.period_s

    def sample(self, t_s: float) -> ReferenceSample:
        t = min(max(t_s, 0.0), self.period_s)
        f = t / self.period_s
        x, y = self.to_xy
        moving = t_s < self.period_s
        vel = (x / self.period_s, y / self.period_s) if moving else (0.0, 0.0)
        return sample_from_derivatives(t, (x * f, y * f), vel, (0.0, 0.0), math.atan2(y, x))


def line(to_xy: tuple[float, float], duration_s: float) -> Reference:
    """Straight line from the origin to ``to_xy`` in T."""
    return LineReference((float(to_xy[0]), float(to_xy[1])), float(duration_s))


def make_shape(
    shape: str, duration_s: float, radius_m: float = 1.0, to_xy: tuple[float, float] = (3.0, 0.0)
) -> Reference:
    """Build a formula trajectory by name (``line``, ``circle``, ``snail``, ``rose``)."""
    if shape == "line":
        return line(to_xy, duration_s)
    builders = {"circle": circle, "snail": snail, "rose": rose}
    if shape not in builders:
        raise ValueError(f"unknown shape {shape!r}; choose one of {', '.join(SHAPES)}")
    return builders[shape](radius_m, duration_s)
