"""UMBmark: measure a robot's systematic odometry errors and the ARIA parameters that fix them.

The test is Borenstein & Feng's bidirectional square (IEEE T-RA 12(6), 1996): the robot
drives a square of side L by its own odometry, ``n`` times clockwise and ``n`` times
counter-clockwise, and at each return the true end position is measured in the start frame
(x along the first leg, y to the left). The return error (true − odometric end) of each
direction averages into a centre of gravity; two errors explain both to first order:

* α, the angle every 90° corner falls short by, from the effective track (E_b);
* β, the heading one straight leg curves by, from the wheel-diameter ratio (E_d).

Propagating both through the three corners that move the end point gives (derived here,
small angles, α > 0 = turns too short, β > 0 = legs curve left)::

    cw:  x = −2L(α + β),  y = −2L(α + β)
    ccw: x = +2L(β − α),  y = −2L(β − α)

so α = (x_cw + x_ccw)/(−4L) and β = (x_cw − x_ccw)/(−4L), the paper's formulas; then
E_b = 90°/(90° − α), R = (L/2)/sin(β/2) and E_d = (R + b/2)/(R − b/2). The y errors carry
the same two numbers (α = (y_cw − y_ccw)/(−4L), β = (y_cw + y_ccw)/(−4L)).

The first-order formulas are biased by the square of the errors: on the simulator, with
E_d = 1.005 they misread E_b by 0.3 %. ``model="exact"`` (the default) starts from them and
fits α and β to the centroids through the exact geometry (arcs of length L turning by β,
corners of 90° − α) by Gauss-Newton; ``axes="xy"`` fits the y errors too, which halves the
variance the noise leaves. ``model="paper", axes="x"`` is Borenstein & Feng's computation.

The driving routine (:mod:`core.calibration.square`) takes the robot as a step function (a
command in, the next SIP out), so the same code drives the simulator and, through a blocking
adapter, a real robot; the truth comes from a ``GroundTruth`` there (the simulator's true
pose, or an operator's tape measure).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

from core.errors import CargaError, InvalidParameter
from core.geometry import Pose
from core.messages import DriveCommand, Observation
from core.robot import integrate_arc

Direction = Literal["cw", "ccw"]
Axes = Literal["x", "xy"]
ErrorModel = Literal["exact", "paper"]
StepFn = Callable[[DriveCommand], Observation]

#: ARIA's DriftFactor unit: "1/8192 increments to be added or subtracted from the left encoder
#: ticks in order to compensate for tire differences" (amor-ros-pkg/rosaria ``cfg/RosAria.cfg``).
DRIFT_FACTOR_PER_UNIT = 1.0 / 8192.0
#: DriftFactor is a signed 16-bit CONFIG field (arcos-protocol.md §8.1, field 43).
DRIFT_FACTOR_RANGE = (-32768, 32767)
#: RevCount is an unsigned 16-bit CONFIG field (arcos-protocol.md §8.1, field 18).
REV_COUNT_MAX = 65535


class SquareNotCompleted(CargaError, RuntimeError):
    """The robot did not finish a leg of the square in time (stalled, blocked or unpowered)."""


def umbmark_wheel_factors(e_d: float) -> tuple[float, float]:
    """(c_L, c_R): each wheel's true travel per nominal encoder metre, for E_d = D_R/D_L.

    The UMBmark model keeps the mean diameter nominal, so c_L = 2/(E_d + 1) and
    c_R = 2/(1/E_d + 1); both are exactly 1.0 when E_d = 1.
    """
    return 2.0 / (e_d + 1.0), 2.0 * e_d / (e_d + 1.0)


@dataclass(frozen=True)
class SquareRun:
    """One square: where odometry and the truth put its end, in the start frame (m)."""

    direction: Direction
    index: int
    odometric_end_m: tuple[float, float]
    true_end_m: tuple[float, float]

    @property
    def error_m(self) -> tuple[float, float]:
        """Return error ε = true − odometric end position (x, y), metres."""
        return (
            self.true_end_m[0] - self.odometric_end_m[0],
            self.true_end_m[1] - self.odometric_end_m[1],
        )


@dataclass(frozen=True)
class UMBmarkEstimate:
    """What the squares say about the robot.

    Args:
        side_m: the square's side L.
        track_m: the nominal track b the odometry uses.
        runs_per_direction: squares averaged per direction (the smaller count).
        centroid_cw_m: mean return error of the clockwise squares (x, y).
        centroid_ccw_m: mean return error of the counter-clockwise squares (x, y).
        alpha_rad: corner deficit α (> 0: turns fall short, the true track is wider).
        beta_rad: curve of one straight leg β (> 0: legs curve left, right wheel larger).
        e_b: effective track / nominal track.
        e_d: right / left wheel diameter.
        e_max_syst_m: the paper's score, the larger distance of the two centroids.
        e_b_stderr: standard error of ``e_b`` from the scatter of the runs (``nan`` with
            fewer than two runs in a direction), propagated to first order.
        e_d_stderr: the same for ``e_d``.
    """

    side_m: float
    track_m: float
    runs_per_direction: int
    centroid_cw_m: tuple[float, float]
    centroid_ccw_m: tuple[float, float]
    alpha_rad: float
    beta_rad: float
    e_b: float
    e_d: float
    e_max_syst_m: float
    e_b_stderr: float = math.nan
    e_d_stderr: float = math.nan


def _centroid_variance(errors: Sequence[tuple[float, float]], a: tuple[float, float]) -> float:
    """Variance of a·(mean error) from the runs' scatter (``nan`` for a single run)."""
    n = len(errors)
    if n < 2:
        return math.nan
    values = [a[0] * x + a[1] * y for x, y in errors]
    return statistics.variance(values) / n


def _stderrs(
    cw: Sequence[tuple[float, float]],
    ccw: Sequence[tuple[float, float]],
    axes: Axes,
    k: float,
) -> tuple[float, float]:
    """Standard errors of (α, β): both are linear in the centroids (see the module doc)."""
    if axes == "x":
        a_cw, a_ccw, b_cw, b_ccw = (1.0, 0.0), (1.0, 0.0), (1.0, 0.0), (-1.0, 0.0)
        scale = 1.0 / k
    else:
        a_cw, a_ccw, b_cw, b_ccw = (1.0, 1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)
        scale = 0.5 / k
    var_a = _centroid_variance(cw, a_cw) + _centroid_variance(ccw, a_ccw)
    var_b = _centroid_variance(cw, b_cw) + _centroid_variance(ccw, b_ccw)
    return abs(scale) * math.sqrt(var_a), abs(scale) * math.sqrt(var_b)


def square_return_error(
    direction: Direction, side_m: float, alpha_rad: float, beta_rad: float
) -> tuple[float, float]:
    """Exact true end (x, y) of a square whose legs curve by β and whose corners turn 90° − α.

    This is the return error when the odometric square closes exactly.
    """
    sign = 1.0 if direction == "ccw" else -1.0
    pose = Pose()
    for k in range(4):
        pose = integrate_arc(pose, side_m, beta_rad, 1.0)
        if k < 3:
            pose = Pose(pose.x, pose.y, pose.theta + sign * (0.5 * math.pi - alpha_rad))
    return pose.x, pose.y


def _fit_exact(
    targets: Sequence[tuple[Direction, int, float]], side_m: float, alpha: float, beta: float
) -> tuple[float, float]:
    """Gauss-Newton on (α, β) so the exact return errors match ``targets`` (dir, axis, value)."""

    def residuals(a: float, b: float) -> list[float]:
        ends = {d: square_return_error(d, side_m, a, b) for d in ("cw", "ccw")}
        return [ends[d][axis] - value for d, axis, value in targets]

    h = 1e-7
    for _ in range(20):
        r0 = residuals(alpha, beta)
        ja = [(ra - r) / h for ra, r in zip(residuals(alpha + h, beta), r0, strict=True)]
        jb = [(rb - r) / h for rb, r in zip(residuals(alpha, beta + h), r0, strict=True)]
        # normal equations of the 2-parameter least-squares step
        saa, sab, sbb = (
            sum(p * q for p, q in zip(u, w, strict=True)) for u, w in ((ja, ja), (ja, jb), (jb, jb))
        )
        sar = sum(p * q for p, q in zip(ja, r0, strict=True))
        sbr = sum(p * q for p, q in zip(jb, r0, strict=True))
        det = saa * sbb - sab * sab
        if det == 0.0:
            break
        da, db = (sbb * sar - sab * sbr) / det, (saa * sbr - sab * sar) / det
        alpha, beta = alpha - da, beta - db
        if abs(da) < 1e-12 and abs(db) < 1e-12:
            break
    return alpha, beta


def estimate_errors(
    runs: Sequence[SquareRun],
    side_m: float,
    track_m: float,
    axes: Axes = "xy",
    model: ErrorModel = "exact",
) -> UMBmarkEstimate:
    """E_d and E_b from the return errors of clockwise and counter-clockwise squares.

    Args:
        runs: the squares (at least one per direction).
        side_m: the side L they were driven with.
        track_m: the nominal track b of the odometry.
        axes: ``"x"`` reads the x errors only, as the paper does; ``"xy"`` both axes.
        model: ``"exact"`` fits the exact square geometry; ``"paper"`` is first order.
    """
    if not (side_m > 0 and track_m > 0):
        raise InvalidParameter(f"side ({side_m} m) and track ({track_m} m) must be positive")
    if axes not in ("x", "xy") or model not in ("exact", "paper"):
        raise InvalidParameter(
            f"axes must be 'x' or 'xy' and model 'exact' or 'paper'; got {axes!r}, {model!r}"
        )
    cw = [r.error_m for r in runs if r.direction == "cw"]
    ccw = [r.error_m for r in runs if r.direction == "ccw"]
    if not cw or not ccw:
        raise InvalidParameter(
            f"UMBmark needs squares in both directions; got {len(cw)} clockwise and "
            f"{len(ccw)} counter-clockwise (the two errors cancel in one direction)"
        )
    x_cw, y_cw = (statistics.fmean(v) for v in zip(*cw, strict=True))
    x_ccw, y_ccw = (statistics.fmean(v) for v in zip(*ccw, strict=True))
    k = -4.0 * side_m
    alpha, beta = (x_cw + x_ccw) / k, (x_cw - x_ccw) / k
    if axes == "xy":
        alpha = 0.5 * (alpha + (y_cw - y_ccw) / k)
        beta = 0.5 * (beta + (y_cw + y_ccw) / k)
    if model == "exact":
        targets: list[tuple[Direction, int, float]] = [("cw", 0, x_cw), ("ccw", 0, x_ccw)]
        if axes == "xy":
            targets += [("cw", 1, y_cw), ("ccw", 1, y_ccw)]
        alpha, beta = _fit_exact(targets, side_m, alpha, beta)
    e_b = (0.5 * math.pi) / (0.5 * math.pi - alpha)
    # R is the radius of a leg's arc: (L/2)/sin(β/2) in the paper (L the chord), L/β exactly
    # (L the arc the odometry measured); b is the true track E_b·b, whose spacing the arc
    # follows (the paper's nominal b differs by a term of order (E_d − 1)(E_b − 1))
    inv_r = math.sin(0.5 * beta) / (0.5 * side_m) if model == "paper" else beta / side_m
    half_b_over_r = 0.5 * e_b * track_m * inv_r
    e_d = (1.0 + half_b_over_r) / (1.0 - half_b_over_r)
    alpha_se, beta_se = _stderrs(cw, ccw, axes, k)
    # dE_b/dα = E_b²/(π/2); dE_d/dβ = 2/(1 − h)² · E_b·b/(2L), h = (b/2)/R
    e_b_se = e_b * e_b / (0.5 * math.pi) * alpha_se
    e_d_se = 2.0 / (1.0 - half_b_over_r) ** 2 * 0.5 * e_b * track_m / side_m * beta_se
    return UMBmarkEstimate(
        side_m=side_m,
        track_m=track_m,
        runs_per_direction=min(len(cw), len(ccw)),
        centroid_cw_m=(x_cw, y_cw),
        centroid_ccw_m=(x_ccw, y_ccw),
        alpha_rad=alpha,
        beta_rad=beta,
        e_b=e_b,
        e_d=e_d,
        e_max_syst_m=max(math.hypot(x_cw, y_cw), math.hypot(x_ccw, y_ccw)),
        e_b_stderr=e_b_se,
        e_d_stderr=e_d_se,
    )


@dataclass(frozen=True)
class AriaCorrection:
    """The ARCOS/ARIA parameters (CONFIG fields) that take out E_d and E_b.

    Args:
        drift_factor: new DriftFactor: the left encoder's count is scaled by
            1 + DriftFactor/8192, and the left wheel must count 1/E_d of what it counts now.
        rev_count: new RevCount (the differential ticks of a 180° turn), or ``None`` when
            the current value was not given; ticks ∝ the true track, so it scales by E_b.
        rev_count_scale: the factor RevCount scales by (E_b).
        track_m: the corrected track for carga's own kinematics, E_b · b.
        left_wheel_factor: c_L, the left wheel's true travel per nominal metre.
        right_wheel_factor: c_R, the right wheel's; after the DriftFactor correction both
            encoders read c_R short or long, a scale only TicksMM could take, to the nearest
            tick per millimetre.
    """

    drift_factor: int
    rev_count: int | None
    rev_count_scale: float
    track_m: float
    left_wheel_factor: float
    right_wheel_factor: float


def aria_corrections(
    e_d: float, e_b: float, track_m: float, drift_factor: int = 0, rev_count: int | None = None
) -> AriaCorrection:
    """The DriftFactor and RevCount that correct E_d and E_b measured with the current ones.

    Assumption (not pinned down by our sources): DriftFactor multiplies the left count by
    1 + DriftFactor/8192 (positive = the left wheel counts more), as the rosaria description
    "added to or subtracted from the left encoder ticks" reads; check the sign on the robot
    with a second UMBmark run, which should then report E_d ≈ 1.

    Args:
        e_d: measured wheel-diameter ratio D_R/D_L (with the current DriftFactor in place).
        e_b: measured track scale (with the current RevCount in place).
        track_m: the nominal track.
        drift_factor: the robot's current DriftFactor (CONFIG field 43).
        rev_count: the robot's current RevCount (CONFIG field 18), if known.
    """
    for name, value in (("e_d", e_d), ("e_b", e_b)):
        if not (math.isfinite(value) and 0.5 < value < 2.0):
            raise InvalidParameter(f"{name} must be a ratio near 1.0; got {value}")
    low, high = DRIFT_FACTOR_RANGE
    if not low <= drift_factor <= high:
        raise InvalidParameter(f"DriftFactor is a signed 16-bit value; got {drift_factor}")
    if rev_count is not None and not 0 < rev_count <= REV_COUNT_MAX:
        raise InvalidParameter(f"RevCount is a positive 16-bit value; got {rev_count}")
    left_scale = (1.0 + drift_factor * DRIFT_FACTOR_PER_UNIT) / e_d
    new_drift = round((left_scale - 1.0) / DRIFT_FACTOR_PER_UNIT)
    if not low <= new_drift <= high:
        raise InvalidParameter(f"E_d {e_d} needs DriftFactor {new_drift}, beyond 16 bits")
    new_rev = None if rev_count is None else round(rev_count * e_b)
    if new_rev is not None and new_rev > REV_COUNT_MAX:
        raise InvalidParameter(f"E_b {e_b} needs RevCount {new_rev}, beyond 16 bits")
    c_left, c_right = umbmark_wheel_factors(e_d)
    return AriaCorrection(new_drift, new_rev, e_b, e_b * track_m, c_left, c_right)
