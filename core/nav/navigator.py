"""The navigation pipeline: map + goal → plan → reference → controller + avoidance → command.

One synchronous :meth:`Navigator.step` per robot cycle, the same object offline (CLI
missions, benchmarks, tests) and live (the server's runtime), composed of parts behind small
seams (Nav2's ``nav2_core`` roles, without a plugin framework; :mod:`core.nav.parts` builds
them): the pose source (a :class:`~core.localization.base.Localizer`; lost: stop, turn once
on the spot, wait until localized, :mod:`core.nav.lost`), the tracking controller, the
avoidance strategy (:mod:`core.nav.avoidance`), the governed reference clock
(:mod:`core.nav.clock`), the goal and progress checkers and the arrival
(:mod:`core.nav.checkers`, :mod:`core.nav.arrival`), and the replanning policy
(:mod:`core.nav.replanning`). ``docs/architecture.md`` walks a goal through them.

In ``inline`` mode :meth:`step` plans at once (offline runs); in ``deferred`` mode it leaves a
:class:`ReplanRequest` in :attr:`Navigator.pending` and drives on while the caller plans in a
worker and hands the result back to :meth:`Navigator.accept_plan`; :meth:`Navigator.start_goal`
begins a goal that way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from core.errors import CargaError, PlanningError
from core.geometry import Pose
from core.localization.base import PoseEstimate, PoseSpread
from core.messages import DriveCommand, Observation
from core.nav.arrival import Arrival
from core.nav.config import (
    Avoidance,
    EventKind,
    NavEvent,
    NavigatorConfig,
    NavState,
    ReplanRequest,
    Status,
)
from core.nav.contact import Contact
from core.nav.guards import (
    ARC_STEP_M,
    SWEPT_TOLERANCE_M,
    arc_poses,
    sees_behind,
    stopping_distance_m,
)
from core.nav.lost import LostTurn
from core.nav.parts import ACTIVE, SHRINK_M, SHRUNK_FALLBACKS, NavigatorParts
from core.nav.paths import ClearTest, round_corners
from core.nav.planning import carve, compute_plan
from core.nav.recovery import Trail
from core.nav.recovery import splice as spliced
from core.nav.replanning import (
    BACK_OFF_M,
    BACK_OFF_SPEED_MPS,
    BACKING_JUMP_M,
    Action,
    BackOff,
    Brake,
    Replan,
    ReplanAhead,
)
from core.planning import PlanResult
from core.trajectory import Reference
from core.trajectory.anchored import AnchoredReference
from core.trajectory.path import PathReference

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

#: How long the robot stands still after a failed replan before it tries again.
REPLAN_WAIT_S = 2.0
#: Planned references slow at steps of curvature so the turn rate's ramp lags by at most this.
HEADING_LAG_RAD = 0.1
#: While the localizer's verdict is ``uncertain`` the robot keeps under this speed (m/s): a
#: doubtful pose is driven on, since stopping would not make it better (the filter needs
#: motion to update), but slowly, so that an error is met at walking pace with room to brake.
#: After a ``lost`` spell it is not (see :func:`core.nav.lost.may_resume`).
UNCERTAIN_SPEED_MPS = 0.25


class Navigator(NavigatorParts):
    """Drives one robot to goals on one map.

    Args:
        grid: the navigation map.
        model: the robot.
        config: default mission settings (each mission may override them).
        cycle_s: the control period.
        localizer: the pose source: it turns each odometric report into a map-frame one
            (``None``: dead reckoning from the map origin, the identity frame).
    """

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
        request = self._pending if self._pending is not None else self._request
        self._pending = None
        splice, self.replanning.splice = self.replanning.splice, None
        if self.status not in ACTIVE or self.mode != "goal":
            return True  # cancelled while planning
        if isinstance(result, CargaError):
            self._plan_failed(result)
            return True
        first = self.reference is None
        poses = np.asarray(result.poses, dtype=np.float64).copy()
        if not result.curved:  # polylines (Hybrid A* and Dubins paths are curves already)
            poses = round_corners(poses, keeps_clear=self._keeps_clear(request, result))
        v0 = 0.0
        tracker = self.follower.tracker
        if splice is not None and splice.junction == start and tracker is not None:
            first_index = min(tracker.index, splice.index - 1)
            poses = spliced(tracker.points, first_index, splice.index, poses)
            v0 = max(0.0, self._last.v_mps if self._last else 0.0)
        # from rest, begin with the robot's own heading, so the reference turns it on the spot
        here = self._last.pose.theta if self._last else start.theta
        self.follower.drive_along(
            poses,
            max_speed_mps=self.avoidance.max_speed_mps,
            start_speed_mps=v0,
            max_heading_lag_rad=HEADING_LAG_RAD,
            start_heading_rad=here if v0 == 0.0 and math.isfinite(here) else None,
        )
        # planned through shrunk echoes: check it against them too, or it is blocked at once
        self._shrink_m = SHRINK_M if result.stats.get("fallback") in SHRUNK_FALLBACKS else 0.0
        self.status = "moving"
        self.arrival = None
        self.replanning.braking = ""
        if self.controller is not None and v0 == 0.0:
            self.controller.reset(self._last.pose if self._last else start)
        self.progress.new_path(self._last.t_s if self._last else 0.0)
        kind: EventKind = "planned" if first else "replanned"
        self._event(
            kind, f"{result.planner}: {result.length_m:.2f} m in {result.time_s * 1000:.0f} ms"
        )
        return True

    def _keeps_clear(self, request: ReplanRequest | None, result: PlanResult) -> ClearTest | None:
        """The test a rounded sharp corner must pass: a disc of the planning inflation
        (``inflate_m``, the robot's radius and a margin) misses the grid the plan was made on
        (the map and the echoes of ``request``, or the fallback grid it names), so an arc keeps
        the clearance every plan keeps (not the extra ``clearance_m`` a roomier plan kept).
        ``None`` (sharp corners stay vertices) while a contact or a repeated hold is
        remembered: what the sonars missed may reach beyond the marked cells, and an arc cuts
        toward what the corner bends round."""
        if self.contacts.active(self.contacts.now_s):
            return None
        radius_m = self.config.inflate_m
        if request is not None:  # the inflation the plan was made with (an option may set it)
            radius_m = float(request.options.get("inflate_m", radius_m))
        grid = self.grid if request is None else request.grid
        fallback = result.stats.get("fallback")
        if request is not None and isinstance(fallback, int):
            grid = request.fallback_grids[fallback]

        def keeps_clear(x_m: float, y_m: float) -> bool:
            return not grid.collides_circle(x_m, y_m, radius_m)

        return keeps_clear

    def _plan_failed(self, error: CargaError) -> None:
        """A plan for the mission failed: back off, wait and retry, or fail the mission."""
        policy, driving = self.replanning, self.reference is not None
        if driving and self._last is not None and policy.backs_off_after(error):
            self.status = "moving"
            self._back_off(self._last, f"replanning failed: {error}")
            if policy.backing:
                return
        if driving and isinstance(error, PlanningError):
            # a replan failed: stand still a while (the way may clear), then try again
            self._event("blocked", f"replanning failed: {error}")
            if policy.exhausted:
                self.fail(policy.give_up_reason(f"replanning failed: {error}"))
                return
            self.status = "moving"
            self._hold_until = (self._last.t_s if self._last else 0.0) + REPLAN_WAIT_S
            return
        self.fail(str(error))

    def follow(self, reference: Reference, anchor: Pose, **overrides: Any) -> None:
        """Track a formula trajectory expressed in the frame of ``anchor`` (the robot's pose)."""
        self._configure(overrides)
        self._reset_mission("moving", "")
        self.mode = "trajectory"
        anchored = AnchoredReference(reference, anchor)
        self.follower.reference, self.goal = anchored, anchored.end_pose
        self.controller = self._new_controller(anchor)
        self._event("planned", f"trajectory of {reference.duration_s:.0f} s")

    # -- the pose ---------------------------------------------------------------------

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
        self.replanning.trail = Trail()
        # a set pose often follows a carry, which the odometry did not see: the ground swept
        # before it lies elsewhere
        self.swept = Trail()
        self.contacts.forget_stops()
        self.lost.before = None  # a new frame: the operator's word replaces it
        if self.controller is not None:
            self.controller.reset(estimate.pose)
        if self.lost.since_s is not None and estimate.status != "lost":
            self._found(estimate, "pose set by the operator")
        elif self.status in ACTIVE and self.mode == "goal":
            self._restart_from(estimate.pose, "pose set by the operator")

    def _restart_from(self, pose: Pose, reason: str) -> None:
        """Plan again from ``pose`` (the robot stands there after a jump of its estimate); it
        is no replan for lack of progress, so it does not count toward ``max_replans``."""
        assert self.goal is not None
        self.replanning.clear()
        self.replanning.replans += 1
        result = self._request_plan(pose, reason, planning=True)
        if result is not None:
            self.accept_plan(result, pose)

    def _request_plan(
        self, start: Pose, reason: str, *, planning: bool
    ) -> PlanResult | CargaError | None:
        """A plan to the goal from ``start``: made now (``inline``: the plan or its error) or
        left :attr:`pending` for the caller's worker (``deferred``: ``None``; the mission
        shows ``planning`` if ``planning``, else it drives on meanwhile)."""
        assert self.goal is not None
        request = self.plan_request(start, self.goal, reason)
        if self.config.replan == "deferred":
            self._pending = request
            if planning:
                self.status = "planning"
            return None
        try:
            return compute_plan(request)
        except CargaError as err:
            return err

    def _judged(self, estimate: PoseEstimate) -> PoseEstimate:
        """The localizer's estimate, ``lost`` whatever it says if its pose lies in a mapped
        obstacle: the robot cannot stand inside a wall, so the estimate is wrong (a cloud that
        settled on a look-alike beside the truth), and planning from it would only fail. The
        robot then stops and searches like any lost robot, and waits for a pose off the
        obstacles that the localizer calls ``localized``, or for an operator's."""
        p, grid = estimate.pose, self.grid
        if estimate.status == "lost" or not grid.contains(p.x, p.y):
            return estimate
        if grid.is_free(p.x, p.y, unknown_is_occupied=False):  # free or unknown, not a wall
            return estimate
        return replace(estimate, status="lost", score=0.0)

    @property
    def lost_turn(self) -> LostTurn | None:
        """A lost robot's turn on the spot, while it lasts."""
        return self.lost.turn

    def _search(
        self, estimate: PoseEstimate, odom: Observation, obs: Observation, dt_s: float
    ) -> DriveCommand:
        """A lost robot's command (the spell begins if it is new): its turn on the spot while
        it lasts, then rest."""
        c = self.config
        active = self.status in ACTIVE
        turn_rad = c.lost_turn_rad if active else 0.0
        why = None  # the reason is worded once, when the spell begins
        if self.lost.since_s is None and self.localizer.estimate.status != "lost":
            p = estimate.pose  # _judged: the localizer's pose lies in a mapped obstacle
            why = f"the localized pose ({p.x:.2f}, {p.y:.2f}) lies inside a mapped obstacle"
        detail = self.lost.begin(
            estimate, odom, self.model, c.speed_limits, turn_rad, c.lost_turn_rate_radps, why
        )
        if detail is not None:
            self._event("lost", detail)
        turn = self.lost.turn
        if turn is None or not active:  # no turn, or the mission has ended
            self.lost.turn = None
            return DriveCommand()
        sonar = self.sonar_poses(len(odom.sonar_ranges_m))
        step = turn.step(odom, sonar, dt_s)
        if step.kind == "done":
            self.lost.turn = None
            self._event("lost", turn.gave_up())
            return DriveCommand()
        cmd, _ = self.avoidance.filter(step.command, obs, obs.sonar_ranges_m, sonar)
        return cmd

    def _found(self, estimate: PoseEstimate, how: str) -> None:
        """The robot is localized again: resume (a goal mission replans from the estimate)."""
        waited = self.lost.end(estimate.t_s)
        self._event("relocalized", f"{how} after {waited:.1f} s lost")
        if self.follower.ended_t is not None:
            self.follower.ended_t += waited  # time spent lost does not count against settle_s
        self.progress.pause(waited)
        if self.controller is not None:
            self.controller.reset(estimate.pose)
        if self.status in ACTIVE and self.mode == "goal":
            self._restart_from(estimate.pose, how)

    # -- the cycle --------------------------------------------------------------------

    def step(self, obs: Observation) -> DriveCommand:
        """The command for this cycle, given the robot's latest (odometric) report."""
        self.drive.observe(obs.left_mps, obs.right_mps)
        cmd = self._cycle(obs)
        self.contacts.sent(cmd)  # the next report tells whether it pushed against something
        self.drive.send(cmd.v_mps, cmd.omega_radps)
        return cmd

    def refine(self) -> None:
        """Once this cycle's command is out: the localizer's work that may wait (its kidnap
        test), whose verdict the next cycle uses."""
        self.localizer.refine()

    def _cycle(self, obs: Observation) -> DriveCommand:
        odom, obs = obs, self.localizer.locate(obs)
        self.contacts.now_s = obs.t_s  # a lost robot's cycles age the contacts too
        estimate = self._judged(self.localizer.estimate)
        self._localization = estimate
        dt = self.cycle_s if self._last is None else max(0.0, obs.t_s - self._last.t_s)
        self._last = obs
        if self.lost.holds(estimate, odom.pose):
            self._zone = "lost"
            return self._search(estimate, odom, obs, dt)
        if self.lost.since_s is not None:
            self._found(estimate, "localized again")
        self.lost.before = (estimate.pose, odom.pose)
        self.swept.record(odom.pose)
        sonar = self.sonar_poses(len(obs.sonar_ranges_m))
        self.avoidance.observe(obs, sonar)
        contact = self.contacts.felt(obs, self.config.contact_keep_s)
        if contact is not None and self.status == "moving" and self.reference is not None:
            return self._contact(contact, obs)
        if self.status != "moving" or self.reference is None or self.controller is None:
            self._zone = "clear"
            return DriveCommand()
        if obs.t_s < self._hold_until:
            self._zone = "wait"
            return DriveCommand()
        if self.arrival is not None:
            return self._arrive(obs, estimate, dt)
        if self.follower.tracker is not None:
            self.follower.tracker.update(obs.pose.x, obs.pose.y)
        self.replanning.trail.record(odom.pose)
        replanned = self._check_replan(obs)
        if replanned is not None:
            return replanned
        splice = self.replanning.splice
        cap = UNCERTAIN_SPEED_MPS if estimate.status == "uncertain" else math.inf
        cmd, zone, rate = self.follower.command(
            obs, sonar, self.controller, self.avoidance, self.mode == "goal",
            splice.t_s if splice is not None else None, cap,
        )  # fmt: skip
        guarded = self._back_over_swept_ground(cmd, odom, sonar)
        self._zone = "stop" if guarded is not cmd else zone
        cmd = guarded
        self.follower.advance(dt * rate, obs.t_s)
        self._watch_progress(obs)
        return cmd if self.status == "moving" else DriveCommand()

    def _back_over_swept_ground(
        self, cmd: DriveCommand, odom: Observation, sonar: Sequence[tuple[float, float, float]]
    ) -> DriveCommand:
        """``cmd``, its reverse stopped (the turn kept) if the robot sees nothing behind it and
        the stopping arc leaves the ground its footprint swept (see :mod:`core.nav.guards`):
        in the randomized missions, robots with the front ring alone backed into unmapped
        boxes they had never seen while the estimate was corrected under them (mission 831)."""
        if cmd.v_mps >= 0 or sees_behind(sonar):
            return cmd
        reach = stopping_distance_m(-cmd.v_mps, self.model.accel_mps2) + ARC_STEP_M
        arc = arc_poses(odom.pose, cmd, reach)
        points = np.array([(p.x, p.y) for p in arc], dtype=np.float64).reshape(-1, 2)
        if self.swept.covers(points, SWEPT_TOLERANCE_M):
            return cmd
        return DriveCommand(0.0, cmd.omega_radps)

    # -- arrival ----------------------------------------------------------------------

    def _arrive(self, obs: Observation, estimate: PoseEstimate, dt_s: float) -> DriveCommand:
        """In position: the final turn to the goal's heading, then arrival (or a replan)."""
        assert self.arrival is not None and self.goal is not None
        step = self.arrival.step(self.goal, obs, estimate, dt_s)
        self._zone = "turn" if step.kind == "turning" else "clear"
        if step.kind == "arrived":
            self._arrived(obs, step.reason)
        elif step.kind == "off":
            self.arrival = None
            return self._replan(obs, step.reason)
        elif step.kind == "failed":
            self.fail(step.reason)
        return step.command

    # -- replanning -------------------------------------------------------------------

    def _check_replan(self, obs: Observation) -> DriveCommand | None:
        """The replanning policy's say this cycle (``None``: track the reference)."""
        policy = self.replanning
        if policy.backing:
            moved_m = self._frame_moved_m(policy.backing_frame, obs.pose)
            if moved_m > BACKING_JUMP_M:
                why = f"{policy.backing}; the estimate moved {moved_m:.2f} m while backing off"
                return self._replan(obs, why)
            ended = self.follower.ended_t is not None
            if policy.backed_off(obs, ended, self.follower.stop_since):
                return self._replan(obs, policy.backing)
            return None
        if self.mode != "goal" or not self.avoidance.replans_when_blocked:
            return None
        tracker = self.follower.tracker
        if self._pending is not None or tracker is None:
            return None
        action = policy.check_path(obs, tracker, self._shrink_m, self.follower.stop_since)
        return None if action is None else self._act(action, obs)

    def _act(self, action: Action, obs: Observation) -> DriveCommand | None:
        """Carry out a replanning decision."""
        if isinstance(action, Brake):
            return DriveCommand()
        if isinstance(action, Replan):
            return self._replan(obs, action.reason)
        if isinstance(action, BackOff):
            held = self.contacts.stopped(obs, self.config.contact_keep_s)
            if held is not None:
                self._event("blocked", f"{held.detail}: the way ahead is marked closed")
            return self._back_off(obs, action.reason)
        return self._replan_ahead(action)

    def _replan_ahead(self, action: ReplanAhead) -> DriveCommand | None:
        """Plan from a point on the current path ``s_m`` along it; drive on meanwhile."""
        policy, tracker, ref = self.replanning, self.follower.tracker, self.reference
        assert tracker is not None and self.goal is not None and isinstance(ref, PathReference)
        splice = policy.junction(tracker, ref, action.s_m)
        if splice is None:
            policy.braking = action.reason
            return DriveCommand()
        if policy.exhausted:
            self.fail(policy.give_up_reason(action.reason))
            return DriveCommand()
        policy.splice = splice
        policy.count()
        self._event("blocked", action.reason)
        result = self._request_plan(splice.junction, action.reason, planning=False)
        if result is None:
            return None  # deferred: drive on toward the junction while it is planned
        if isinstance(result, CargaError):
            # the junction itself may be boxed in: brake and plan from where the robot stops
            policy.splice, policy.braking = None, action.reason
            policy.count(-1)
            return DriveCommand()
        self.accept_plan(result, splice.junction)
        return None

    def _contact(self, contact: Contact, obs: Observation) -> DriveCommand:
        """The robot ran into something its sonars missed: stop pushing, back off and replan
        round the felt cells (:mod:`core.nav.contact`); a formula trajectory cannot, it fails."""
        if self.mode != "goal":
            self.fail(f"{contact.detail}: a trajectory cannot drive round it")
            return DriveCommand()
        self._event("blocked", f"{contact.detail}: backing off and replanning")
        if self.replanning.backing:  # felt while backing off: plan from where it stands
            return self._replan(obs, contact.detail)
        return self._back_off(obs, contact.detail)

    def _back_off(self, obs: Observation, reason: str) -> DriveCommand:
        """Reverse slowly along the trail by ``BACK_OFF_M``, then replan (pinned robots)."""
        policy = self.replanning
        frame = self._localization.map_from_odom if self._localization is not None else None
        back = policy.trail.back_off(obs.pose, BACK_OFF_M, frame)
        if back is None:
            return self._replan(obs, reason)
        poses, dist = back
        self._event("blocked", f"{reason}; backing off {dist:.2f} m")
        self.follower.drive_along(poses, max_speed_mps=BACK_OFF_SPEED_MPS)
        policy.clear()
        policy.backing, policy.backing_frame = reason, frame
        if self.controller is not None:
            self.controller.reset(obs.pose)
        return DriveCommand()

    def _frame_moved_m(self, then: Pose | None, pose: Pose) -> float:
        """How far the localizer's frame correction since ``then`` (a ``map_from_odom``) moved
        the robot's map ``pose`` (0 without a frame to compare)."""
        now = self._localization
        if then is None or now is None:
            return 0.0
        before = then.compose(now.map_from_odom.inverse().compose(pose))
        return math.hypot(before.x - pose.x, before.y - pose.y)

    def _replan(self, obs: Observation, reason: str) -> DriveCommand:
        """Plan from where the robot is (it is at rest, or the mission ran out of progress)."""
        assert self.goal is not None
        policy = self.replanning
        policy.clear()
        if policy.exhausted:
            self.fail(policy.give_up_reason(reason))
            return DriveCommand()
        policy.count()
        self._event("blocked", reason)
        result = self._request_plan(obs.pose, reason, planning=True)
        if result is not None:
            self.accept_plan(result, obs.pose)
        return DriveCommand()

    def _watch_progress(self, obs: Observation) -> None:
        assert self.goal is not None and self.reference is not None
        dist = math.hypot(self.goal.x - obs.pose.x, self.goal.y - obs.pose.y)
        ended_t = self.follower.ended_t
        goal = self.mode == "goal"
        if self.goal_checker.in_position(self.goal, obs, ended_t is not None):
            if goal:  # the final turn and the wait for the pose source (core.nav.arrival)
                self.arrival = Arrival(
                    self.goal_checker, self.turn_law, obs, self.localizer.estimate
                )
            else:
                self._arrived(obs, "")
            return
        tracker = self.follower.tracker
        along = tracker.progress_m if tracker is not None else 0.0
        verdict = self.progress.check(obs, dist, along, ended_t, goal)
        if verdict.kind == "ended" and not goal:
            self.status, self.reason = "arrived", f"trajectory ended {dist:.2f} m from its end"
            self._event("arrived", self.reason)
        elif verdict.kind in ("ended", "stalled"):
            self._replan(obs, verdict.reason)
        elif verdict.kind == "closer":
            self.replanning.closer()
