"""The replanning policy: when a blocked path is replanned, from where, and when to give up.

When echoes block the path within ``block_lookahead_m`` the new plan starts at a junction a
stopping distance ahead and is spliced onto the path being driven; a block too near for that
brakes the robot and replans from rest; a robot held by the collision monitor backs off along
its trail first; ``max_replans`` replans in a row without getting closer to the goal end the
mission. The policy decides and remembers (why it brakes or backs off, the junction of a replan
in flight, the replans it counted); the navigator carries its decisions out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.avoidance.costmap import ObstacleLayer
from core.avoidance.pathcheck import PathTracker
from core.errors import CargaError, StartOccupied
from core.geometry import Pose
from core.maps.edt import distance_cells
from core.maps.grid import OccupancyGrid
from core.messages import Observation
from core.nav.config import NavigatorConfig
from core.nav.guards import stopping_distance_m
from core.nav.recovery import Trail
from core.robot import RobotModel
from core.trajectory.path import PathReference

#: Below this speed the robot counts as stopped for a replan from rest.
STOPPED_MPS = 0.03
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
#: A correction of the localized pose larger than this (m) while backing off ends the back-off:
#: its path, the trail placed on the map before the correction, no longer lies behind the robot.
BACKING_JUMP_M = 0.1
#: A back-off stopped short by an obstacle this long is over.
BACK_OFF_STUCK_S = 1.0


@dataclass(frozen=True, slots=True)
class Splice:
    """A replan in flight that will be joined onto the current path at ``junction``."""

    junction: Pose
    index: int  # index of the junction in the tracker's points
    t_s: float  # reference time at the junction


@dataclass(frozen=True, slots=True)
class Brake:
    """Stop the robot; replan from rest once it stands (``reason`` says why)."""

    reason: str


@dataclass(frozen=True, slots=True)
class Replan:
    """Replan from where the robot is now."""

    reason: str


@dataclass(frozen=True, slots=True)
class ReplanAhead:
    """Replan from the junction ``s_m`` along the current path; drive on meanwhile."""

    reason: str
    s_m: float


@dataclass(frozen=True, slots=True)
class BackOff:
    """Back off along the trail, then replan."""

    reason: str


Action = Brake | Replan | ReplanAhead | BackOff


class ReplanningPolicy:
    """Replanning decisions for one mission (see the module docstring).

    Args:
        config: the mission's settings.
        model: the robot (its radius and braking).
        grid: the navigation map.
        layer: the obstacle layer the path is checked against.
    """

    def __init__(
        self, config: NavigatorConfig, model: RobotModel, grid: OccupancyGrid, layer: ObstacleLayer
    ) -> None:
        self.config, self.model, self.grid, self.layer = config, model, grid, layer
        self.replans = 0
        self.stalled = 0  # replans since the robot last got closer to the goal
        self.braking = ""  # why the robot is braking for a replan from rest
        self.backing = ""  # why the robot is backing off along its trail before a replan
        #: the localizer's map_from_odom when the back-off began
        self.backing_frame: Pose | None = None
        self.splice: Splice | None = None
        self.trail = Trail()

    @property
    def exhausted(self) -> bool:
        """Whether ``max_replans`` replans in a row got no closer to the goal."""
        return self.stalled >= self.config.max_replans

    def give_up_reason(self, last: str) -> str:
        """Why the mission fails when the replans are exhausted."""
        return f"no way to the goal: {self.stalled} replans without getting closer (last: {last})"

    def count(self, by: int = 1) -> None:
        """Count a replan (``-1``: take one back that could not start)."""
        self.replans += by
        self.stalled += by

    def closer(self) -> None:
        """The robot got closer to the goal: the replans in a row start again from zero."""
        self.stalled = 0

    def clear(self) -> None:
        """Forget braking, backing off and the junction (a replan from rest starts)."""
        self.braking, self.splice, self.backing, self.backing_frame = "", None, "", None

    def check_path(
        self, obs: Observation, tracker: PathTracker, shrink_m: float, stop_since: float | None
    ) -> Action | None:
        """What to do when the robot brakes, stands blocked, strays, or live echoes block the
        path just ahead (``None``: drive on)."""
        c = self.config
        if self.braking:
            return Brake(self.braking) if abs(obs.v_mps) > STOPPED_MPS else Replan(self.braking)
        if stop_since is not None and obs.t_s - stop_since >= c.stop_replan_s:
            return BackOff(f"stopped by an obstacle for {c.stop_replan_s:.0f} s")
        off = math.dist(tracker.points[tracker.index], (obs.pose.x, obs.pose.y))
        if off > c.off_path_m:
            return self._brake_or_replan(abs(obs.v_mps), f"{off:.2f} m off the path")
        clearance = self.model.radius_m + 0.5 * self.grid.resolution_m
        marked = self.layer.marked()
        if shrink_m > 0 and marked.any():
            inside = distance_cells(~marked) * self.grid.resolution_m
            marked = inside > shrink_m
        blocked = tracker.blocked_at(marked, self.grid, clearance, c.block_lookahead_m)
        if math.isinf(blocked) or blocked < MIN_BLOCK_M:
            # nothing ahead; or echoes at the robot itself (something beside it, or moving in):
            # no plan from here avoids them, the collision monitor stops it if need be
            return None
        reason = f"an obstacle {blocked:.2f} m ahead on the path"
        bx, by = tracker.points[tracker.index_at(tracker.progress_m + blocked)]
        self.layer.pin(float(bx), float(by), PIN_RADIUS_M, PIN_S)  # remember what sent it away
        v = max(0.0, obs.v_mps)
        ahead = stopping_distance_m(v, self.model.accel_mps2) + 0.1
        if v > STOPPED_MPS and blocked - ahead >= self.model.radius_m:
            return ReplanAhead(reason, tracker.progress_m + ahead)
        return self._brake_or_replan(v, reason)

    def _brake_or_replan(self, speed_mps: float, reason: str) -> Action:
        """Brake a robot still moving at ``speed_mps``, replan for one at rest."""
        if speed_mps > STOPPED_MPS:
            self.braking = reason
            return Brake(reason)
        return Replan(reason)

    def junction(self, tracker: PathTracker, reference: PathReference, s_m: float) -> Splice | None:
        """The junction ``s_m`` along the path for a replan while driving (``None``: too near
        the robot or the path's end)."""
        j = tracker.index_at(s_m)
        if j <= tracker.index or j >= len(tracker.points) - 1:
            return None
        p, q = tracker.points[j], tracker.points[j + 1]
        junction = Pose(float(p[0]), float(p[1]), math.atan2(q[1] - p[1], q[0] - p[0]))
        return Splice(junction, j, float(reference.arrive[j]))

    def backed_off(self, obs: Observation, ended: bool, stop_since: float | None) -> bool:
        """Whether the back-off is over (done, or stopped short by an obstacle)."""
        done = ended and abs(obs.v_mps) <= STOPPED_MPS
        stuck = stop_since is not None and obs.t_s - stop_since >= BACK_OFF_STUCK_S
        return done or stuck

    def backs_off_after(self, error: CargaError) -> bool:
        """Whether a replan that failed with ``error`` backs the robot off first: its start
        is boxed in and it is not backing off already."""
        return isinstance(error, StartOccupied) and not self.backing and not self.exhausted
