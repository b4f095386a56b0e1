"""The navigation pipeline: map + goal → plan → reference → controller + avoidance → command.

One synchronous :meth:`Navigator.step` per robot cycle, the same object offline (CLI
missions, benchmarks, tests) and live (the server's runtime). Goal checking, progress
checking and replanning live here, apart from the controllers.

Two ways to follow a reference:

* a goal on a map: the planned path is time-parameterized and tracked; the reference clock
  is *governed*: it advances only as fast as the collision monitor lets the robot go and
  waits while the robot lags far behind, so a slowed robot is not dragged toward a point
  that ran ahead;
* a formula trajectory (the thesis' shapes), anchored at the robot's pose: tracked on its
  own clock, as in the thesis' experiments.

Replanning: in ``inline`` mode :meth:`step` replans at once (offline runs); in ``deferred``
mode it stops the robot and leaves a :class:`ReplanRequest` in :attr:`Navigator.pending`,
which the caller plans in a worker thread and hands back to :meth:`Navigator.accept_plan`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from core.avoidance.costmap import CostmapOptions, ObstacleLayer, SpeedLimits, limit_speed
from core.avoidance.impedance import ImpedanceAvoidance, ImpedanceParams
from core.control.base import Controller
from core.control.mapping import velocity_to_body
from core.control.registry import make_controller
from core.errors import CargaError, PlanningError, StartOccupied
from core.geometry import Pose, rotate
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation, WheelCommand
from core.planning import PlanResult, plan
from core.robot import P3DX, RobotModel, wheels_to_body
from core.trajectory import Reference, ReferenceSample
from core.trajectory.anchored import AnchoredReference, RetimedReference
from core.trajectory.path import time_parameterize

Status = Literal["idle", "planning", "moving", "arrived", "failed", "cancelled"]
Avoidance = Literal["costmap", "impedance", "none"]
EventKind = Literal["planned", "replanned", "blocked", "arrived", "failed", "cancelled"]
ACTIVE: frozenset[str] = frozenset({"planning", "moving"})
#: The robot has arrived only once it is this slow (ARIA's "stopped" is 4 mm/s; we allow more).
ARRIVED_SPEED_MPS = 0.02
#: How long the robot stands still after a failed replan before it tries again.
REPLAN_WAIT_S = 2.0


@dataclass(frozen=True)
class NavigatorConfig:
    """How a mission is planned, tracked and watched.

    Args:
        planner: planner name (``core.planning.PLANNERS``).
        planner_options: extra planner options (``PlanOptions`` fields).
        controller: controller name (``core.control.registry.CONTROLLERS``).
        controller_params: controller parameter overrides.
        avoid: ``costmap`` (mark echoes, replan, slow down), ``impedance`` (the thesis'
            deflection), or ``none``.
        inflate_m: obstacle inflation for planning (robot radius plus a margin).
        max_speed_mps: speed cap of planned references.
        goal_tolerance_m: arrival radius around the goal.
        lag_hold_m: the reference clock waits while the robot is farther behind than this.
        progress_window_s: the distance to the goal must shrink within this time ...
        progress_min_m: ... by at least this much, or the navigator replans.
        max_replans: replans in a row without progress toward the goal before it fails.
        block_lookahead_m: how far ahead along the path echoes can block it.
        replan_margin_m: live echoes are grown by this much more for replanning than for the
            path check, so that a new path is not blocked again at once.
        settle_s: time allowed after the reference ends to come within the goal tolerance.
        replan: ``inline`` (plan inside ``step``) or ``deferred`` (leave a request).
        costmap: obstacle-layer options.
        speed_limits: collision-monitor zones.
        impedance: impedance-avoidance parameters.
    """

    planner: str = "hybrid_astar"
    planner_options: Mapping[str, Any] = field(default_factory=dict)
    controller: str = "kanayama-pred"
    controller_params: Mapping[str, Any] = field(default_factory=dict)
    avoid: Avoidance = "costmap"
    inflate_m: float = P3DX.radius_m + 0.05
    max_speed_mps: float = 0.5
    goal_tolerance_m: float = 0.15
    lag_hold_m: float = 0.35
    progress_window_s: float = 15.0
    progress_min_m: float = 0.15
    max_replans: int = 8
    block_lookahead_m: float = 2.0
    replan_margin_m: float = 0.10
    settle_s: float = 10.0
    replan: Literal["inline", "deferred"] = "inline"
    costmap: CostmapOptions = field(default_factory=CostmapOptions)
    speed_limits: SpeedLimits = field(default_factory=SpeedLimits)
    impedance: ImpedanceParams = field(default_factory=ImpedanceParams)

    def __post_init__(self) -> None:
        if self.avoid not in ("costmap", "impedance", "none"):
            raise ValueError(f"avoid must be costmap, impedance or none; got {self.avoid!r}")
        for name in ("inflate_m", "max_speed_mps", "goal_tolerance_m", "lag_hold_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number ≥ 0; got {value}")


@dataclass(frozen=True, slots=True)
class NavEvent:
    """Something the operator should hear about."""

    t_s: float
    kind: EventKind
    detail: str


@dataclass(frozen=True, slots=True)
class ReplanRequest:
    """A plan the navigator needs, to be computed off the control loop."""

    grid: OccupancyGrid
    start: Pose
    goal: Pose
    planner: str
    options: Mapping[str, Any]
    reason: str


@dataclass(frozen=True)
class NavState:
    """A snapshot of the navigator for telemetry and the API."""

    status: Status
    reason: str
    mode: Literal["none", "goal", "trajectory"]
    t_s: float
    ref_t_s: float
    pose: Pose | None
    goal: Pose | None
    reference: ReferenceSample | None
    error_m: float
    zone: str
    replans: int
    planner: str
    controller: str
    path: NDArray[np.float64] | None


def compute_plan(request: ReplanRequest) -> PlanResult:
    """Plan a request, easing the inflation if the robot itself stands inside it."""
    inflate = float(request.options.get("inflate_m", 0.0))
    options = dict(request.options)
    for margin in (inflate, max(0.0, inflate - 0.04), max(0.0, inflate - 0.08)):
        options["inflate_m"] = margin
        try:
            return plan(request.grid, request.start, request.goal, request.planner, **options)
        except StartOccupied:
            if margin == max(0.0, inflate - 0.08):
                raise
    raise AssertionError("unreachable")


class Navigator:
    """Drives one robot to goals on one map.

    Args:
        grid: the navigation map.
        model: the robot.
        config: default mission settings (each mission may override them).
        cycle_s: the control period.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        model: RobotModel = P3DX,
        config: NavigatorConfig | None = None,
        cycle_s: float = 0.1,
    ) -> None:
        self.grid = grid
        self.model = model
        self.defaults = config or NavigatorConfig()
        self.config = self.defaults
        self.cycle_s = cycle_s
        self.layer = ObstacleLayer(grid, self.defaults.costmap)
        # echoes this close to a mapped obstacle are that obstacle: the plan already keeps off it
        self._static_clear_m = grid.distance_to_obstacle_m()
        self.pending: ReplanRequest | None = None
        self._events: list[NavEvent] = []
        self._reset_mission("idle", "")

    # -- mission control -------------------------------------------------------------

    def _reset_mission(self, status: Status, reason: str) -> None:
        self.status: Status = status
        self.reason = reason
        self.mode: Literal["none", "goal", "trajectory"] = "none"
        self.goal: Pose | None = None
        self.reference: Reference | None = None
        self.path: NDArray[np.float64] | None = None
        self.controller: Controller | None = None
        self.ref_t = 0.0
        self.replans = 0
        self._stalled_replans = 0  # replans since the robot last got closer to the goal
        self.zone = "clear"
        self._path_index = 0
        self._last: Observation | None = None
        self._best_goal_dist = math.inf
        self._best_t = 0.0
        self._error = 0.0
        self._ref_done_t: float | None = None
        self._sample: ReferenceSample | None = None
        self._scale = 1.0
        self._hold_until = -math.inf

    def _event(self, kind: EventKind, detail: str) -> None:
        t = self._last.t_s if self._last else 0.0
        self._events.append(NavEvent(t, kind, detail))

    def drain_events(self) -> list[NavEvent]:
        """Events since the last call, oldest first."""
        out, self._events = self._events, []
        return out

    def _configure(self, overrides: Mapping[str, Any]) -> None:
        self.config = replace(self.defaults, **dict(overrides))
        self.layer = ObstacleLayer(self.grid, self.config.costmap)

    def plan_request(self, start: Pose, goal: Pose, reason: str = "goal") -> ReplanRequest:
        """What to plan to reach ``goal`` from ``start`` on the map plus the live echoes."""
        c = self.config
        grid = self.layer.combined(c.replan_margin_m) if c.avoid == "costmap" else self.grid
        options = {"inflate_m": c.inflate_m, **dict(c.planner_options)}
        return ReplanRequest(grid, start, goal, c.planner, options, reason)

    def go_to(self, start: Pose, goal: Pose, **overrides: Any) -> PlanResult:
        """Plan from ``start`` to ``goal`` now and start moving (raises a planning error)."""
        self.prepare(goal, **overrides)
        result = compute_plan(self.plan_request(start, goal))
        self.accept_plan(result, start)
        return result

    def prepare(self, goal: Pose, **overrides: Any) -> None:
        """Begin a goal mission in the ``planning`` state (the plan comes later)."""
        self._configure(overrides)
        self._reset_mission("planning", "")
        self.mode, self.goal = "goal", goal
        self.controller = make_controller(
            self.config.controller, self.model, self.cycle_s, self.config.controller_params
        )

    def accept_plan(self, result: PlanResult | CargaError, start: Pose) -> None:
        """Take a plan computed for the current mission (or the error that planning raised)."""
        self.pending = None
        if self.status not in ACTIVE or self.mode != "goal":
            return  # cancelled while planning
        if isinstance(result, CargaError):
            if self.reference is not None and isinstance(result, PlanningError):
                # a replan failed: stand still a while (the way may clear), then try again
                self._event("blocked", f"replanning failed: {result}")
                if self._stalled_replans >= self.config.max_replans:
                    self.fail(f"no way around the obstacle after {self.replans} replans: {result}")
                    return
                self.status = "moving"
                self._hold_until = (self._last.t_s if self._last else 0.0) + REPLAN_WAIT_S
                return
            self.fail(str(result))
            return
        first = self.reference is None
        poses = np.asarray(result.poses, dtype=np.float64).copy()
        if math.isfinite(start.theta) and abs(poses[0, 2] - start.theta) > 1e-6:
            # begin with the robot's own heading, so the reference turns it on the spot
            poses = np.vstack([[poses[0, 0], poses[0, 1], start.theta], poses])
        self.path = poses
        self.reference = time_parameterize(
            poses, self.model, max_speed_mps=self.config.max_speed_mps
        )
        self.status, self.ref_t, self._path_index, self._ref_done_t = "moving", 0.0, 0, None
        if self.controller is not None:
            self.controller.reset(start)
        self._best_t = self._last.t_s if self._last else 0.0
        kind: EventKind = "planned" if first else "replanned"
        self._event(
            kind, f"{result.planner}: {result.length_m:.2f} m in {result.time_s * 1000:.0f} ms"
        )

    def follow(self, reference: Reference, anchor: Pose, **overrides: Any) -> None:
        """Track a formula trajectory expressed in the frame of ``anchor`` (the robot's pose)."""
        self._configure(overrides)
        self._reset_mission("moving", "")
        self.mode = "trajectory"
        self.reference = AnchoredReference(reference, anchor)
        self.goal = self.reference.end_pose
        self.controller = make_controller(
            self.config.controller, self.model, self.cycle_s, self.config.controller_params
        )
        self.controller.reset(anchor)
        self._event("planned", f"trajectory of {reference.duration_s:.0f} s")

    def cancel(self, reason: str = "cancelled by the operator") -> None:
        """Stop the mission; the robot is commanded to rest."""
        if self.status in ACTIVE:
            self.status, self.reason, self.pending = "cancelled", reason, None
            self._event("cancelled", reason)

    def fail(self, reason: str) -> None:
        """End the mission as failed, with the reason."""
        self.status, self.reason, self.pending = "failed", reason, None
        self._event("failed", reason)

    # -- the cycle --------------------------------------------------------------------

    def step(self, obs: Observation) -> DriveCommand:
        """The command for this cycle, given the robot's latest report."""
        dt = self.cycle_s if self._last is None else max(0.0, obs.t_s - self._last.t_s)
        self._last = obs
        c = self.config
        if c.avoid == "costmap" and obs.sonar_ranges_m:
            self.layer.update(obs.t_s, obs.pose, obs.sonar_ranges_m, self.model.front_sonar_poses)
        if self.status != "moving" or self.reference is None or self.controller is None:
            self.zone = "clear"
            return DriveCommand()
        if obs.t_s < self._hold_until:
            self.zone = "wait"
            return DriveCommand()
        if self.mode == "goal":
            blocked = self._check_path(obs)
            if blocked:
                return self._replan(obs, blocked)
        sample = self.reference.sample(self.ref_t)
        self._sample = sample
        self._error = math.hypot(sample.x_m - obs.pose.x, sample.y_m - obs.pose.y)
        rate = self._clock_rate()
        ref = self.reference if rate == 1.0 else RetimedReference(self.reference, self.ref_t, rate)
        cmd = self._as_drive(self.controller.command(self.ref_t, obs, ref))
        cmd = self._avoid(cmd, obs)
        self._advance_clock(dt * rate)
        self._watch_progress(obs)
        return cmd if self.status == "moving" else DriveCommand()

    def _as_drive(self, cmd: DriveCommand | WheelCommand) -> DriveCommand:
        if isinstance(cmd, WheelCommand):
            return DriveCommand(*wheels_to_body(cmd.left_mps, cmd.right_mps, self.model.track_m))
        return cmd

    def _avoid(self, cmd: DriveCommand, obs: Observation) -> DriveCommand:
        c = self.config
        self._scale = 1.0
        ranges = obs.sonar_ranges_m
        if c.avoid == "none" or not ranges:
            self.zone = "clear"
            return cmd
        if c.avoid == "impedance":
            dev = ImpedanceAvoidance(c.impedance).deviation(ranges)
            self.zone = "deflect" if dev.active else "clear"
            if not dev.active:
                return cmd
            vx, vy = rotate(
                cmd.v_mps * math.cos(obs.pose.theta),
                cmd.v_mps * math.sin(obs.pose.theta),
                dev.phi_rad,
            )
            v, w = velocity_to_body(dev.beta * vx, dev.beta * vy, obs.pose.theta, 2.0, "sound")
            return DriveCommand(v, w)
        limited = limit_speed(cmd, ranges, self.model.front_sonar_poses, c.speed_limits)
        self.zone, self._scale = limited.zone, limited.scale
        return limited.command

    def _clock_rate(self) -> float:
        """How fast the reference clock runs this cycle (1 = real time, 0 = held).

        On a planned path it follows the collision monitor's speed factor and slows to a
        stop as the robot falls behind by ``lag_hold_m``; the controller is handed the
        reference replayed at that rate, so it is never asked to chase a point that moves
        with full feed-forward while standing still. Formula trajectories (and the impedance
        method, which relies on the reference running on, as in the thesis) keep real time.
        """
        if self.mode != "goal" or self.config.avoid == "impedance":
            return 1.0
        hold = self.config.lag_hold_m
        lag = min(1.0, max(0.0, (hold - self._error) / (0.5 * hold))) if hold > 0 else 1.0
        return lag * self._scale

    def _advance_clock(self, dt: float) -> None:
        assert self.reference is not None
        self.ref_t += dt
        if self.ref_t >= self.reference.duration_s and self._ref_done_t is None and self._last:
            self._ref_done_t = self._last.t_s

    def _watch_progress(self, obs: Observation) -> None:
        assert self.goal is not None and self.reference is not None
        c = self.config
        dist = math.hypot(self.goal.x - obs.pose.x, self.goal.y - obs.pose.y)
        done = self._ref_done_t is not None
        if done and dist <= c.goal_tolerance_m and abs(obs.v_mps) < ARRIVED_SPEED_MPS:
            self.status, self.reason = "arrived", ""
            self._event("arrived", f"{dist:.3f} m from the goal")
            return
        if done and self._ref_done_t is not None and obs.t_s - self._ref_done_t > c.settle_s:
            if self.mode == "trajectory":
                self.status, self.reason = "arrived", f"trajectory ended {dist:.2f} m from its end"
                self._event("arrived", self.reason)
                return
            self._replan(obs, f"ended {dist:.2f} m from the goal")
            return
        if dist < self._best_goal_dist - c.progress_min_m:
            self._best_goal_dist, self._best_t = dist, obs.t_s
            self._stalled_replans = 0
        elif self.mode == "goal" and obs.t_s - self._best_t > c.progress_window_s:
            self._replan(obs, f"no progress for {c.progress_window_s:.0f} s")

    def _check_path(self, obs: Observation) -> str:
        """A reason when live echoes block the path just ahead, else ''."""
        if self.config.avoid != "costmap" or self.path is None:
            return ""
        marked = self.layer.marked() & (
            self._static_clear_m > self.config.costmap.mark_radius_m + 2 * self.grid.resolution_m
        )
        if not marked.any():
            return ""
        p = self.path
        window = p[self._path_index : self._path_index + 400]
        d = np.hypot(window[:, 0] - obs.pose.x, window[:, 1] - obs.pose.y)
        self._path_index += int(np.argmin(d))
        ahead = p[self._path_index :]
        along = np.concatenate(
            [[0.0], np.cumsum(np.hypot(np.diff(ahead[:, 0]), np.diff(ahead[:, 1])))]
        )
        ahead = ahead[along <= self.config.block_lookahead_m]
        g = self.grid
        iy, ix = np.nonzero(marked)
        cx = g.origin_xy[0] + (ix + 0.5) * g.resolution_m
        cy = g.origin_xy[1] + (iy + 0.5) * g.resolution_m
        near = np.hypot(cx - obs.pose.x, cy - obs.pose.y) < self.config.block_lookahead_m + 0.5
        if not near.any() or len(ahead) == 0:
            return ""
        cx, cy = cx[near], cy[near]
        gap = np.hypot(ahead[:, 0:1] - cx[None, :], ahead[:, 1:2] - cy[None, :]).min()
        clearance = self.model.radius_m + 0.5 * g.resolution_m
        return f"an obstacle {gap:.2f} m from the path" if gap < clearance else ""

    def _replan(self, obs: Observation, reason: str) -> DriveCommand:
        assert self.goal is not None
        if self._stalled_replans >= self.config.max_replans:
            self.fail(f"gave up after {self._stalled_replans} replans without progress: {reason}")
            return DriveCommand()
        self.replans += 1
        self._stalled_replans += 1
        self._event("blocked", reason)
        request = self.plan_request(obs.pose, self.goal, reason)
        if self.config.replan == "deferred":
            self.pending = request
            self.status = "planning"
            return DriveCommand()
        try:
            result: PlanResult | CargaError = compute_plan(request)
        except CargaError as err:
            result = err
        self.accept_plan(result, obs.pose)
        return DriveCommand()

    # -- telemetry --------------------------------------------------------------------

    def state(self) -> NavState:
        """A snapshot for telemetry."""
        return NavState(
            status=self.status,
            reason=self.reason,
            mode=self.mode,
            t_s=self._last.t_s if self._last else 0.0,
            ref_t_s=self.ref_t,
            pose=self._last.pose if self._last else None,
            goal=self.goal,
            reference=self._sample,
            error_m=self._error,
            zone=self.zone,
            replans=self.replans,
            planner=self.config.planner,
            controller=self.config.controller,
            path=self.path,
        )
