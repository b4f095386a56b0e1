"""The one offline episode loop: a navigator drives a simulated robot through a true world.

Used by every offline runner (``carga mission``, ``bench missions``, ``bench barn``,
``bench shift``, ``experiment courtyard``). One episode is one robot and one continuous drive
through one or more goals: the odometry is never reset between goals, and each goal after the
first is planned from where the navigator believes the robot is. The navigator sees only what
a real robot reports (the odometric pose and sonar ranges, located by its localizer); the loop
alone reads the simulator's true pose, to record it and to judge each goal on it
(:mod:`core.scenarios.judge`).

The simulator starts its odometry at the start pose, so the odometric frame is the map frame
at the start: the default localizer (dead reckoning with the identity frame) hands the
navigator the odometric pose itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import CargaError
from core.geometry import Pose
from core.localization.base import LocalizationStatus, Localizer
from core.maps.grid import OccupancyGrid
from core.maps.world import World
from core.messages import DriveCommand, Observation
from core.nav.navigator import Navigator, NavigatorConfig
from core.robot import P3DX, RobotModel
from core.scenarios.judge import StationTolerance, Verdict, json_number, judge, true_errors
from core.sim.plant import PlantOptions
from core.sim.robot import MapWorld, SimulatedRobot
from core.sim.sonar import SonarOptions

ACTIVE: frozenset[str] = frozenset({"planning", "moving"})
#: A goal's default time limit: this many times the longer of its first plan's duration and
#: the duration of the plan made on the true floor (the way a robot that knew the unmapped
#: obstacles would take), plus a minute. BARN scores a run against the optimal time on the
#: true world in the same way (Perille et al., 2020); the first plan alone would judge a
#: mission whose corridor an unmapped box blocks by a route that does not exist.
TIME_LIMIT_FACTOR = 3.0
TIME_LIMIT_EXTRA_S = 60.0


@dataclass(frozen=True)
class StepView:
    """What an observer sees after each simulated cycle.

    Args:
        t_s: robot time.
        leg: index of the current goal.
        goal: the current goal.
        true_pose: where the robot really is.
        report: the robot's odometric report of this cycle.
        estimate_pose: where the navigator's localizer puts the robot.
        status: the localizer's status.
        robot: the simulated robot (an observer may act on it, e.g. kidnap it).
        navigator: the navigator (read it; do not drive it).
    """

    t_s: float
    leg: int
    goal: Pose
    true_pose: Pose
    report: Observation
    estimate_pose: Pose
    status: LocalizationStatus
    robot: SimulatedRobot
    navigator: Navigator


@dataclass(frozen=True)
class Stop:
    """An observer ends the episode here; the current goal is judged ``reached`` or not."""

    reached: bool
    reason: str


Observer = Callable[[StepView], "Stop | None"]
#: Per-goal true world: ``(leg index, true pose at the leg's start, goal) -> obstacles``.
LegWorld = Callable[[int, Pose, Pose], "World | None"]


@dataclass(frozen=True)
class EpisodeSetup:
    """Everything an episode is made of, apart from the localizer and the observer.

    Args:
        grid: the navigation map.
        start: the robot's true and odometric pose at the start.
        goals: the goals, driven in order (one for a mission); ``theta`` NaN: any heading.
        config: the navigator's settings.
        world: obstacles the map lacks (the true floor is ``true_grid`` plus these).
        true_grid: the true floor when it is not the map (e.g. BARN mapless); default ``grid``.
        leg_world: when set, the obstacles of each goal replace ``world`` (see :data:`LegWorld`).
        model: the robot.
        plant: the drive plant's options (``None``: the ideal plant).
        sonar: sonar ring options (``None``: the front ring).
        seed: seeds the plant and the sonars.
        time_limit_s: per goal, from its start (``None``: 3 × the longer of its first plan's
            duration and the true floor's plan's, + 60 s; see :func:`true_floor_duration_s`).
        tolerance: the station tolerance the goals are judged with.
        record_hits: keep the sonar echoes (for plots; long shifts leave them out).
    """

    grid: OccupancyGrid
    start: Pose
    goals: tuple[Pose, ...]
    config: NavigatorConfig | None = None
    world: World | None = None
    true_grid: OccupancyGrid | None = None
    leg_world: LegWorld | None = None
    model: RobotModel = P3DX
    plant: PlantOptions | None = None
    sonar: SonarOptions | None = None
    seed: int = 0
    time_limit_s: float | None = None
    tolerance: StationTolerance = field(default_factory=StationTolerance)
    record_hits: bool = True


@dataclass(frozen=True)
class LegResult:
    """One goal of an episode, judged on the truth.

    Args:
        goal: the goal.
        verdict: reached on the truth, why not, true distance and heading error.
        nav_status: what the navigator said at the end (``arrived``, ``failed``, ...).
        t_start_s, t_end_s: robot time at the goal's start and end.
        planned_length_m: length of the goal's first plan (0 if planning failed).
        replans: the navigator's replans for this goal.
        max_track_error_m: largest reference-to-estimate distance while moving.
        localization_error_m: estimate to true position at the end.
        time_limit_s: the goal's time limit (NaN when its first plan failed).
    """

    goal: Pose
    verdict: Verdict
    nav_status: str
    t_start_s: float
    t_end_s: float
    planned_length_m: float
    replans: int
    max_track_error_m: float
    localization_error_m: float
    time_limit_s: float = math.nan


@dataclass(frozen=True)
class EpisodeResult:
    """The whole drive: per-goal results and per-cycle traces.

    Args:
        legs: one per goal tried.
        t_s: (n,) robot time per cycle.
        true_path, odom_path, est_path: (n, 3) true, odometric and localized poses.
        speed_mps: (n,) reported forward speed.
        status: localizer status per cycle.
        collisions: distinct contacts with the true world.
        min_clearance_m: closest the footprint came to a true obstacle.
        plans: every path the navigator followed, first one first.
        sonar_hits: (m, 2) world points of the echoes (empty unless recorded).
        events: (t_s, kind, detail) of every navigator event.
        marked: the obstacle layer's cells at the end.
        stop: the observer's stop, if it ended the episode.
        contacts: (robot time, true pose) where each of the ``collisions`` began.
    """

    legs: tuple[LegResult, ...]
    t_s: NDArray[np.float64] = field(repr=False)
    true_path: NDArray[np.float64] = field(repr=False)
    odom_path: NDArray[np.float64] = field(repr=False)
    est_path: NDArray[np.float64] = field(repr=False)
    speed_mps: NDArray[np.float64] = field(repr=False)
    status: tuple[str, ...] = field(repr=False)
    collisions: int
    min_clearance_m: float
    plans: list[NDArray[np.float64]] = field(repr=False)
    sonar_hits: NDArray[np.float64] = field(repr=False)
    events: list[tuple[float, str, str]]
    marked: NDArray[np.bool_] | None = field(repr=False)
    stop: Stop | None = None
    contacts: tuple[tuple[float, Pose], ...] = ()

    @property
    def distance_m(self) -> NDArray[np.float64]:
        """(n,) distance the robot really drove up to each cycle."""
        d = np.hypot(np.diff(self.true_path[:, 0]), np.diff(self.true_path[:, 1]))
        return np.concatenate([[0.0], np.cumsum(d)])

    @property
    def localization_error_m(self) -> NDArray[np.float64]:
        """(n,) estimate to true position per cycle."""
        d = self.est_path[:, :2] - self.true_path[:, :2]
        return np.asarray(np.hypot(d[:, 0], d[:, 1]), dtype=np.float64)

    def sampled_localization_error_m(self, every_s: float = 1.0) -> NDArray[np.float64]:
        """The localization error sampled once every ``every_s`` of robot time."""
        if len(self.t_s) == 0:
            return np.zeros(0)
        slot = np.floor(self.t_s / every_s + 1e-9)
        first = np.concatenate([[True], np.diff(slot) > 0])
        return self.localization_error_m[first]


def navigator_goal(goal: Pose) -> Pose:
    """The goal handed to the navigator: as given; a free heading (NaN) stays free (the
    navigator then arrives on position alone, and the judge ignores the heading too)."""
    return goal


def default_time_limit_s(reference_duration_s: float | None) -> float:
    """3 × the reference duration plus a minute (as if it were a minute long without one)."""
    return TIME_LIMIT_FACTOR * (reference_duration_s or 60.0) + TIME_LIMIT_EXTRA_S


def true_floor_duration_s(
    floor: OccupancyGrid,
    model: RobotModel,
    config: NavigatorConfig | None,
    start: Pose,
    goal: Pose,
) -> float | None:
    """The duration of the trajectory a navigator with the same settings would follow from the
    true ``start`` to ``goal`` on the true ``floor`` (every obstacle mapped); ``None`` when no
    way is left there (the limit then falls back to the first plan)."""
    oracle = Navigator(floor, model, config)
    try:
        oracle.go_to(start, navigator_goal(goal))
    except CargaError:
        return None
    return oracle.reference.duration_s if oracle.reference else None


def run_episode(
    setup: EpisodeSetup, localizer: Localizer | None = None, observer: Observer | None = None
) -> EpisodeResult:
    """Drive the setup's goals in order and judge each on the truth.

    Args:
        setup: map, truth, robot, plant, navigator settings, start and goals.
        localizer: the navigator's pose source (``None``: dead reckoning, identity frame).
        observer: called after every cycle; returning a :class:`Stop` ends the episode.
    """
    return _Episode(setup, localizer, observer).run()


class _Episode:
    """The state of one run of :func:`run_episode`."""

    def __init__(
        self, setup: EpisodeSetup, localizer: Localizer | None, observer: Observer | None
    ) -> None:
        self.setup = setup
        self.truth_grid = setup.true_grid or setup.grid
        self.world = setup.world
        self.robot = SimulatedRobot(
            MapWorld(self.truth_grid, setup.world), start=setup.start, model=setup.model,
            plant=setup.plant, sonar=setup.sonar, seed=setup.seed,
        )  # fmt: skip
        self.nav = Navigator(setup.grid, setup.model, setup.config, localizer=localizer)
        self.observer = observer
        self.wall_distance = self.truth_grid.distance_to_obstacle_m()
        self.obs: Observation | None = None
        self.legs: list[LegResult] = []
        self.stop: Stop | None = None
        self.rows: list[tuple[float, ...]] = []
        self.status: list[str] = []
        self.hits: list[tuple[float, float]] = []
        self.plans: list[NDArray[np.float64]] = []
        self.events: list[tuple[float, str, str]] = []
        self.min_clear = math.inf
        self._path_seen: NDArray[np.float64] | None = None

    def run(self) -> EpisodeResult:
        for k, goal in enumerate(self.setup.goals):
            self._leg(k, goal)
            if self.stop is not None:
                break
        return self._result()

    def _estimate(self) -> Pose:
        return self.nav.localizer.estimate.pose if self.obs is not None else self.setup.start

    def _leg(self, k: int, goal: Pose) -> None:
        """Plan to ``goal`` from the estimate, drive until done, judge on the truth."""
        start = self._estimate()
        t0 = self.obs.t_s if self.obs is not None else 0.0
        if self.setup.leg_world is not None:
            self.world = self.setup.leg_world(k, self.robot.true_pose, goal)
            self.robot.world = MapWorld(self.truth_grid, self.world)
        try:
            first = self.nav.go_to(start, navigator_goal(goal))
        except CargaError as err:
            self._finish(goal, t0, 0.0, 0.0, Verdict(False, str(err), *self._errors(goal)))
            return
        limit = self.setup.time_limit_s or default_time_limit_s(self._reference_s(goal))
        if self.obs is None:
            self.obs = self.robot.step(DriveCommand())
        max_err = self._drive(k, goal, t0 + limit, limit)
        if self.stop is not None:
            verdict = Verdict(self.stop.reached, self.stop.reason, *self._errors(goal))
        else:
            verdict = judge(goal, self.robot.true_pose, self.nav.status == "arrived",
                            self.nav.reason, self.setup.tolerance)  # fmt: skip
        self._finish(goal, t0, first.length_m, max_err, verdict, limit)

    def _reference_s(self, goal: Pose) -> float | None:
        """The longer of the first plan's duration and the true floor's plan's."""
        first = self.nav.reference.duration_s if self.nav.reference else None
        floor = self.robot.world.blocking(0.0)  # the true floor the robot collides with
        s = self.setup
        true_s = true_floor_duration_s(floor, s.model, s.config, self.robot.true_pose, goal)
        known = [d for d in (first, true_s) if d is not None]
        return max(known) if known else None

    def _errors(self, goal: Pose) -> tuple[float, float]:
        return true_errors(goal, self.robot.true_pose)

    def _drive(self, k: int, goal: Pose, t_end_s: float, limit_s: float) -> float:
        """Step navigator and robot until the goal ends; the largest tracking error."""
        nav, robot = self.nav, self.robot
        assert self.obs is not None
        max_err = 0.0
        while nav.status in ACTIVE:
            if self.obs.t_s >= t_end_s:
                nav.fail(f"time limit of {limit_s:.0f} s reached")
                break
            if nav.path is not None and nav.path is not self._path_seen:
                self.plans.append(nav.path)
                self._path_seen = nav.path
            cmd = nav.step(self.obs)
            if nav.status == "moving":
                max_err = max(max_err, nav.state().error_m)
            self.obs = robot.step(cmd)
            nav.refine()
            self._record(self.obs)
            if self.observer is not None:
                view = StepView(
                    self.obs.t_s, k, goal, robot.true_pose, self.obs, self._estimate(),
                    nav.localizer.estimate.status, robot, nav,
                )  # fmt: skip
                self.stop = self.observer(view)
                if self.stop is not None:
                    break
        return max_err

    def _record(self, obs: Observation) -> None:
        """One cycle's truth, odometry, estimate, clearance and echoes."""
        p = self.robot.true_pose
        e = self.nav.localizer.estimate
        self.rows.append(
            (obs.t_s, p.x, p.y, p.theta, obs.pose.x, obs.pose.y, obs.pose.theta,
             e.pose.x, e.pose.y, e.pose.theta, obs.v_mps)
        )  # fmt: skip
        self.status.append(e.status)
        clear = clearance_m(self.truth_grid, self.wall_distance, self.world, obs.t_s, p,
                            self.setup.model)  # fmt: skip
        self.min_clear = min(self.min_clear, clear)
        if self.setup.record_hits:
            self.hits.extend(echo_points(self.robot, obs.sonar_ranges_m, p))

    def _finish(
        self,
        goal: Pose,
        t0: float,
        planned_m: float,
        max_err: float,
        verdict: Verdict,
        limit_s: float = math.nan,
    ) -> None:
        p, e = self.robot.true_pose, self._estimate()
        self.events.extend((ev.t_s, ev.kind, ev.detail) for ev in self.nav.drain_events())
        self.legs.append(
            LegResult(
                goal=goal,
                verdict=verdict,
                nav_status=self.nav.status,
                t_start_s=t0,
                t_end_s=self.obs.t_s if self.obs is not None else t0,
                planned_length_m=planned_m,
                replans=self.nav.replans,
                max_track_error_m=max_err,
                localization_error_m=math.hypot(e.x - p.x, e.y - p.y),
                time_limit_s=limit_s,
            )
        )

    def _result(self) -> EpisodeResult:
        s = self.setup.start
        rows = np.array(self.rows) if self.rows else np.array(
            [(0.0, s.x, s.y, s.theta, s.x, s.y, s.theta, s.x, s.y, s.theta, 0.0)]
        )  # fmt: skip
        return EpisodeResult(
            legs=tuple(self.legs),
            t_s=rows[:, 0],
            true_path=rows[:, 1:4],
            odom_path=rows[:, 4:7],
            est_path=rows[:, 7:10],
            speed_mps=rows[:, 10],
            status=tuple(self.status) if self.status else ("localized",),
            collisions=self.robot.collisions.count,
            min_clearance_m=self.min_clear,
            plans=self.plans,
            sonar_hits=np.array(self.hits) if self.hits else np.zeros((0, 2)),
            events=self.events,
            marked=self.nav.layer.marked(),
            stop=self.stop,
            contacts=tuple(
                zip(self.robot.collisions.times_s, self.robot.collisions.poses, strict=True)
            ),
        )


def clearance_m(
    grid: OccupancyGrid,
    wall_distance: NDArray[np.float64],
    world: World | None,
    t_s: float,
    pose: Pose,
    model: RobotModel,
) -> float:
    """Gap in metres between the footprint and the nearest true obstacle (walls or world)."""
    ix, iy = grid.world_to_cell(pose.x, pose.y)
    walls = float(wall_distance[iy, ix]) if grid.in_bounds(ix, iy) else 0.0
    walls -= 0.5 * grid.resolution_m  # centre-to-centre distance to the cell's near face
    nearest = walls
    if world is not None:
        for ob in world.obstacles:
            nearest = min(nearest, ob.at(t_s).distance_to(pose.x, pose.y))
    return max(0.0, nearest - model.radius_m)


def echo_points(
    robot: SimulatedRobot, ranges_m: tuple[float, ...], pose: Pose
) -> list[tuple[float, float]]:
    """World points of this cycle's echoes (for plots)."""
    origins = robot.sonar.sensor_origins(pose)
    return [
        (ox + r * math.cos(th), oy + r * math.sin(th))
        for (ox, oy, th), r in zip(origins, ranges_m, strict=False)
        if math.isfinite(r)
    ]


def leg_summary(leg: LegResult) -> dict[str, Any]:
    """The truth fields every runner's JSON carries for a goal."""
    return {
        "true_error_m": json_number(leg.verdict.error_xy_m),
        "true_heading_error_rad": json_number(leg.verdict.error_theta_rad),
        "localization_error_m": json_number(leg.localization_error_m),
    }
