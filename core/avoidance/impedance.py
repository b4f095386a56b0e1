"""The thesis' impedance avoidance (eq. 49-52): deflect the commanded velocity from sonar echoes.

For each front sonar with a reading d(S) inside its start distance d_div, a deviation angle

    φ = sign(σ) · atan(k / |d(S) − d_min|)

rotates the commanded inertial velocity (Ẋ, Ẏ) and a factor β ∈ ]0, 1[ slows it (eq. 52);
outside d_div the command passes unchanged, and the tracking controller pulls the robot back
onto its reference afterwards. The nearest reading (relative to its d_div) decides.

Thesis values: d_min = 0.45 m, avoidance from 0.65 m ahead (Fig. 48 gives a d_div per sensor;
its figure is not legible in our copy, so the side sensors' smaller values below are ours),
k = 8 (chosen over 2 and 4). The thesis prints β = 4.5, which contradicts β < 1; we take 0.5.
σ turns away from the side the sensor looks at: sensors on the left (y > 0) turn right.

Eq. 52 acts on the PID's commanded inertial velocity U = (Ẋ, Ẏ), before the (Ẋ, Ẏ) → (v, ω)
mapping; the navigator hands :meth:`ImpedanceFilter.inertial` to the XY PID for that. A
(v, ω) controller has no inertial command, but the velocity of a point ℓ ahead of the axle,
``ṗ = v·h + ω·ℓ·n`` (h the heading, n its left normal), is one and maps back exactly
(``v = ṗ·h``, ``ω = ṗ·n / ℓ``; the look-ahead point of feedback linearization): rotating and
scaling ṗ by eq. 52 is the sound equivalent (:meth:`ImpedanceFilter.body`).

Two additions of ours, both switchable: the turn direction is *latched* while an obstacle stays
inside d_div (with an obstacle dead ahead the two ±10° sensors alternate as the nearest, and
σ would flip the turn every cycle), and a stop distance below which forward motion stops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from core.geometry import rotate
from core.robot import P3DX


def _default_d_div() -> tuple[float, ...]:
    # front-facing sensors start at 0.65 m; the diagonal and side ones, which see obstacles
    # the robot will pass rather than hit, start later
    by_heading = {90: 0.50, 50: 0.55, 30: 0.65, 10: 0.65}
    return tuple(by_heading[round(abs(math.degrees(p[2])))] for p in P3DX.front_sonar_poses)


def _default_sigma() -> tuple[float, ...]:
    return tuple(-1.0 if p[1] > 0 else 1.0 for p in P3DX.front_sonar_poses)


@dataclass(frozen=True)
class ImpedanceParams:
    """Parameters of eq. 49-52, one entry per front sonar (P3-DX sonars 0-7).

    Args:
        d_div_m: per-sensor distance at which avoidance starts.
        sigma: per-sensor turn direction (+1 left / counter-clockwise, −1 right).
        d_min_m: the minimum distance the robot keeps (φ → ±90° there).
        k_m: gain of the deviation angle (larger turns harder sooner).
        beta: speed factor while avoiding, in ]0, 1[.
        latch: keep the first turn direction until no obstacle is inside d_div (ours).
        point_offset_m: ℓ, the look-ahead point for (v, ω) controllers.
    """

    d_div_m: tuple[float, ...] = _default_d_div()
    sigma: tuple[float, ...] = _default_sigma()
    d_min_m: float = 0.45
    k_m: float = 8.0
    beta: float = 0.5
    latch: bool = True
    point_offset_m: float = 0.2

    def __post_init__(self) -> None:
        if len(self.d_div_m) != len(self.sigma):
            raise ValueError("d_div_m and sigma need one entry per sonar")
        if not 0.0 < self.beta < 1.0:
            raise ValueError(f"beta is a speed factor in ]0, 1[; got {self.beta}")
        if self.k_m <= 0 or self.d_min_m < 0:
            raise ValueError("k_m must be > 0 and d_min_m ≥ 0")
        if not self.point_offset_m > 0:
            raise ValueError(f"point_offset_m must be > 0; got {self.point_offset_m}")


@dataclass(frozen=True, slots=True)
class Deviation:
    """The avoidance decision for one cycle.

    Args:
        active: an obstacle is inside some sensor's d_div.
        phi_rad: rotation to apply to the commanded velocity.
        beta: speed factor to apply (1 when inactive).
        sensor: index of the deciding sonar, or −1.
    """

    active: bool
    phi_rad: float
    beta: float
    sensor: int


class ImpedanceAvoidance:
    """Eq. 49-52 as a stateless filter on the commanded inertial velocity."""

    def __init__(self, params: ImpedanceParams | None = None) -> None:
        self.params = params or ImpedanceParams()

    def deviation(self, ranges_m: Sequence[float]) -> Deviation:
        """Deviation angle and speed factor from the front sonar ranges (``inf`` = no echo)."""
        p = self.params
        best, best_ratio = -1, math.inf
        for i, d in enumerate(ranges_m[: len(p.d_div_m)]):
            if math.isfinite(d) and d <= p.d_div_m[i] and d / p.d_div_m[i] < best_ratio:
                best, best_ratio = i, d / p.d_div_m[i]
        if best < 0:
            return Deviation(False, 0.0, 1.0, -1)
        gap = abs(ranges_m[best] - p.d_min_m)
        phi = math.pi / 2 if gap == 0 else math.atan(p.k_m / gap)
        return Deviation(True, math.copysign(phi, p.sigma[best]), p.beta, best)

    def apply(self, vx_mps: float, vy_mps: float, ranges_m: Sequence[float]) -> tuple[float, float]:
        """Eq. 52: the commanded inertial velocity, rotated by φ and scaled by β near obstacles."""
        dev = self.deviation(ranges_m)
        if not dev.active:
            return vx_mps, vy_mps
        rx, ry = rotate(vx_mps, vy_mps, dev.phi_rad)
        return dev.beta * rx, dev.beta * ry


class ImpedanceFilter:
    """Eq. 49-52 once per cycle, with the turn direction latched, for either kind of controller.

    Call :meth:`update` with each sonar reading, then apply the decision with
    :meth:`inertial` (to a commanded world velocity) or :meth:`body` (to a (v, ω) command).
    """

    def __init__(self, params: ImpedanceParams | None = None) -> None:
        self.avoidance = ImpedanceAvoidance(params)
        self.params = self.avoidance.params
        self.current = Deviation(False, 0.0, 1.0, -1)
        self._sign = 0.0
        #: the last commanded world velocity after eq. 52 (see :meth:`inertial`)
        self.last: tuple[float, float] | None = None

    def update(self, ranges_m: Sequence[float]) -> Deviation:
        """This cycle's deviation (the latched direction while avoidance stays active)."""
        dev = self.avoidance.deviation(ranges_m)
        if not dev.active:
            self._sign = 0.0
        elif self.params.latch:
            if self._sign == 0.0:
                self._sign = math.copysign(1.0, dev.phi_rad)
            dev = Deviation(True, math.copysign(dev.phi_rad, self._sign), dev.beta, dev.sensor)
        self.current = dev
        return dev

    def inertial(self, vx_mps: float, vy_mps: float) -> tuple[float, float]:
        """Eq. 52 on a commanded world-frame velocity (the result is kept in :attr:`last`)."""
        dev = self.current
        if dev.active:
            rx, ry = rotate(vx_mps, vy_mps, dev.phi_rad)
            vx_mps, vy_mps = dev.beta * rx, dev.beta * ry
        self.last = (vx_mps, vy_mps)
        return vx_mps, vy_mps

    def body(self, v_mps: float, omega_radps: float) -> tuple[float, float]:
        """Eq. 52 on the velocity of the look-ahead point of a (v, ω) command."""
        dev = self.current
        if not dev.active:
            return v_mps, omega_radps
        ell = self.params.point_offset_m
        a, b = rotate(v_mps, omega_radps * ell, dev.phi_rad)  # in the robot frame
        return dev.beta * a, dev.beta * b / ell
