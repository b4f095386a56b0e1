"""The sonar measurement model: how likely a set of sonar ranges is from a pose on the map.

A likelihood field over the map's distance-to-obstacle field (computed once per map), made
for a sonar's wide beam and for a floor with things the map lacks:

* **hit**: a reading r says some surface lies at r somewhere in the 30° cone, so the beam end
  is placed at r along a few rays across the cone and the best one (nearest to a mapped
  surface, distance d) counts: ``exp(-d² / 2σ²)``. A ray counts only if it runs clear of
  the map to nearly r: an echo comes from the first surface a ray meets, and an end point
  behind a wall explains nothing (a bare likelihood field ignores this and sees through
  walls: randomized missions 77 and 161 settled 0.65 m off on a pose whose rays ended past
  the wall their cones met first);
* **short**: a reading well short of the nearest mapped surface in the cone is an unmapped
  obstacle or a person, as likely from the right pose as from a wrong one, so it earns a
  constant instead of the hit term's near-zero;
* **max range** (no echo, ``inf``): likely where the map has no surface in the cone within
  range, and still possible (a dropout, a grazing wall) where it has one;
* **random**: a floor under every reading.

The nearest mapped surface in a cone is found by cone marching on the distance field (step
the axis by what keeps the whole cone clear, stop when a surface enters it): one walk per
beam, and cheap in the open aisles where the beams are long. Beams are combined in log
space; the filter tempers the sum (sonar beams are correlated).

Sensor facts (the same sources as the simulator's ring, ``core.sim.sonar``): ranges up to
5 m (ARIA ``ArSonarDevice``), a 30° cone (Stage ``p3dxsonar``, SONARNL ``SonarAperture``).
The mixture weights and σ are assumptions after the localization notes §6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.errors import InvalidParameter
from core.maps.grid import OccupancyGrid

#: ARIA ``ArSonarDevice``: the longest range a P3-DX sonar reports (m).
SONAR_MAX_RANGE_M = 5.0
#: The beam's full opening angle: Stage ``p3dxsonar`` and SONARNL ``SonarAperture``, 30°.
SONAR_CONE_RAD = math.radians(30.0)
#: The kernel marks a cone's blocked rays in the bits of one 64-bit integer.
MAX_RAYS_PER_CONE = 63


@dataclass(frozen=True, slots=True)
class SonarModelOptions:
    """The mixture and the beam geometry of the sonar model.

    Args:
        max_range_m: the longest reading; longer or ``inf`` is "no echo".
        cone_rad: full opening angle of a beam.
        rays_per_cone: rays across the cone (odd: one on the axis).
        sigma_hit_m: spread of a reading about the mapped surface (range noise plus the map's
            cell and the cone's arc).
        z_hit: weight of the hit term.
        z_short: likelihood of a reading short of every mapped surface in the cone.
        z_rand: floor under every reading.
        z_miss: likelihood of no echo where the map has a surface in the cone well within range.
        miss_ramp_m: over this last stretch before ``max_range_m`` a mapped surface's echo
            fades from expected (``z_miss``) to not expected (1).
        short_margin_m: a reading must be this much shorter than the nearest mapped surface
            to count as short.
        max_dist_m: distances to the map beyond this count as this (AMCL's
            ``laser_likelihood_max_dist``, 2 m).
        explained_m: a reading within this of a mapped surface is explained by the map
            (for the score).
        long_margin_m: an echo this much farther than the nearest mapped surface in its cone
            reads *through* the map (a contradiction: an unmapped object only shortens one).
        occlusion_tol_m: a ray's end point counts for the hit term only if the ray runs clear
            of mapped surfaces to this short of the reading (∞: no occlusion check, the bare
            likelihood field).
    """

    max_range_m: float = SONAR_MAX_RANGE_M
    cone_rad: float = SONAR_CONE_RAD
    rays_per_cone: int = 5
    sigma_hit_m: float = 0.08
    z_hit: float = 0.85
    z_short: float = 0.1
    z_rand: float = 0.05
    z_miss: float = 0.2
    miss_ramp_m: float = 0.5
    short_margin_m: float = 0.2
    max_dist_m: float = 2.0
    explained_m: float = 0.15
    long_margin_m: float = 0.6
    occlusion_tol_m: float = 0.15

    def __post_init__(self) -> None:
        if not 1 <= self.rays_per_cone <= MAX_RAYS_PER_CONE or self.rays_per_cone % 2 == 0:
            raise InvalidParameter(
                f"rays_per_cone must be odd and in [1, {MAX_RAYS_PER_CONE}]; got "
                f"{self.rays_per_cone}"
            )
        for name in ("max_range_m", "sigma_hit_m", "z_rand", "max_dist_m", "explained_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameter(f"sonar model {name} must be a number > 0; got {value}")
        for name in (
            "z_hit",
            "z_short",
            "z_miss",
            "miss_ramp_m",
            "short_margin_m",
            "long_margin_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InvalidParameter(f"sonar model {name} must be a number ≥ 0; got {value}")
        if not self.occlusion_tol_m >= 0:  # inf: no check
            raise InvalidParameter(
                f"sonar model occlusion_tol_m must be ≥ 0 m (inf: no check); got "
                f"{self.occlusion_tol_m}"
            )
        if not 0 <= self.cone_rad < math.pi:
            raise InvalidParameter(f"cone_rad must be in [0, π); got {self.cone_rad}")

    def params(self) -> NDArray[np.float64]:
        """The numbers the kernel reads, in its order."""
        return np.array(
            [
                self.max_range_m,
                self.sigma_hit_m,
                self.z_hit,
                self.z_short,
                self.z_rand,
                self.z_miss,
                self.miss_ramp_m,
                self.short_margin_m,
                self.max_dist_m,
                self.explained_m,
                math.tan(0.5 * self.cone_rad),
                self.long_margin_m,
                self.occlusion_tol_m,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True, slots=True)
class BeamScores:
    """Per particle: Σ log p over the beams (and over the short ones alone), echoes explained by
    the map, short echoes, echoes read through the map, centre in a wall.

    An echo is explained when it ends within ``explained_m`` of a mapped surface; the score
    counts echoes only (after SONARNL's score, the fraction of sonar points on map lines):
    a missing echo agrees with too many wrong poses to tell anything. A short echo (something
    the map lacks, in a cone the map says is free up to it) neither agrees nor disagrees, so
    :meth:`agreement` leaves it out: a robot among unmapped pallets is not lost. An echo from
    well beyond the nearest mapped surface in its cone (``through``) contradicts the pose: an
    unmapped object can only shorten a reading, so from the right pose such echoes are rare
    artefacts (a corner between the rays, a grazing wall), while from a wrong pose the beams
    see through mapped walls.
    """

    log_likelihood: NDArray[np.float64]
    short_log_likelihood: NDArray[np.float64]
    explained: NDArray[np.int64]
    short: NDArray[np.int64]
    through: NDArray[np.int64]
    inside_obstacle: NDArray[np.bool_]
    beam_count: int
    echo_count: int

    def agreement(self, weights: NDArray[np.float64]) -> float:
        """The weighted share of the echoes that are not short which the map explains (0–1);
        ``nan`` when every echo is short or none came back."""
        judged = self.echo_count - self.short
        if not np.any(judged > 0):
            return math.nan
        share = np.where(judged > 0, self.explained / np.maximum(judged, 1), 0.0)
        w = np.where(judged > 0, weights, 0.0)
        return float(np.dot(w, share) / w.sum()) if w.sum() > 0 else math.nan

    def judged_beam_likelihood(self) -> NDArray[np.float64]:
        """Per particle, the geometric mean of the likelihoods of the beams that are not short
        (those the map can judge); of all beams where every one is short.

        Comparable however many beams echoed, and blind to unmapped obstacles: the recovery's
        average weight must not fall because the robot drives past a pallet.
        """
        judged = self.beam_count - self.short
        some = judged > 0
        per_beam = np.where(
            some,
            (self.log_likelihood - self.short_log_likelihood) / np.maximum(judged, 1),
            self.log_likelihood / max(self.beam_count, 1),
        )
        return np.asarray(np.exp(per_beam), dtype=np.float64)


@njit(cache=True, inline="always")
def _clearance(
    dist: NDArray[np.float32], ox: float, oy: float, res: float, x: float, y: float
) -> float:
    """Distance field at a world point; -1 off the map."""
    ix = int(math.floor((x - ox) / res))
    iy = int(math.floor((y - oy) / res))
    if ix < 0 or iy < 0 or iy >= dist.shape[0] or ix >= dist.shape[1]:
        return -1.0
    return dist[iy, ix]


@njit(cache=True)
def _cone_run(
    dist: NDArray[np.float32],
    ox: float,
    oy: float,
    res: float,
    x: float,
    y: float,
    ca: float,
    sa: float,
    tan_half: float,
    t_max: float,
) -> float:
    """How far a cone runs along its axis before a mapped surface enters it, at most ``t_max``.

    Cone marching on the distance field: at axis distance t the cone is t·tan(half) wide, so
    a surface nearer the axis point than that is inside it; otherwise the axis may advance by
    what keeps the whole cone clear. One walk per beam instead of one per ray. Leaving the
    map counts as running on (the map says nothing is there).
    """
    t = 0.0
    while t < t_max:
        d = _clearance(dist, ox, oy, res, x + t * ca, y + t * sa)
        if d < 0.0:
            return t_max
        # the field is measured between cell centres: a point may be up to a cell nearer
        gap = d - res - t * tan_half
        if gap <= 0.0:
            return t
        t += max(gap / (1.0 + tan_half), res)
    return t_max


@njit(cache=True)
def _ray_clear(
    dist: NDArray[np.float32],
    ox: float,
    oy: float,
    res: float,
    x: float,
    y: float,
    ca: float,
    sa: float,
    t_end: float,
) -> bool:
    """Whether the ray from (x, y) along (ca, sa) runs to ``t_end`` without entering a mapped
    cell (sphere tracing on the distance field; off the map counts as clear). Near a surface
    it steps half a cell, so it may clip a corner by less than a cell, or slip between the
    cells of a diagonal wall that touch only at their corners (the maps here draw walls
    4-connected; an image map may not).

    Not :func:`_cone_run` with no width: that stops within a cell of any surface, and a ray
    grazing a wall or passing a corner counted as blocked lost 4 of randomized missions 1-200
    (193 instead of 197)."""
    t = 0.0
    while t < t_end:
        d = _clearance(dist, ox, oy, res, x + t * ca, y + t * sa)
        if d < 0.0:
            return True
        if d < 0.5 * res:
            return False
        # the field is measured between cell centres: a cell's edge lies nearer than d
        t += max(d - res, 0.5 * res)
    return True


@njit(cache=True)
def _score_beams(
    dist: NDArray[np.float32],
    ox: float,
    oy: float,
    res: float,
    particles: NDArray[np.float64],
    beams: NDArray[np.float64],
    ray_dirs: NDArray[np.float64],
    p: NDArray[np.float64],
    log_lik: NDArray[np.float64],
    short_log_lik: NDArray[np.float64],
    explained: NDArray[np.int64],
    short: NDArray[np.int64],
    through: NDArray[np.int64],
    inside: NDArray[np.bool_],
) -> None:
    """Fill the per-particle outputs; ``ray_dirs[b, k]`` is ray k of beam b's unit
    direction in the robot frame (rotated per particle: no trigonometry in the loop)."""
    max_range, sigma, z_hit, z_short, z_rand, z_miss = p[0], p[1], p[2], p[3], p[4], p[5]
    ramp, short_margin, max_dist, explained_m, tan_half = p[6], p[7], p[8], p[9], p[10]
    long_margin, occlusion_tol = p[11], p[12]
    inv_2s2 = 0.5 / (sigma * sigma)
    n_rays = ray_dirs.shape[1]
    axis = n_rays // 2
    for i in range(particles.shape[0]):
        px, py = particles[i, 0], particles[i, 1]
        c, s = math.cos(particles[i, 2]), math.sin(particles[i, 2])
        inside[i] = _clearance(dist, ox, oy, res, px, py) < 0.5 * res  # in a wall or off the map
        total = 0.0
        short_total = 0.0
        count = 0
        shorts = 0
        longs = 0
        for b in range(beams.shape[0]):
            sx = px + c * beams[b, 0] - s * beams[b, 1]
            sy = py + s * beams[b, 0] + c * beams[b, 1]
            r = beams[b, 3]
            axc = c * ray_dirs[b, axis, 0] - s * ray_dirs[b, axis, 1]
            axs = s * ray_dirs[b, axis, 0] + c * ray_dirs[b, axis, 1]
            if r < max_range:
                # the ray whose end point lies nearest a mapped surface, among those that
                # reach it (only a ray that reaches its end point can have echoed there):
                # tried nearest first, so that one march usually settles it
                best = max_dist
                tried = 0  # bit k: ray k was blocked
                while True:
                    pick, pick_d, pick_ca, pick_sa = -1, max_dist, 0.0, 0.0
                    for k in range(n_rays):
                        if tried & (1 << k):
                            continue
                        ca = c * ray_dirs[b, k, 0] - s * ray_dirs[b, k, 1]
                        sa = s * ray_dirs[b, k, 0] + c * ray_dirs[b, k, 1]
                        d = _clearance(dist, ox, oy, res, sx + r * ca, sy + r * sa)
                        if d >= 0.0 and d < pick_d:
                            pick, pick_d, pick_ca, pick_sa = k, d, ca, sa
                    if pick < 0:
                        break
                    if _ray_clear(dist, ox, oy, res, sx, sy, pick_ca, pick_sa, r - occlusion_tol):
                        best = pick_d
                        break
                    tried |= 1 << pick
                lik = z_hit * math.exp(-best * best * inv_2s2) + z_rand
                if best <= explained_m:
                    count += 1
                else:
                    # short: the cone runs free to well past the reading
                    reach = r + short_margin
                    run = _cone_run(dist, ox, oy, res, sx, sy, axc, axs, tan_half, reach)
                    if run >= reach:
                        lik += z_short
                        shorts += 1
                        short_total += math.log(lik)
                    elif run < r - long_margin:
                        longs += 1  # the echo came from beyond a mapped surface
            else:
                nearest = _cone_run(dist, ox, oy, res, sx, sy, axc, axs, tan_half, max_range)
                fade = 1.0 if ramp <= 0.0 else (nearest - (max_range - ramp)) / ramp
                fade = min(1.0, max(0.0, fade))
                lik = z_miss + (1.0 - z_miss) * fade
            total += math.log(lik)
        log_lik[i] = total
        short_log_lik[i] = short_total
        explained[i] = count
        short[i] = shorts
        through[i] = longs


class SonarLikelihoodField:
    """The sonar model bound to one map: the distance field is computed here, once.

    Args:
        grid: the map the robot localizes on (unknown cells count as surfaces).
        options: the mixture and beam geometry.
    """

    def __init__(self, grid: OccupancyGrid, options: SonarModelOptions | None = None) -> None:
        self.grid = grid
        self.options = options or SonarModelOptions()
        o = self.options
        field = grid.distance_to_obstacle_m()
        self._dist = np.ascontiguousarray(np.minimum(field, 1e6), dtype=np.float32)
        half = 0.5 * o.cone_rad
        self._offsets = (
            np.linspace(-half, half, o.rays_per_cone) if o.rays_per_cone > 1 else np.zeros(1)
        )
        self._params = o.params()

    def score(self, particles: NDArray[np.float64], beams: NDArray[np.float64]) -> BeamScores:
        """Score every particle against the beams.

        Args:
            particles: (N, 3) map poses (x m, y m, θ rad).
            beams: (B, 4) rows of (x m, y m, heading rad) of the transducer in the robot
                frame at the particle's time, and its range (m; ``inf`` = no echo).
        """
        parts = np.ascontiguousarray(particles, dtype=np.float64).reshape(-1, 3)
        bm = np.ascontiguousarray(beams, dtype=np.float64).reshape(-1, 4)
        if np.isnan(bm).any():
            raise ValueError("sonar ranges must be numbers (inf for no echo), not NaN")
        n = parts.shape[0]
        log_lik = np.zeros(n)
        short_log_lik = np.zeros(n)
        explained = np.zeros(n, dtype=np.int64)
        short = np.zeros(n, dtype=np.int64)
        through = np.zeros(n, dtype=np.int64)
        inside = np.zeros(n, dtype=np.bool_)
        ox, oy = self.grid.origin_xy
        _score_beams(
            self._dist,
            float(ox),
            float(oy),
            float(self.grid.resolution_m),
            parts,
            bm,
            self._ray_dirs(bm),
            self._params,
            log_lik,
            short_log_lik,
            explained,
            short,
            through,
            inside,
        )
        echoes = int(np.count_nonzero(bm[:, 3] < self.options.max_range_m))
        return BeamScores(
            log_lik,
            short_log_lik,
            explained,
            short,
            through,
            inside,
            int(bm.shape[0]),
            echoes,
        )

    def _ray_dirs(self, beams: NDArray[np.float64]) -> NDArray[np.float64]:
        """(B, K, 2) unit directions of each beam's rays in the robot frame."""
        angles = beams[:, 2:3] + self._offsets[None, :]
        return np.ascontiguousarray(np.stack([np.cos(angles), np.sin(angles)], axis=-1))


def beams_from_ranges(
    sonar_poses: tuple[tuple[float, float, float], ...] | NDArray[np.float64],
    ranges_m: tuple[float, ...] | NDArray[np.float64],
) -> NDArray[np.float64]:
    """(B, 4) beams from the transducers' robot-frame poses and one reading each."""
    poses = np.asarray(sonar_poses, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(ranges_m, dtype=np.float64).ravel()
    if r.shape[0] != poses.shape[0]:
        raise ValueError(
            f"{r.shape[0]} sonar ranges for {poses.shape[0]} sonars: the observation's "
            "sonar_ranges_m must hold one reading per sonar of the robot model"
        )
    return np.column_stack([poses, r])
