"""A shift: N consecutive transport legs between a map's stations, one continuous drive.

One robot starts at the dock and drives pickup → drop-off → pickup … (stations drawn per
seed, never the one it stands at); the odometry is never reset between legs, so its drift
accumulates unless the localizer corrects it. Each leg's true world holds new unmapped
obstacles placed as in the randomized missions (:func:`core.scenarios.missions.place_unmapped`:
a blocker on the leg's A* route and a few strays, no walker). Each leg is judged on the true
pose (:mod:`core.scenarios.judge`).

The kidnap case carries the robot :data:`KIDNAP_DISTANCE_M` while it drives and measures how
long the localizer takes to notice (its status leaves ``localized``) and to recover (status
``localized`` again with the estimate within :data:`RELOCALIZED_M` of the truth), or when the
robot stopped.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import InvalidParameter
from core.geometry import Pose
from core.localization.registry import LocalizerName, make_localizer
from core.maps.grid import OccupancyGrid
from core.maps.stations import infer_kind
from core.maps.world import World
from core.robot import P3DX, RobotModel
from core.scenarios.episode import (
    EpisodeResult,
    EpisodeSetup,
    LegWorld,
    StepView,
    Stop,
    run_episode,
)
from core.scenarios.judge import error_summary
from core.scenarios.missions import place_unmapped
from core.sim.plant import PlantOptions
from core.sim.sonar import SonarOptions

#: How far the kidnap case carries the robot (issue 11).
KIDNAP_DISTANCE_M = 3.0
#: Relocalized: the estimate is back within this of the true position, status ``localized``.
RELOCALIZED_M = 0.3
#: Below this reported speed (m/s) a lost robot counts as stopped.
STOPPED_MPS = 0.02
#: The kidnap pose keeps this much clearance (m) beyond the footprint from the map's walls, and
#: from every true obstacle along the next 0.75 m of its heading: the robot is set down with
#: room to brake (its wheels keep turning; at 0.5 m/s it needs about 0.6 m to stop).
KIDNAP_CLEARANCE_M = 0.3
#: ... checked with the footprint at these distances (m) ahead along the heading.
KIDNAP_ROOM_AHEAD_M = (0.0, 0.25, 0.5, 0.75)


def shift_goals(grid: OccupancyGrid, legs: int, seed: int) -> tuple[Pose, tuple[str, ...]]:
    """The start (the dock) and ``legs`` station names, pickups and drop-offs in turn."""
    if legs < 1:
        raise InvalidParameter(f"a shift needs at least 1 leg; got {legs}")
    by_kind: dict[str, list[str]] = {}
    for name in sorted(grid.stations):
        by_kind.setdefault(infer_kind(name), []).append(name)
    if not by_kind.get("pickup") or not by_kind.get("dropoff"):
        raise InvalidParameter(
            f"map {grid.name!r} needs pickup_* and dropoff_* stations for a shift; it has "
            f"{', '.join(sorted(grid.stations)) or 'none'}"
        )
    home = (by_kind.get("dock") or by_kind.get("home") or by_kind["dropoff"])[0]
    rng = np.random.default_rng(seed)
    names: list[str] = []
    here = home
    for k in range(legs):
        choices = [n for n in by_kind["pickup" if k % 2 == 0 else "dropoff"] if n != here]
        here = choices[int(rng.integers(len(choices)))]
        names.append(here)
    return Pose(*grid.stations[home]), tuple(names)


def leg_obstacles(grid: OccupancyGrid, seed: int) -> LegWorld:
    """The per-leg true world of a shift: new unmapped obstacles for each leg."""

    def world(leg: int, start: Pose, goal: Pose) -> World:
        rng = np.random.default_rng([seed, leg])
        obstacles = place_unmapped(rng, grid, start, goal)
        return World(tuple(obstacles or ()), name=f"shift-{seed}-leg-{leg}")

    return world


@dataclass(frozen=True)
class KidnapReport:
    """What the kidnap case measured (times in s after the kidnap; None: never).

    Args:
        t_s: robot time of the kidnap.
        moved_m: how far the robot was carried.
        detected_after_s: until the localizer's status left ``localized``.
        relocalized_after_s: until ``localized`` again within :data:`RELOCALIZED_M`.
        stopped_after_s: until the robot stood still while not localized.
    """

    t_s: float
    moved_m: float
    detected_after_s: float | None
    relocalized_after_s: float | None
    stopped_after_s: float | None

    def summary(self) -> dict[str, Any]:
        """The JSON fields."""

        def r(v: float | None) -> float | None:
            return None if v is None else round(v, 2)

        return {
            "t_s": round(self.t_s, 2),
            "moved_m": round(self.moved_m, 3),
            "detected_after_s": r(self.detected_after_s),
            "relocalized_after_s": r(self.relocalized_after_s),
            "stopped_after_s": r(self.stopped_after_s),
        }


@dataclass(frozen=True)
class ShiftResult:
    """A shift's legs (station names beside the episode's legs) and its traces."""

    stations: tuple[str, ...]
    episode: EpisodeResult
    kidnap: KidnapReport | None = None

    def _contact(self, t_s: float, pose: Pose) -> dict[str, Any]:
        """A contact as the JSON names it: the leg under way then, its goal, time and place."""
        leg = next(
            (k for k, g in enumerate(self.episode.legs) if g.t_start_s <= t_s <= g.t_end_s), None
        )
        goal = self.stations[leg] if leg is not None and leg < len(self.stations) else None
        return {"leg": leg, "goal": goal, "t_s": round(t_s, 1),
                "x_m": round(pose.x, 2), "y_m": round(pose.y, 2)}  # fmt: skip

    def summary(self, wall_s: float) -> dict[str, Any]:
        """The JSON of ``carga bench shift`` (issue 11's keys, in its order)."""
        legs = self.episode.legs
        reached = sum(leg.verdict.reached for leg in legs)
        arrivals = [leg.verdict.error_xy_m for leg in legs if leg.nav_status == "arrived"]
        out: dict[str, Any] = {
            "legs": len(self.stations),
            "reached": reached,
            "success_rate": round(reached / len(self.stations), 4),
            "collisions": self.episode.collisions,
            "distance_m": round(float(self.episode.distance_m[-1]), 1),
            "true_error_m": error_summary(arrivals),
            "localization_error_m": error_summary(
                self.episode.sampled_localization_error_m(1.0).tolist()
            ),
            "failures": [
                {"leg": k, "goal": name, "reason": leg.verdict.reason}
                for k, (name, leg) in enumerate(zip(self.stations, legs, strict=False))
                if not leg.verdict.reached
            ],
            "wall_s": round(wall_s, 1),
            "collided": [self._contact(t_s, pose) for t_s, pose in self.episode.contacts],
        }
        if self.kidnap is not None:
            out["kidnap"] = self.kidnap.summary()
        return out


def run_shift(
    grid: OccupancyGrid,
    legs: int,
    seed: int = 1,
    localization: LocalizerName = "mcl",
    plant: PlantOptions | None = None,
    model: RobotModel = P3DX,
    kidnap_at_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ShiftResult:
    """Drive a shift of ``legs`` legs on ``grid`` with all 16 sonars.

    Args:
        grid: the map with its stations (the warehouse).
        legs: number of transport legs.
        seed: draws the stations, the obstacles, the plant's and sonars' noise, the filter.
        localization: the navigator's localizer (``mcl`` or ``odometry``).
        plant: the drive plant (``None``: ideal; the CLI passes ``uncalibrated``).
        model: the robot.
        kidnap_at_s: carry the robot :data:`KIDNAP_DISTANCE_M` at this robot time.
        progress: optional ``progress(leg_index, total)`` called as each leg starts.
    """
    start, names = shift_goals(grid, legs, seed)
    goals = tuple(Pose(*grid.stations[n]) for n in names)
    place = leg_obstacles(grid, seed)

    def world(leg: int, at: Pose, goal: Pose) -> World | None:
        if progress is not None:
            progress(leg, legs)
        return place(leg, at, goal)

    setup = EpisodeSetup(
        grid, start, goals, world=None, leg_world=world, model=model, plant=plant,
        sonar=SonarOptions(poses=model.sonar_poses), seed=seed, record_hits=False,
    )  # fmt: skip
    localizer = make_localizer(localization, grid, model, start, seed)
    kidnap = _Kidnapper(grid, kidnap_at_s) if kidnap_at_s is not None else None
    episode = run_episode(setup, localizer, kidnap)
    report = kidnap.report(episode) if kidnap is not None else None
    return ShiftResult(names, episode, report)


class _Kidnapper:
    """An episode observer that carries the robot away once, at ``at_s``."""

    def __init__(self, grid: OccupancyGrid, at_s: float) -> None:
        if not (math.isfinite(at_s) and at_s > 0):
            raise InvalidParameter(f"--kidnap-at-s must be a positive time in s; got {at_s}")
        self.grid, self.at_s = grid, at_s
        self.done_t: float | None = None
        self.moved_m = 0.0
        self._clear = grid.distance_to_obstacle_m()

    def __call__(self, view: StepView) -> Stop | None:
        if self.done_t is not None or view.t_s < self.at_s:
            return None
        p = view.true_pose
        for k in range(36):  # the first free spot, sideways first
            a = p.theta + math.pi / 2 + k * math.radians(10.0)
            q = Pose(p.x + KIDNAP_DISTANCE_M * math.cos(a),
                     p.y + KIDNAP_DISTANCE_M * math.sin(a), p.theta)  # fmt: skip
            ix, iy = self.grid.world_to_cell(q.x, q.y)
            if not self.grid.in_bounds(ix, iy):
                continue
            room = float(self._clear[iy, ix]) - view.robot.model.radius_m
            ahead = (q.compose(Pose(d, 0.0, 0.0)) for d in KIDNAP_ROOM_AHEAD_M)
            if room >= KIDNAP_CLEARANCE_M and not any(
                view.robot.in_collision(spot, view.t_s, KIDNAP_CLEARANCE_M) for spot in ahead
            ):
                view.robot.kidnap(q)
                self.done_t, self.moved_m = view.t_s, KIDNAP_DISTANCE_M
                return None
        return None

    def report(self, ep: EpisodeResult) -> KidnapReport:
        """Detection, relocalization and stop times from the episode's traces."""
        t0 = self.done_t
        if t0 is None:
            return KidnapReport(self.at_s, 0.0, None, None, None)
        t, err = ep.t_s, ep.localization_error_m
        after = np.nonzero(t > t0)[0]
        status = ep.status
        detected = next((int(i) for i in after if status[i] != "localized"), None)
        relocalized = stopped = None
        if detected is not None:
            later = after[after >= detected]
            relocalized = next(
                (int(i) for i in later if status[i] == "localized" and err[i] <= RELOCALIZED_M),
                None,
            )
            stopped = next(
                (int(i) for i in later
                 if status[i] != "localized" and abs(ep.speed_mps[i]) < STOPPED_MPS),
                None,
            )  # fmt: skip

        def dt(i: int | None) -> float | None:
            return None if i is None else float(t[i]) - t0

        return KidnapReport(t0, self.moved_m, dt(detected), dt(relocalized), dt(stopped))
