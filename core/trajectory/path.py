"""Time-parameterization of a planned path into a :class:`Reference` under the robot's limits.

Replaces the thesis' "number of points × 0.1 s". Along arc length s the speed profile v(s) is
the largest one that respects, everywhere:

* |v| ≤ max speed; |dv/dt| ≤ the acceleration limit (forward then backward pass over s, with
  constant acceleration between knots at most ``knot_spacing_m`` apart);
* curvature limits with κ = dθ/ds: lateral acceleration v²|κ| ≤ a_lat, turn rate |v κ| ≤ ω_max,
  and wheel speed |v| (1 + |κ| track / 2) ≤ the wheel limit (differential drive);
* v = 0 at both ends, at cusps (where the direction of travel flips) and at corners: a vertex
  whose heading changes by more than ``corner_angle_rad`` (a polyline's corner) is turned on
  the spot under ω_max and the rotational acceleration limit, as a differential drive can.

The heading follows the path tangent (tangent + π while reversing) and is interpolated linearly
along each segment between vertex headings (the bisectors of the adjacent segments).
The angular acceleration implied by changes of curvature is not limited.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.geometry import apart_from_previous, wrap_angle, wrap_angles
from core.robot import P3DX, RobotModel
from core.trajectory.reference import Reference, ReferenceSample


def _rotation_time_s(angle_rad: float, w_max: float, alpha: float) -> float:
    """Time of a rest-to-rest turn by ``angle`` under ω_max and α (trapezoid or triangle)."""
    a = abs(angle_rad)
    if a <= w_max * w_max / alpha:
        return 2.0 * math.sqrt(a / alpha)
    return a / w_max + w_max / alpha


def _rotation_at(angle_rad: float, tau: float, w_max: float, alpha: float) -> tuple[float, float]:
    """(angle turned so far, ω) at time ``tau`` into a rest-to-rest turn."""
    a, sgn = abs(angle_rad), math.copysign(1.0, angle_rad)
    peak = min(w_max, math.sqrt(a * alpha))
    t_acc = peak / alpha
    total = _rotation_time_s(a, w_max, alpha)
    tau = min(max(tau, 0.0), total)
    if tau < t_acc:
        return sgn * 0.5 * alpha * tau * tau, sgn * alpha * tau
    t_dec = total - t_acc
    if tau <= t_dec:
        return sgn * (0.5 * alpha * t_acc * t_acc + peak * (tau - t_acc)), sgn * peak
    rest = total - tau
    return sgn * (a - 0.5 * alpha * rest * rest), sgn * alpha * rest


@dataclass(frozen=True, eq=False)
class PathReference(Reference):
    """A path with a speed profile; build it with :func:`time_parameterize`.

    Knot arrays (K knots, K − 1 pieces): ``points`` (K, 2) positions; ``speed`` (K,) |v| at
    each knot; ``arrive`` / ``depart`` (K,) times (they differ where the robot turns on the
    spot); ``turn`` (K,) the on-the-spot turn there; ``heading_in`` / ``heading_out`` (K,);
    per piece ``direction`` (±1) and ``length`` (m).
    """

    points: NDArray[np.float64]
    speed: NDArray[np.float64]
    arrive: NDArray[np.float64]
    depart: NDArray[np.float64]
    turn: NDArray[np.float64]
    heading_in: NDArray[np.float64]
    heading_out: NDArray[np.float64]
    direction: NDArray[np.float64]
    length: NDArray[np.float64]
    max_rot_speed_radps: float
    rot_accel_radps2: float

    @property
    def duration_s(self) -> float:
        return float(self.depart[-1])

    @cached_property
    def _knots(self) -> _KnotLists:
        """The knot arrays as Python floats: :meth:`sample` reads a few per call, and
        indexing numpy arrays for single values costs more than the arithmetic."""
        return _KnotLists(
            self.points.tolist(), self.speed.tolist(), self.arrive.tolist(),
            self.depart.tolist(), self.turn.tolist(), self.heading_in.tolist(),
            self.heading_out.tolist(), self.direction.tolist(), self.length.tolist(),
        )  # fmt: skip

    def _rest(self, k: int, theta: float, t_s: float, omega: float = 0.0) -> ReferenceSample:
        x, y = self._knots.points[k]
        return ReferenceSample(t_s, x, y, 0.0, 0.0, 0.0, 0.0, theta, 0.0, omega)

    def sample(self, t_s: float) -> ReferenceSample:
        kn = self._knots
        last = len(kn.points) - 1
        t = min(max(t_s, 0.0), kn.depart[-1])
        k = min(max(bisect_right(kn.arrive, t) - 1, 0), last)
        if t < kn.depart[k] or k == last:
            if kn.turn[k] == 0.0:
                return self._rest(k, kn.heading_out[k], t_s)
            turned, omega = _rotation_at(
                kn.turn[k], t - kn.arrive[k], self.max_rot_speed_radps, self.rot_accel_radps2
            )
            return self._rest(k, wrap_angle(kn.heading_in[k] + turned), t_s, omega)
        ds = kn.length[k]
        v0, v1 = kn.speed[k], kn.speed[k + 1]
        acc = (v1 * v1 - v0 * v0) / (2.0 * ds)
        tau = t - kn.depart[k]
        s = min(v0 * tau + 0.5 * acc * tau * tau, ds)
        v = max(math.sqrt(max(v0 * v0 + 2.0 * acc * s, 0.0)), 0.0)
        (x0, y0), (x1, y1) = kn.points[k], kn.points[k + 1]
        ux, uy = (x1 - x0) / ds, (y1 - y0) / ds  # travel direction
        dth = wrap_angle(kn.heading_in[k + 1] - kn.heading_out[k])
        kappa = dth / ds  # heading change per metre travelled
        theta = wrap_angle(kn.heading_out[k] + kappa * s)
        # centripetal acceleration along the left normal of the travel direction
        ax, ay = acc * ux - v * v * kappa * uy, acc * uy + v * v * kappa * ux
        return ReferenceSample(
            t_s, x0 + ux * s, y0 + uy * s, v * ux, v * uy, ax, ay, theta, kn.direction[k] * v,
            v * kappa,
        )  # fmt: skip


@dataclass(frozen=True)
class _KnotLists:
    """:class:`PathReference`'s knot arrays as lists (see its fields)."""

    points: list[list[float]]
    speed: list[float]
    arrive: list[float]
    depart: list[float]
    turn: list[float]
    heading_in: list[float]
    heading_out: list[float]
    direction: list[float]
    length: list[float]


def _knots(poses: NDArray[np.float64], spacing_m: float) -> tuple[NDArray[np.float64], ...]:
    """Drop repeated points; return vertices, their headings, and per segment the travel
    direction (±1) and the robot heading (tangent, + π when reversing)."""
    p = poses[apart_from_previous(poses)]
    d = np.diff(p[:, :2], axis=0)
    tangent = np.arctan2(d[:, 1], d[:, 0])
    # reversing where the pose headings point against the direction of travel
    along = np.cos(tangent - p[:-1, 2]) + np.cos(tangent - p[1:, 2])
    direction = np.where(along < 0, -1.0, 1.0)
    heading = wrap_angles(np.where(direction < 0, tangent + np.pi, tangent))
    return p, heading, direction, np.hypot(d[:, 0], d[:, 1])


def _cap_turn_rate_ramps(
    cap: NDArray[np.float64],
    hin: NDArray[np.float64],
    hout: NDArray[np.float64],
    lengths: NDArray[np.float64],
    alpha: float,
    lag_rad: float,
) -> None:
    """Lower the knot speed caps (in place) where the curvature changes faster than a turn
    rate limited to α can follow: over a stretch of length L whose curvature changes by Δκ the
    turn rate must change by v Δκ in L / v, which α allows up to v = √(α L / Δκ); faster, the
    robot falls behind in heading by up to ½ (v Δκ)² / α, which ``lag_rad`` bounds. Stretches
    of 1 to 16 pieces are checked, so a step smeared over a few knots counts as one."""
    if len(lengths) < 2:
        return
    kappa = wrap_angles(hin[1:] - hout[:-1]) / lengths  # signed curvature per piece
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    step_cap = math.sqrt(2.0 * alpha * lag_rad)
    for w in (1, 2, 4, 8, 16):
        if w >= len(kappa):
            break
        dk = np.abs(kappa[w:] - kappa[:-w])
        span = s[w + 1 :] - s[1:-w]  # from the middle of the first piece's end to the last's
        with np.errstate(divide="ignore"):
            limit = np.maximum(step_cap / dk, np.sqrt(alpha * span / dk))
        for o in range(1, w + 1):  # the knots inside the stretch
            cap[o : o + len(limit)] = np.minimum(cap[o : o + len(limit)], limit)


def time_parameterize(
    poses: ArrayLike,
    robot: RobotModel = P3DX,
    *,
    max_speed_mps: float | None = None,
    max_lateral_accel_mps2: float | None = None,
    corner_angle_rad: float = 0.5,
    knot_spacing_m: float = 0.05,
    start_speed_mps: float = 0.0,
    max_heading_lag_rad: float | None = None,
    start_heading_rad: float | None = None,
) -> PathReference:
    """Turn (N, 3) path poses ``[x_m, y_m, theta_rad]`` into a time-optimal-under-limits reference.

    Args:
        poses: the path (a :class:`core.planning.PlanResult`'s ``poses``); a heading pointing
            against the direction of travel marks a reverse segment.
        robot: speed, acceleration, wheel-speed, turn-rate and track limits.
        max_speed_mps: a lower speed cap than the robot's (None = the robot's).
        max_lateral_accel_mps2: v²κ cap (None = the robot's acceleration limit).
        corner_angle_rad: heading changes at a vertex above this are turned on the spot.
        knot_spacing_m: longest piece of constant acceleration.
        start_speed_mps: speed at the first pose (0 = start at rest); when > 0 the path
            starts along its first segment at up to this speed (a replanned path spliced
            onto the one being driven) instead of turning on the spot from rest.
        max_heading_lag_rad: when given, the speed at a step of curvature Δκ is capped so
            that a robot ramping its turn rate at the rotational acceleration limit α lags
            the reference's heading by at most this: v ≤ √(2 α lag) / Δκ (the turn-rate step
            v Δκ takes v Δκ / α to ramp, losing ½ (v Δκ)² / α of heading). None: no cap.
        start_heading_rad: the robot's heading at the start, when it differs from the first
            pose's: the reference first turns on the spot from it (starting at rest).
    """
    arr = np.asarray(poses, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise ValueError(f"poses must be an (N, 3) array of [x, y, theta]; got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("poses contain NaN or infinite values")
    v_cap = robot.max_speed_mps if max_speed_mps is None else max_speed_mps
    a_lat = robot.accel_mps2 if max_lateral_accel_mps2 is None else max_lateral_accel_mps2
    if not (v_cap > 0 and a_lat > 0 and knot_spacing_m > 0 and corner_angle_rad > 0):
        raise ValueError("speed, lateral acceleration, knot spacing and corner angle must be > 0")
    p, heading, direction, seg_len = _knots(arr, knot_spacing_m)
    w_max, alpha = robot.max_rot_speed_radps, robot.rot_accel_radps2
    if len(seg_len) == 0:
        z = np.zeros(1)
        th = np.array([arr[-1, 2]])
        return PathReference(p[:1, :2], z, z, z, z, th, th, np.zeros(0), np.zeros(0), w_max, alpha)
    moving_start = start_speed_mps > 0
    h_in, h_out, stop = _vertex_headings(
        p, heading, direction, corner_angle_rad, moving_start, start_heading_rad
    )
    pieces = _subdivide(p, h_in, h_out, stop, direction, seg_len, knot_spacing_m, moving_start)
    cap = _speed_caps(pieces, robot, v_cap, a_lat, max_heading_lag_rad)
    if moving_start:
        cap[0] = min(cap[0], start_speed_mps)
    v = _accel_limited(cap, pieces.lengths, robot.accel_mps2)
    turns = np.where(pieces.stop, wrap_angles(pieces.hout - pieces.hin), 0.0)
    arrive, depart = _timing(v, pieces.lengths, turns, w_max, alpha)
    return PathReference(
        pieces.points, v, arrive, depart, turns, pieces.hin, pieces.hout, pieces.direction,
        pieces.lengths, w_max, alpha,
    )  # fmt: skip


def _vertex_headings(
    p: NDArray[np.float64],
    heading: NDArray[np.float64],
    direction: NDArray[np.float64],
    corner_angle_rad: float,
    moving_start: bool,
    start_heading_rad: float | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Each vertex's heading in and out, and whether the robot stops there: bisectors at
    smooth vertices; on-the-spot turns at corners, cusps and the ends."""
    n_seg = len(heading)
    h_in = np.empty(n_seg + 1)
    h_out = np.empty(n_seg + 1)
    stop = np.zeros(n_seg + 1, dtype=bool)
    stop[[0, -1]] = True
    h_in[0], h_out[0] = p[0, 2] if start_heading_rad is None else start_heading_rad, heading[0]
    if moving_start:
        stop[0] = False
        h_in[0] = heading[0]
    h_in[-1], h_out[-1] = heading[-1], p[-1, 2]
    for k in range(1, n_seg):
        turn = wrap_angle(float(heading[k] - heading[k - 1]))
        if direction[k] != direction[k - 1] or abs(turn) > corner_angle_rad:
            stop[k] = True
            h_in[k], h_out[k] = heading[k - 1], heading[k]
        else:
            h_in[k] = h_out[k] = wrap_angle(float(heading[k - 1]) + 0.5 * turn)
    return h_in, h_out, stop


@dataclass(frozen=True)
class _Pieces:
    """The path cut into knots (K) and pieces (K - 1) of constant acceleration."""

    points: NDArray[np.float64]
    hin: NDArray[np.float64]
    hout: NDArray[np.float64]
    stop: NDArray[np.bool_]
    direction: NDArray[np.float64]
    lengths: NDArray[np.float64]


def _subdivide(
    p: NDArray[np.float64],
    h_in: NDArray[np.float64],
    h_out: NDArray[np.float64],
    stop: NDArray[np.bool_],
    direction: NDArray[np.float64],
    seg_len: NDArray[np.float64],
    spacing_m: float,
    moving_start: bool,
) -> _Pieces:
    """Cut each segment into pieces at most ``spacing_m`` long, the heading interpolated."""
    pts, kin, kout = [p[0, :2]], [h_in[0]], [h_out[0]]
    kdir: list[float] = []
    klen: list[float] = []
    kstop = [not moving_start]
    for k in range(len(seg_len)):
        # a piece between two stops would be rest to rest, which one constant acceleration
        # cannot do: such a segment gets at least two pieces
        m = max(2 if stop[k] and stop[k + 1] else 1, math.ceil(seg_len[k] / spacing_m))
        dth = wrap_angle(float(h_in[k + 1] - h_out[k]))
        for j in range(1, m + 1):
            f = j / m
            pts.append(p[k, :2] + f * (p[k + 1, :2] - p[k, :2]))
            last = j == m
            hv = wrap_angle(float(h_out[k]) + f * dth)
            kin.append(h_in[k + 1] if last else hv)
            kout.append(h_out[k + 1] if last else hv)
            kstop.append(bool(stop[k + 1]) if last else False)
            kdir.append(direction[k])
            klen.append(seg_len[k] / m)
    return _Pieces(
        np.array(pts), np.array(kin), np.array(kout), np.array(kstop), np.array(kdir),
        np.array(klen),
    )  # fmt: skip


def _speed_caps(
    k: _Pieces, robot: RobotModel, v_cap: float, a_lat: float, lag_rad: float | None
) -> NDArray[np.float64]:
    """Each knot's speed cap from the curvature of its pieces (lateral acceleration, turn
    rate, wheel speed), the turn-rate ramps (``lag_rad``) and the stops."""
    kappa = np.abs(wrap_angles(k.hin[1:] - k.hout[:-1])) / k.lengths
    with np.errstate(divide="ignore"):
        piece_cap = np.minimum.reduce(
            [
                np.full_like(kappa, v_cap),
                np.sqrt(a_lat / kappa),
                robot.max_rot_speed_radps / kappa,
                robot.max_wheel_speed_mps / (1.0 + kappa * robot.track_m / 2.0),
            ]
        )
    cap = np.full(len(k.points), v_cap)
    cap[:-1] = np.minimum(cap[:-1], piece_cap)
    cap[1:] = np.minimum(cap[1:], piece_cap)
    if lag_rad is not None:
        _cap_turn_rate_ramps(cap, k.hin, k.hout, k.lengths, robot.rot_accel_radps2, lag_rad)
    cap[k.stop] = 0.0
    return cap


def _accel_limited(
    cap: NDArray[np.float64], lengths: NDArray[np.float64], accel_mps2: float
) -> NDArray[np.float64]:
    """The fastest knot speeds under ``cap`` that the acceleration limit can reach and shed
    (a forward and a backward pass)."""
    v = cap.copy()
    for k in range(len(lengths)):
        v[k + 1] = min(v[k + 1], math.sqrt(v[k] ** 2 + 2 * accel_mps2 * lengths[k]))
    for k in range(len(lengths) - 1, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2 * accel_mps2 * lengths[k]))
    return v


def _timing(
    v: NDArray[np.float64],
    lengths: NDArray[np.float64],
    turns: NDArray[np.float64],
    w_max: float,
    alpha: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Each knot's arrival and departure times (they differ by its turn on the spot)."""
    rot = np.array([_rotation_time_s(a, w_max, alpha) if a != 0 else 0.0 for a in turns])
    dt = 2.0 * lengths / (v[:-1] + v[1:])
    arrive, depart = np.empty(len(v)), np.empty(len(v))
    t = 0.0
    for k in range(len(v)):
        arrive[k] = t
        t += rot[k]
        depart[k] = t
        if k < len(dt):
            t += dt[k]
    return arrive, depart
