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

Replanning (costmap avoidance) keeps the robot moving: when echoes block the path within
``block_lookahead_m``, the new plan starts at a *junction* on the current path a stopping
distance ahead, and the stretch up to it is spliced in front, timed from the robot's current
speed. Only when the block is too near for that does the robot brake and replan from rest.
In ``inline`` mode :meth:`step` plans at once (offline runs); in ``deferred`` mode it leaves a
:class:`ReplanRequest` in :attr:`Navigator.pending` and drives on toward the junction (the
reference clock stops there) while the caller plans in a worker thread and hands the result
back to :meth:`Navigator.accept_plan`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from core.avoidance.costmap import ObstacleLayer
from core.avoidance.impedance import ImpedanceFilter
from core.avoidance.monitor import ApproachWatch, limit_speed
from core.avoidance.pathcheck import PathTracker
from core.control.base import Controller
from core.control.registry import make_controller
from core.errors import (
    CargaError,
    PlanningError,
    StartOccupied,
)
from core.geometry import Pose, wrap_angle
from core.localization.base import Localizer, OdometryLocalizer, PoseEstimate, PoseSpread
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation, WheelCommand
from core.nav.config import (
    Avoidance,
    EventKind,
    NavEvent,
    NavigatorConfig,
    NavState,
    ReplanRequest,
    Status,
)
from core.nav.guards import face_first, reverse_blocked, unexplained
from core.nav.paths import round_corners
from core.nav.planning import carve, compute_plan, planner_options
from core.nav.recovery import Trail
from core.nav.recovery import splice as spliced
from core.nav.replanning import Replanning, Splice
from core.planning import PlanResult
from core.robot import P3DX, RobotModel, saturate_body, wheels_to_body
from core.trajectory import Reference, ReferenceSample
from core.trajectory.anchored import AnchoredReference, RetimedReference
from core.trajectory.path import PathReference, time_parameterize

__all__ = [
    "Avoidance",
    "EventKind",
    "NavEvent",
    "NavState",
    "Navigator",
    "NavigatorConfig",
    "ReplanRequest",
    "Status",
    "carve",
    "compute_plan",
]

ACTIVE: frozenset[str] = frozenset({"planning", "moving"})
#: The robot has arrived only once it is this slow (ARIA's "stopped" is 4 mm/s; we allow more).
ARRIVED_SPEED_MPS = 0.02
#: How long the robot stands still after a failed replan before it tries again.
REPLAN_WAIT_S = 2.0
#: A robot at rest this long after its reference ended, outside the goal tolerance, replans.
SETTLED_S = 1.0
#: The last-resort plan shrinks the echoes by this (see compute_plan).
SHRINK_M = 0.1
#: The reference clock waits while the robot is this far (rad) off the reference's heading.
HEADING_HOLD_RAD = 0.8
#: Commands on a planned path keep within this factor of the mission's speed cap.
CATCH_UP = 1.25
#: Kanayama controllers in a mission correct as if the reference moved at least this fast.
KANAYAMA_GAIN_FLOOR_MPS = 0.15
#: Planned references use this part of the robot's acceleration limits.
LIMIT_FRACTION = 0.8
#: Planned references slow at steps of curvature so the turn rate's ramp lags by at most this.
HEADING_LAG_RAD = 0.1
#: Over this much reference time the clock slows to a stop at a deferred replan's junction.
JUNCTION_TAPER_S = 1.0


class Navigator(Replanning):
    """Drives one robot to goals on one map.

    Args:
        grid: the navigation map.
        model: the robot.
        config: default mission settings (each mission may override them).
        cycle_s: the control period.
        localizer: the pose source: it turns each odometric report into a map-frame one
            (``None``: dead reckoning from the map origin, the identity frame).
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        model: RobotModel = P3DX,
        config: NavigatorConfig | None = None,
        cycle_s: float = 0.1,
        localizer: Localizer | None = None,
    ) -> None:
        self.grid = grid
        self.model = model
        self.defaults = config or NavigatorConfig()
        self.config = self.defaults
        self.cycle_s = cycle_s
        self.layer = ObstacleLayer(grid, self.defaults.costmap)
        # references use a part of the robot's acceleration limits, leaving the controller
        # authority to catch up a lag (a robot that lags a reference decelerating at the
        # full limit cannot stop where the reference stops)
        self._planning_model = replace(
            model,
            accel_mps2=LIMIT_FRACTION * model.accel_mps2,
            rot_accel_radps2=LIMIT_FRACTION * model.rot_accel_radps2,
        )
        self.localizer: Localizer = localizer if localizer is not None else OdometryLocalizer()
        self._pending: ReplanRequest | None = None
        self._events: list[NavEvent] = []
        self._localization: PoseEstimate | None = None
        self._lost_since: float | None = None  # robot time the localizer became lost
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
        self._tracker: PathTracker | None = None
        self._splice: Splice | None = None
        self._braking = ""  # why the robot is braking for a replan from rest
        self._backing = ""  # why the robot is backing off along its trail before a replan
        self._trail = Trail()
        self._stop_since: float | None = None
        self._shrink_m = 0.0  # the echoes the current plan was made on were shrunk by this
        self._last: Observation | None = None
        self._best_goal_dist = math.inf
        self._best_t = 0.0
        self._best_along = 0.0
        self._error = 0.0
        self._ref_done_t: float | None = None
        self._moved_t = 0.0
        self._sample: ReferenceSample | None = None
        self._hold_until = -math.inf
        self._impedance = ImpedanceFilter(self.config.impedance)
        self._approach = ApproachWatch(self.config.speed_limits)
        self._ranges: tuple[float, ...] = ()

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

    def _new_controller(self, start: Pose) -> Controller:
        c = self.config
        params = dict(c.controller_params)
        if c.controller.startswith("kanayama") and "gain_speed_floor_mps" not in params:
            # the governed clock slows the reference to a crawl near obstacles, where
            # Kanayama's correction (∝ v_r) would die out: keep it at a walking pace
            params["gain_speed_floor_mps"] = KANAYAMA_GAIN_FLOOR_MPS
        ctrl = make_controller(c.controller, self.model, self.cycle_s, params)
        if c.avoid == "impedance" and hasattr(ctrl, "velocity_filter"):
            ctrl.velocity_filter = self._impedance.inertial  # eq. 52 on the PID's U
        ctrl.reset(start)
        return ctrl

    def plan_request(self, start: Pose, goal: Pose, reason: str = "goal") -> ReplanRequest:
        """What to plan to reach ``goal`` from ``start`` on the map plus the live echoes."""
        c = self.config
        costmap = c.avoid == "costmap"
        grid = self.layer.combined(c.replan_margin_m) if costmap else self.grid
        fallbacks = (self.layer.combined(), self.layer.combined(-SHRINK_M)) if costmap else ()
        options = planner_options(c)
        return ReplanRequest(
            grid, start, goal, c.planner, options, reason, c.clearance_m, fallbacks
        )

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
        self.controller = self._new_controller(Pose())

    @property
    def pending(self) -> ReplanRequest | None:
        """The plan the navigator waits for (deferred replanning), to be computed off the loop
        and handed back to :meth:`accept_plan`; ``None`` when it waits for none."""
        return self._pending

    def start_goal(self, goal: Pose, start: Pose, **overrides: Any) -> ReplanRequest:
        """Begin a goal mission whose first plan is made elsewhere (the server's worker).

        Returns the request to plan; hand the result (or the planning error) back to
        :meth:`accept_plan` with ``request.start``. It is also :attr:`pending` until then.
        """
        self.prepare(goal, **overrides)
        self._pending = self.plan_request(start, goal)
        return self._pending

    def accept_plan(self, result: PlanResult | CargaError, start: Pose) -> bool:
        """Take a plan computed for the current mission (or the error that planning raised).

        Returns whether it was taken: a plan for a request that a newer one (from another
        start, e.g. after a set pose) replaced is dropped, and the newer one stays pending.
        """
        if self._pending is not None and self._pending.start != start:
            return False
        self._pending = None
        self._take_plan(result, start)
        return True

    def _take_plan(self, result: PlanResult | CargaError, start: Pose) -> None:
        splice, self._splice = self._splice, None
        if self.status not in ACTIVE or self.mode != "goal":
            return  # cancelled while planning
        if isinstance(result, CargaError):
            if self.reference is not None and isinstance(result, StartOccupied) and self._last:
                if not self._backing and self._stalled_replans < self.config.max_replans:
                    self.status = "moving"
                    self._back_off(self._last, f"replanning failed: {result}")
                    if self._backing:
                        return
            if self.reference is not None and isinstance(result, PlanningError):
                # a replan failed: stand still a while (the way may clear), then try again
                self._event("blocked", f"replanning failed: {result}")
                if self._stalled_replans >= self.config.max_replans:
                    self._give_up(f"replanning failed: {result}")
                    return
                self.status = "moving"
                self._hold_until = (self._last.t_s if self._last else 0.0) + REPLAN_WAIT_S
                return
            self.fail(str(result))
            return
        first = self.reference is None
        poses = np.asarray(result.poses, dtype=np.float64).copy()
        if not result.curved:  # polylines (Hybrid A* and Dubins paths are curves already)
            poses = round_corners(poses)
        v0 = 0.0
        if splice is not None and splice.junction == start and self._tracker is not None:
            first_index = min(self._tracker.index, splice.index - 1)
            poses = spliced(self._tracker.points, first_index, splice.index, poses)
            v0 = max(0.0, self._last.v_mps if self._last else 0.0)
        # from rest, begin with the robot's own heading, so the reference turns it on the spot
        here = self._last.pose.theta if self._last else start.theta
        self.path = poses
        self.reference = time_parameterize(
            poses,
            self._planning_model,
            max_speed_mps=self._max_speed(),
            start_speed_mps=v0,
            max_heading_lag_rad=HEADING_LAG_RAD,
            start_heading_rad=here if v0 == 0.0 and math.isfinite(here) else None,
        )
        self._tracker = PathTracker(self.reference.points)
        # planned through shrunk echoes: check it against them too, or it is blocked at once
        self._shrink_m = SHRINK_M if result.stats.get("fallback") == 1 else 0.0
        self.status, self.ref_t, self._ref_done_t = "moving", 0.0, None
        self._braking, self._stop_since = "", None
        if self.controller is not None and v0 == 0.0:
            self.controller.reset(self._last.pose if self._last else start)
        self._best_t = self._last.t_s if self._last else 0.0
        self._best_along = 0.0
        kind: EventKind = "planned" if first else "replanned"
        self._event(
            kind, f"{result.planner}: {result.length_m:.2f} m in {result.time_s * 1000:.0f} ms"
        )

    def _cap_speed(self, cmd: DriveCommand) -> DriveCommand:
        """The robot, not only its reference, keeps to the mission's speed (with a margin to
        catch up): a PID far from its reference would otherwise ask for the robot's top speed."""
        cap = CATCH_UP * self._max_speed()
        if abs(cmd.v_mps) <= cap:
            return cmd
        k = cap / abs(cmd.v_mps)
        return DriveCommand(cmd.v_mps * k, cmd.omega_radps * k)

    def _max_speed(self) -> float:
        c = self.config
        if c.avoid == "impedance":
            return min(c.max_speed_mps, c.impedance_max_speed_mps)
        return c.max_speed_mps

    def follow(self, reference: Reference, anchor: Pose, **overrides: Any) -> None:
        """Track a formula trajectory expressed in the frame of ``anchor`` (the robot's pose)."""
        self._configure(overrides)
        self._reset_mission("moving", "")
        self.mode = "trajectory"
        self.reference = AnchoredReference(reference, anchor)
        self.goal = self.reference.end_pose
        self.controller = self._new_controller(anchor)
        self._event("planned", f"trajectory of {reference.duration_s:.0f} s")

    def cancel(self, reason: str = "cancelled by the operator") -> None:
        """Stop the mission; the robot is commanded to rest."""
        if self.status in ACTIVE:
            self.status, self.reason, self._pending = "cancelled", reason, None
            self._event("cancelled", reason)

    def fail(self, reason: str) -> None:
        """End the mission as failed, with the reason."""
        self.status, self.reason, self._pending = "failed", reason, None
        self._event("failed", reason)

    # -- the cycle --------------------------------------------------------------------

    def sonar_poses(self, count: int) -> Sequence[tuple[float, float, float]]:
        """The poses of ``count`` reported ranges: the whole ring (16) or the front ring."""
        if count == len(self.model.sonar_poses):
            return self.model.sonar_poses
        return self.model.front_sonar_poses[:count]

    @property
    def observation(self) -> Observation | None:
        """The latest report the navigator stepped on, its pose on the map."""
        return self._last

    def to_map(self, obs: Observation) -> Observation:
        """``obs`` (odometric) with its pose moved onto the map by the latest frame correction;
        the localizer is not updated (that is :meth:`step`'s)."""
        return replace(obs, pose=self.localizer.estimate.map_from_odom.compose(obs.pose))

    def set_pose(self, pose: Pose, spread: PoseSpread | None = None) -> None:
        """Tell the localizer where the robot is on the map (an operator's "set pose").

        A goal mission under way replans from the new pose; the controller is reset so that
        it does not chase the jump.
        """
        self.localizer.set_pose(pose, spread)
        estimate = self.localizer.estimate
        self._localization = estimate
        if self._last is not None:
            self._last = replace(self._last, pose=estimate.pose)
        self._trail = Trail()
        if self.controller is not None:
            self.controller.reset(estimate.pose)
        if self._lost_since is not None and estimate.status != "lost":
            self._found(estimate, "pose set by the operator")
        elif self.status in ACTIVE and self.mode == "goal":
            self._restart_from(estimate.pose, "pose set by the operator")

    def _restart_from(self, pose: Pose, reason: str) -> None:
        """Plan again from ``pose`` (the robot stands there after a jump of its estimate)."""
        assert self.goal is not None
        self._braking, self._splice, self._backing = "", None, ""
        self.replans += 1
        request = self.plan_request(pose, self.goal, reason)
        if self.config.replan == "deferred":
            self._pending, self.status = request, "planning"
            return
        try:
            result: PlanResult | CargaError = compute_plan(request)
        except CargaError as err:
            result = err
        self.accept_plan(result, pose)

    def _lost(self, estimate: PoseEstimate) -> None:
        """The localizer lost the robot: note when (the clock and progress checks wait)."""
        if self._lost_since is None:
            self._lost_since = estimate.t_s
            self._event("lost", f"localization lost (score {estimate.score:.2f}): robot stopped")

    def _found(self, estimate: PoseEstimate, how: str) -> None:
        """The robot is localized again: resume (a goal mission replans from the estimate)."""
        since, self._lost_since = self._lost_since, None
        waited = estimate.t_s - since if since is not None else 0.0
        self._event("relocalized", f"{how} after {waited:.1f} s lost")
        if self._ref_done_t is not None:
            self._ref_done_t += waited  # time spent lost does not count against settle_s
        self._best_t += waited
        self._moved_t += waited
        if self.controller is not None:
            self.controller.reset(estimate.pose)
        if self.status in ACTIVE and self.mode == "goal":
            self._restart_from(estimate.pose, how)

    def step(self, obs: Observation) -> DriveCommand:
        """The command for this cycle, given the robot's latest (odometric) report."""
        obs = self.localizer.locate(obs)
        estimate = self.localizer.estimate
        self._localization = estimate
        dt = self.cycle_s if self._last is None else max(0.0, obs.t_s - self._last.t_s)
        self._last = obs
        if estimate.status == "lost":
            self._lost(estimate)
            self.zone = "lost"
            return DriveCommand()
        if self._lost_since is not None:
            self._found(estimate, "localized again")
        c = self.config
        sonar = self.sonar_poses(len(obs.sonar_ranges_m))
        if c.avoid == "costmap" and obs.sonar_ranges_m:
            self.layer.update(obs.t_s, obs.pose, obs.sonar_ranges_m, sonar)
        if c.avoid == "impedance":
            self._impedance.update(self._unexplained(obs, sonar))
        if self.status != "moving" or self.reference is None or self.controller is None:
            self.zone = "clear"
            return DriveCommand()
        if obs.t_s < self._hold_until:
            self.zone = "wait"
            return DriveCommand()
        if self._tracker is not None:
            self._tracker.update(obs.pose.x, obs.pose.y)
        self._trail.record(obs.pose)
        if self._backing:
            if self._backed_off(obs):
                return self._replan(obs, self._backing)
        elif self.mode == "goal" and c.avoid == "costmap" and self._pending is None:
            replanned = self._check_path(obs)
            if replanned is not None:
                return replanned
        sample = self.reference.sample(self.ref_t)
        self._sample = sample
        self._error = math.hypot(sample.x_m - obs.pose.x, sample.y_m - obs.pose.y)
        rate = self._clock_rate()
        blocked_ahead = False
        self._ranges = self._approach.update(
            obs.t_s, obs.sonar_ranges_m, sonar, obs.v_mps, obs.omega_radps
        )
        if self.mode == "goal" and c.avoid == "costmap" and obs.sonar_ranges_m:
            # the clock runs as fast as the monitor lets the *reference's* motion go, so the
            # rate does not feed back on the command it produces
            ahead = limit_speed(
                DriveCommand(sample.v_mps, sample.omega_radps),
                self._ranges, sonar, c.speed_limits, None, self._mapped(obs, sonar),
            )  # fmt: skip
            rate *= ahead.scale
            blocked_ahead = ahead.zone == "stop"
        ref = self.reference if rate == 1.0 else RetimedReference(self.reference, self.ref_t, rate)
        cmd = self._as_drive(self.controller.command(self.ref_t, obs, ref))
        if self.mode == "goal":
            cmd = self._cap_speed(cmd)
        cmd = self._avoid(cmd, obs, sonar)
        if blocked_ahead or self.zone == "stop":
            self._stop_since = obs.t_s if self._stop_since is None else self._stop_since
        else:
            self._stop_since = None
        self._advance_clock(dt * rate)
        self._watch_progress(obs)
        return cmd if self.status == "moving" else DriveCommand()

    def _as_drive(self, cmd: DriveCommand | WheelCommand) -> DriveCommand:
        if isinstance(cmd, WheelCommand):
            return DriveCommand(*wheels_to_body(cmd.left_mps, cmd.right_mps, self.model.track_m))
        return cmd

    def _avoid(
        self, cmd: DriveCommand, obs: Observation, sonar: Sequence[tuple[float, float, float]]
    ) -> DriveCommand:
        c = self.config
        ranges = self._ranges  # shortened for obstacles coming closer (see ApproachWatch)
        if c.avoid == "none" or not ranges:
            self.zone = "clear"
            return cmd
        if c.avoid == "impedance":
            dev = self._impedance.current
            self.zone = "deflect" if dev.active else "clear"
            if dev.active and not hasattr(self.controller, "velocity_filter"):
                v, w = self._impedance.body(cmd.v_mps, cmd.omega_radps)
                cmd = DriveCommand(*saturate_body(v, w, self.model))
            u = self._impedance.last
            if cmd.v_mps < 0 and u is not None and not any(p[0] < 0 for p in sonar):
                # the XY PID backs toward a target behind it; without rear sonars (and no
                # obstacle memory in this mode) it turns to face where it is told to go first
                cmd = face_first(u, obs.pose.theta)
            if c.impedance_guard:
                moving = (obs.v_mps, obs.omega_radps)
                mapped = self._mapped(obs, sonar)
                guarded = limit_speed(cmd, ranges, sonar, c.speed_limits, moving, mapped)
                if guarded.zone != "clear":
                    self.zone = guarded.zone
                return self._guard_reverse(guarded.command, obs, sonar)
            return cmd
        moving = (obs.v_mps, obs.omega_radps)
        limited = limit_speed(cmd, ranges, sonar, c.speed_limits, moving, self._mapped(obs, sonar))
        self.zone = limited.zone
        return self._guard_reverse(limited.command, obs, sonar)

    def _mapped(
        self, obs: Observation, sonar: Sequence[tuple[float, float, float]]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The map's predicted sonar ranges at the robot's pose (cached by the layer update)."""
        if self.config.avoid == "costmap" and self.layer.last_expected is not None:
            return self.layer.last_expected
        return self.layer.expected_ranges(obs.pose, sonar, 5.0)

    def _unexplained(
        self, obs: Observation, sonar: Sequence[tuple[float, float, float]]
    ) -> tuple[float, ...]:
        """The ranges with the echoes the map explains set to ``inf`` (``impedance_unmapped``)."""
        ranges = obs.sonar_ranges_m
        if not self.config.impedance_unmapped or not ranges:
            return ranges
        return unexplained(ranges, self._mapped(obs, sonar)[0], self.config.costmap.explain_tol_m)

    def _guard_reverse(
        self, cmd: DriveCommand, obs: Observation, sonar: Sequence[tuple[float, float, float]]
    ) -> DriveCommand:
        """Stop a reverse command whose arc meets the map or the echoes within its stopping
        distance, when no sonar looks backwards (the front ring alone cannot see there)."""
        if cmd.v_mps >= 0 or any(p[0] < 0 for p in sonar):
            return cmd
        reach = self.stopping_distance_m(-cmd.v_mps) + self.config.speed_limits.margin_m + 0.05
        grid = self.layer.combined() if self.config.avoid == "costmap" else self.grid
        if reverse_blocked(grid, obs.pose, cmd, reach, self.model.radius_m + 0.02):
            self.zone = "stop"
            return DriveCommand(0.0, cmd.omega_radps)
        return cmd

    def _clock_rate(self) -> float:
        """How fast the reference clock runs this cycle (1 = real time, 0 = held).

        On a planned path it slows to a stop as the robot falls behind by ``lag_hold_m`` (and
        :meth:`step` multiplies in the collision monitor's speed factor); the controller is
        handed the reference replayed at that rate, so it is never asked to chase a point that
        moves with full feed-forward while standing still. Formula trajectories keep real
        time. The impedance method relies on the reference running on past the obstacle, as
        in the thesis, so there the clock waits only once the reference leads the robot by
        ``impedance_lead_m`` of path.
        """
        if self.mode != "goal":
            return 1.0
        c = self.config
        tracker, ref = self._tracker, self.reference
        if c.avoid == "impedance":
            if (
                tracker is None
                or not isinstance(ref, PathReference)
                or math.isinf(c.impedance_lead_m)
            ):
                return 1.0
            k = min(int(np.searchsorted(ref.arrive, self.ref_t, side="right")), len(tracker.s) - 1)
            lead = float(tracker.s[k]) - tracker.progress_m
            return min(1.0, max(0.0, (c.impedance_lead_m + 0.5 - lead) / 0.5))
        hold = c.lag_hold_m
        lag = self._error
        if tracker is not None and isinstance(ref, PathReference):
            # how far behind along the path: a sideways error is the controller's to correct,
            # and it can only do that while the reference moves
            k = min(int(np.searchsorted(ref.arrive, self.ref_t, side="right")), len(tracker.s) - 1)
            lag = float(tracker.s[max(k - 1, 0)]) - tracker.progress_m
        rate = min(1.0, max(0.0, (hold - lag) / (0.5 * hold))) if hold > 0 else 1.0
        if self._sample is not None and self._last is not None:
            # a robot still turning to the reference's heading (a turn on the spot it lags)
            # must not be led off sideways by a reference that has driven on
            turn = abs(wrap_angle(self._sample.theta_rad - self._last.pose.theta))
            rate = min(rate, max(0.0, (HEADING_HOLD_RAD - turn) / (0.5 * HEADING_HOLD_RAD)))
        if self._splice is not None:  # a deferred replan: wait at its junction
            rate = min(rate, max(0.0, (self._splice.t_s - self.ref_t) / JUNCTION_TAPER_S))
        return rate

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
        if abs(obs.v_mps) > ARRIVED_SPEED_MPS or abs(obs.omega_radps) > 0.05:
            self._moved_t = obs.t_s
        settled = done and obs.t_s - max(self._moved_t, self._ref_done_t or 0.0) > SETTLED_S
        ended = self._ref_done_t
        timed_out = ended is not None and obs.t_s - ended > c.settle_s
        if (settled and self.mode == "goal") or timed_out:
            if self.mode == "trajectory":
                self.status, self.reason = "arrived", f"trajectory ended {dist:.2f} m from its end"
                self._event("arrived", self.reason)
                return
            self._replan(obs, f"ended {dist:.2f} m from the goal")
            return
        along = self._tracker.progress_m if self._tracker is not None else 0.0
        if dist < self._best_goal_dist - c.progress_min_m:
            self._best_goal_dist, self._best_t = dist, obs.t_s
            self._stalled_replans = 0
        elif along > self._best_along + c.progress_min_m:
            self._best_along, self._best_t = along, obs.t_s  # on a detour: moving is progress
        elif self.mode == "goal" and obs.t_s - self._best_t > c.progress_window_s:
            self._replan(obs, f"no progress for {c.progress_window_s:.0f} s")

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
            localization=self._localization,
        )
