"""Drives the robot along an order one node at a time: a ``GoTo`` to the next released node,
planned by carga's own planner (the order's edges carry no trajectory carga must follow).

The navigator ends the leg itself: in position, it turns on the spot to the node's heading and
waits for the localization to settle (:mod:`core.nav.arrival`), aiming at half the node's
heading deviation (and within its position deviation) so that an estimate a few degrees off
still leaves the robot inside it. Only when the estimate moved out of the deviation after the
navigator arrived does the driver turn the robot itself, with the navigator's turn law, back
to that aim."""

from __future__ import annotations

import asyncio
import contextlib
import math

from core.errors import CargaError
from core.geometry import Pose, angle_diff
from core.nav.arrival import TurnLaw
from core.nav.follower import CATCH_UP
from server.runtime import GoTo, Runtime, Stop, Teleop
from server.vda5050.order import MessageRejected, Node
from server.vda5050.settings import Vda5050Settings
from server.vda5050.traversal import deviations

#: Legs tried again after the navigator failed on them before the order reports an error.
_LEG_RETRIES = 3
#: The navigator aims at this part of a node's heading deviation (the rest is the margin for
#: the estimate's error: the README's station tolerance is 10°, the navigator's aim 5°).
AIM_FRACTION = 0.5
#: How long each of the driver's own turn commands holds (the runtime's teleoperation is a
#: dead-man; the next step renews it).
_TURN_HOLD_S = 0.2
_SAME_GOAL_M = 1e-6


class Driver:
    """One leg at a time through the runtime's public requests.

    Args:
        runtime: the navigation runtime.
        settings: the link's settings (planner, default deviations).
    """

    def __init__(self, runtime: Runtime, settings: Vda5050Settings) -> None:
        self.runtime = runtime
        self.settings = settings
        self.goal: Pose | None = None
        self.interrupted = False  # the last leg was stopped by someone else (an operator)
        self._task: asyncio.Task[object] | None = None
        self._failures = 0
        self._node_id = ""
        self._turning = False
        self._blocked = ""  # a node whose leg failed: held until :meth:`unblock`
        self._turn_until_s = -math.inf  # robot time the last turn command holds until
        self._turn_rate_radps, self._turn_t_s = 0.0, -math.inf  # the last turn command
        self._law = TurnLaw.for_robot(runtime.model)
        self._overrides: dict[str, object] = {}  # the leg's GoTo overrides (retries keep them)

    def turning(self, t_s: float) -> bool:
        """Whether a turn command of this driver still holds at robot time ``t_s``."""
        return t_s <= self._turn_until_s

    def busy(self, t_s: float) -> bool:
        """Whether a leg of this driver is still under way at robot time ``t_s``: being
        planned, driven or ended by the navigator (its final turn and settling), or turned by
        the driver itself."""
        if self._task is not None or self.turning(t_s):
            return True
        if self.goal is None or self._turning:
            return False
        nav = self.runtime.state()
        same = nav.goal is not None and _same(nav.goal, self.goal, ignore_theta=True)
        return same and nav.status in ("planning", "moving")

    def unblock(self) -> None:
        """Try a failed leg again (the master resumed the vehicle)."""
        self._blocked = ""

    async def drive(
        self, target: Node | None, max_speed_mps: float | None
    ) -> MessageRejected | None:
        """Drive to ``target`` (``None``: stand still); an error to report, if a leg failed.

        Args:
            target: the next released node to reach, or ``None`` to hold the robot.
            max_speed_mps: the incoming edge's ``maxSpeed``, if it has one.
        """
        self.interrupted = False
        p = target.position if target is not None else None
        if target is None or p is None or target.node_id == self._blocked or self.runtime.estopped:
            await self._stand()
            return None
        goal = Pose(p.x_m, p.y_m, p.theta_rad if p.theta_rad is not None else math.nan)
        if self.goal is None or not _same(self.goal, goal) or target.node_id != self._node_id:
            self._start(target, goal, max_speed_mps)
            return None
        return await self._watch(target)

    def _start(self, target: Node, goal: Pose, max_speed_mps: float | None) -> None:
        d = self.runtime.defaults
        xy_m, th_rad = deviations(target, self.settings)
        overrides: dict[str, object] = {
            "planner": self.settings.planner,
            "goal_tolerance_m": min(d.goal_tolerance_m, 0.8 * xy_m),
        }
        if th_rad > 0.0:
            overrides["goal_heading_tolerance_rad"] = self._aim_rad(th_rad)
        if max_speed_mps is not None:
            # maxSpeed is a hard limit on the edge; the navigator lets its commands run up to
            # CATCH_UP x the mission's speed to catch up on the reference, so it gets less
            overrides["max_speed_mps"] = min(d.max_speed_mps, max_speed_mps / CATCH_UP)
        if not math.isfinite(goal.theta):  # no heading asked: keep the one of the straight line
            here = self.runtime.state().pose or goal
            goal = Pose(goal.x, goal.y, math.atan2(goal.y - here.y, goal.x - here.x))
        self.goal, self._node_id, self._failures, self._turning = goal, target.node_id, 0, False
        self._overrides = overrides
        self._task = asyncio.get_running_loop().create_task(
            self.runtime.submit(GoTo(goal, None, overrides))
        )

    async def _watch(self, target: Node) -> MessageRejected | None:
        task, goal = self._task, self.goal
        assert goal is not None
        if task is not None and task.done():
            self._task = None
            err = task.exception()
            if err is not None:
                self.goal, self._blocked = None, target.node_id
                return _leg_error(target, f"{type(err).__name__}: {err}", "noRouteError")
        if task is not None:
            return None  # still planning
        if self._turning:
            return await self._finish_at(target, self.runtime.state().pose)
        nav = self.runtime.state()
        if nav.goal is None or not _same(nav.goal, goal, ignore_theta=True):
            self.goal, self.interrupted = None, True  # another mission took the robot
            return None
        if nav.status == "cancelled":
            self.goal, self.interrupted = None, not self.runtime.estopped
            return None
        if nav.status == "failed":
            self._failures += 1
            if self._failures > _LEG_RETRIES:
                self.goal, self._blocked = None, target.node_id
                return _leg_error(target, nav.reason or "navigation failed", "navigationError")
            self._resubmit()
        elif nav.status == "arrived":
            return await self._finish_at(target, nav.pose)
        return None

    async def _finish_at(self, target: Node, pose: Pose | None) -> MessageRejected | None:
        """The navigator arrived (or the driver turned): try again if the estimate is off the
        node's position (an error once the tries are used up: the order must not wait without
        saying why); turn back to the aim if its heading left the node's deviation; else
        stand, and the vehicle marks the node once the robot settled."""
        p = target.position
        assert p is not None
        if pose is None:
            return None
        xy_m, th_rad = deviations(target, self.settings)
        off_m = math.hypot(pose.x - p.x_m, pose.y - p.y_m)
        if off_m > xy_m:
            self._failures, self._turning = self._failures + 1, False
            if self._failures <= _LEG_RETRIES:
                self._resubmit()
                return None
            self.goal, self._blocked = None, target.node_id
            why = f"the navigator stopped {off_m:.2f} m from it, outside allowedDeviationXY "
            why += f"{xy_m} m"
            return _leg_error(target, why, "navigationError")
        if p.theta_rad is None or th_rad == 0.0:
            return None
        err = angle_diff(p.theta_rad, pose.theta)
        if abs(err) <= (self._aim_rad(th_rad) if self._turning else th_rad):
            self._turn_rate_radps = 0.0  # inside: no command (the last one runs out)
            return None
        obs = self.runtime.observation
        t_s = obs.t_s if obs else 0.0
        dt_s = min(max(t_s - self._turn_t_s, 0.0), _TURN_HOLD_S)
        omega = self._law.rate_radps(err, self._turn_rate_radps, dt_s)
        self._turn_rate_radps, self._turn_t_s = omega, t_s
        # a little longer than the hold: the runtime measures it from the report it applies at
        self._turn_until_s = t_s + 2 * _TURN_HOLD_S
        with contextlib.suppress(CargaError, TimeoutError):
            await self.runtime.submit(Teleop(0.0, omega, _TURN_HOLD_S))
        self._turning = True  # a teleoperation ends the goal mission: the turn goes on from here
        return None

    def _aim_rad(self, deviation_theta_rad: float) -> float:
        """The heading error (rad) a leg ends within: the navigator's own tolerance, or less
        for a node whose deviation is tighter than twice that."""
        return min(
            self.runtime.defaults.goal_heading_tolerance_rad, AIM_FRACTION * deviation_theta_rad
        )

    def _resubmit(self) -> None:
        goal = self.goal
        assert goal is not None
        self._task = asyncio.get_running_loop().create_task(
            self.runtime.submit(GoTo(goal, None, self._overrides))  # the same speed cap
        )

    async def _stand(self) -> None:
        """Stop the leg in progress, if any (the robot holds where it is)."""
        if self.goal is None:
            return
        self.goal = None
        if self._task is not None:
            self._task.cancel()
            self._task = None
        with contextlib.suppress(CargaError, TimeoutError):
            await self.runtime.submit(Stop())


def _same(a: Pose, b: Pose, ignore_theta: bool = False) -> bool:
    if math.hypot(a.x - b.x, a.y - b.y) > _SAME_GOAL_M:
        return False
    if ignore_theta or not (math.isfinite(a.theta) and math.isfinite(b.theta)):
        return True
    return abs(angle_diff(a.theta, b.theta)) <= _SAME_GOAL_M


def _leg_error(target: Node, why: str, error_type: str) -> MessageRejected:
    return MessageRejected(
        error_type,
        f"cannot reach node {target.node_id!r}: {why}; the order waits there "
        "(send cancelOrder, or clear the way: the vehicle tries again on stopPause)",
        [("nodeId", target.node_id)],
    )
