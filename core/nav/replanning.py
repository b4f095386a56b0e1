"""The navigator's replanning: blocked paths, junctions, braking, backing off, giving up.

A mixin of :class:`core.navigator.Navigator` (its state lives there): when echoes block the
path within ``block_lookahead_m`` the new plan starts at a junction a stopping distance ahead
and is spliced onto the path being driven; a block too near for that brakes the robot and
replans from rest; a robot held by the collision monitor backs off along its trail first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from core.avoidance.costmap import ObstacleLayer
from core.avoidance.pathcheck import PathTracker
from core.control.base import Controller
from core.errors import CargaError, GoalOccupied, NoPath, PlanningError, StartOccupied
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation
from core.nav.config import EventKind, NavigatorConfig, ReplanRequest, Status
from core.nav.planning import compute_plan
from core.nav.recovery import Trail
from core.planning import PlanResult
from core.robot import RobotModel
from core.trajectory import Reference
from core.trajectory.path import PathReference, time_parameterize

#: Below this speed the robot counts as stopped for a replan from rest.
STOPPED_MPS = 0.03
#: Reaction time of the drive (one cycle of latency plus the wheel lag) for stopping distances.
REACTION_S = 0.35
#: Echoes that block the path nearer than this are at the robot: left to the monitor.
MIN_BLOCK_M = 0.05
#: Echoes within this of where they blocked the path are held for ``PIN_S`` (see
#: :meth:`core.avoidance.costmap.ObstacleLayer.pin`).
PIN_RADIUS_M = 0.8
PIN_S = 120.0
#: A robot pinned by an obstacle backs off this far along its trail before it replans ...
BACK_OFF_M = 0.3
#: ... at this speed (m/s).
BACK_OFF_SPEED_MPS = 0.15


@dataclass(frozen=True, slots=True)
class Splice:
    """A replan in flight that will be joined onto the current path at ``junction``."""

    junction: Pose
    index: int  # index of the junction in the tracker's points
    t_s: float  # reference time at the junction


class Replanning:
    """Replanning behaviour of the navigator (see the module docstring)."""

    config: NavigatorConfig
    model: RobotModel
    grid: OccupancyGrid
    layer: ObstacleLayer
    goal: Pose | None
    reference: Reference | None
    path: NDArray[np.float64] | None
    controller: Controller | None
    _pending: ReplanRequest | None
    status: Status
    replans: int
    ref_t: float
    _stalled_replans: int
    _tracker: PathTracker | None
    _splice: Splice | None
    _braking: str
    _backing: str
    _stop_since: float | None
    _ref_done_t: float | None
    _trail: Trail
    _planning_model: RobotModel
    _shrink_m: float

    def _event(self, kind: EventKind, detail: str) -> None:
        raise NotImplementedError

    def plan_request(self, start: Pose, goal: Pose, reason: str = "goal") -> ReplanRequest:
        raise NotImplementedError

    def accept_plan(self, result: PlanResult | CargaError, start: Pose) -> bool:
        raise NotImplementedError

    def fail(self, reason: str) -> None:
        raise NotImplementedError

    def stopping_distance_m(self, v_mps: float) -> float:
        """How far the robot runs at ``v_mps`` before it can stand still."""
        v = max(0.0, v_mps)
        return v * REACTION_S + v * v / (2.0 * self.model.accel_mps2)

    def _check_path(self, obs: Observation) -> DriveCommand | None:
        """Replan (or brake for a replan) when live echoes block the path just ahead."""
        c, tracker = self.config, self._tracker
        if tracker is None:
            return None
        if self._braking:
            if abs(obs.v_mps) > STOPPED_MPS:
                return DriveCommand()
            return self._replan(obs, self._braking)
        if self._stop_since is not None and obs.t_s - self._stop_since >= c.stop_replan_s:
            return self._back_off(obs, f"stopped by an obstacle for {c.stop_replan_s:.0f} s")
        off = math.dist(tracker.points[tracker.index], (obs.pose.x, obs.pose.y))
        if off > c.off_path_m:
            reason = f"{off:.2f} m off the path"
            if abs(obs.v_mps) > STOPPED_MPS:
                self._braking = reason
                return DriveCommand()
            return self._replan(obs, reason)
        clearance = self.model.radius_m + 0.5 * self.grid.resolution_m
        marked = self.layer.marked()
        if self._shrink_m > 0 and marked.any():
            inside = ndimage.distance_transform_edt(marked) * self.grid.resolution_m
            marked = inside > self._shrink_m
        blocked = tracker.blocked_at(marked, self.grid, clearance, c.block_lookahead_m)
        if math.isinf(blocked) or blocked < MIN_BLOCK_M:
            # nothing ahead; or echoes at the robot itself (something beside it, or moving in):
            # no plan from here avoids them, the collision monitor stops it if need be
            return None
        reason = f"an obstacle {blocked:.2f} m ahead on the path"
        bx, by = tracker.points[tracker.index_at(tracker.progress_m + blocked)]
        self.layer.pin(float(bx), float(by), PIN_RADIUS_M, PIN_S)  # remember what sent it away
        v = max(0.0, obs.v_mps)
        ahead = self.stopping_distance_m(v) + 0.1
        if v > STOPPED_MPS and blocked - ahead >= self.model.radius_m:
            return self._replan_from_junction(obs, reason, tracker.progress_m + ahead)
        if v > STOPPED_MPS:
            self._braking = reason
            return DriveCommand()
        return self._replan(obs, reason)

    def _replan_from_junction(
        self, obs: Observation, reason: str, s_m: float
    ) -> DriveCommand | None:
        """Plan from a point on the current path ``s_m`` along it; drive on meanwhile."""
        tracker, ref = self._tracker, self.reference
        assert tracker is not None and self.goal is not None and isinstance(ref, PathReference)
        j = tracker.index_at(s_m)
        if j <= tracker.index or j >= len(tracker.points) - 1:
            self._braking = reason
            return DriveCommand()
        p, q = tracker.points[j], tracker.points[j + 1]
        junction = Pose(float(p[0]), float(p[1]), math.atan2(q[1] - p[1], q[0] - p[0]))
        self._splice = Splice(junction, j, float(ref.arrive[j]))
        if self._stalled_replans >= self.config.max_replans:
            self._splice = None
            self._give_up(reason)
            return DriveCommand()
        self.replans += 1
        self._stalled_replans += 1
        self._event("blocked", reason)
        request = self.plan_request(junction, self.goal, reason)
        if self.config.replan == "deferred":
            self._pending = request
            return None  # drive on toward the junction while it is planned
        try:
            result: PlanResult | CargaError = compute_plan(request)
        except (StartOccupied, GoalOccupied, NoPath, PlanningError) as err:
            result = err
        if isinstance(result, CargaError):
            # the junction itself may be boxed in: brake and plan from where the robot stops
            self._splice = None
            self._braking = reason
            self.replans -= 1
            self._stalled_replans -= 1
            return DriveCommand()
        self.accept_plan(result, junction)
        return None

    def _give_up(self, last: str) -> None:
        self.fail(
            f"no way to the goal: {self._stalled_replans} replans without getting closer "
            f"(last: {last})"
        )

    def _back_off(self, obs: Observation, reason: str) -> DriveCommand:
        """Reverse slowly along the trail by ``BACK_OFF_M``, then replan (pinned robots)."""
        back = self._trail.back_off(obs.pose, BACK_OFF_M)
        if back is None:
            return self._replan(obs, reason)
        poses, dist = back
        self._event("blocked", f"{reason}; backing off {dist:.2f} m")
        self.path = poses
        self.reference = time_parameterize(
            poses, self._planning_model, max_speed_mps=BACK_OFF_SPEED_MPS
        )
        self._tracker = PathTracker(self.reference.points)
        self.ref_t, self._ref_done_t, self._stop_since = 0.0, None, None
        self._backing, self._braking, self._splice = reason, "", None
        if self.controller is not None:
            self.controller.reset(obs.pose)
        return DriveCommand()

    def _backed_off(self, obs: Observation) -> bool:
        """Whether the back-off is over (done, or stopped short by an obstacle)."""
        done = self._ref_done_t is not None and abs(obs.v_mps) <= STOPPED_MPS
        stuck = self._stop_since is not None and obs.t_s - self._stop_since >= 1.0
        return done or stuck

    def _replan(self, obs: Observation, reason: str) -> DriveCommand:
        """Plan from where the robot is (it is at rest, or the mission ran out of progress)."""
        assert self.goal is not None
        self._braking, self._splice, self._backing = "", None, ""
        if self._stalled_replans >= self.config.max_replans:
            self._give_up(reason)
            return DriveCommand()
        self.replans += 1
        self._stalled_replans += 1
        self._event("blocked", reason)
        request = self.plan_request(obs.pose, self.goal, reason)
        if self.config.replan == "deferred":
            self._pending = request
            self.status = "planning"
            return DriveCommand()
        try:
            result: PlanResult | CargaError = compute_plan(request)
        except CargaError as err:
            result = err
        self.accept_plan(result, obs.pose)
        return DriveCommand()
