"""The missions of the live runtime: the navigator and what each request does to it.

:class:`Missions` belongs to the runtime's loop task (it is never used from another task or
thread): it applies requests, starts plans in the worker and takes their results, prepares a
new map's navigator in a thread and swaps it in, logs runs, and answers the callers. Each
mission has a number; a plan or a map made for an older one is dropped.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Mapping
from typing import Any, Literal, Protocol

from core.errors import CargaError, InvalidParameter, RobotLinkError
from core.geometry import Pose
from core.localization.base import Localizer
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation
from core.nav.navigator import Navigator, NavigatorConfig
from core.planning import PlanResult
from core.robot import RobotModel
from server.robots import Robot
from server.runtime.planning import PlanWorker
from server.runtime.requests import (
    MOVES_ROBOT,
    Cancel,
    EStop,
    Follow,
    GoTo,
    LocalizerFactory,
    MapReady,
    Pending,
    PlanDone,
    Request,
    Reset,
    SetMap,
    SetPose,
    Stop,
    Teleop,
)
from server.runtime.runs import RunRecorder
from server.runtime.supervision import SideTasks, answer

log = logging.getLogger("carga.runtime")

_LATER: Literal["later"] = "later"  # the reply comes later (a plan, a map being prepared)


class EventSink(Protocol):
    """Publishes an event: kind, detail, robot time (``None``: the newest report's)."""

    def __call__(self, kind: str, detail: str, t_s: float | None = None) -> None: ...


class Missions:
    """The navigator of the runtime and the mission state around it.

    Args:
        nav: the navigator to start with.
        robot: the robot (for the e-stop and the reconnect after it).
        model: the robot model (for a new map's navigator).
        defaults: default mission settings.
        planner: the planning worker.
        recorder: the run logs.
        localizer_factory: makes the localizer of a new map (``None``: keep the localizer).
        event: publishes an event.
        post: puts an internal request (a finished plan, a prepared map) on the loop's queue.
    """

    def __init__(
        self,
        nav: Navigator,
        robot: Robot,
        model: RobotModel,
        defaults: NavigatorConfig,
        planner: PlanWorker,
        recorder: RunRecorder,
        localizer_factory: LocalizerFactory | None,
        event: EventSink,
        post: Callable[[Pending], None],
    ) -> None:
        self.nav = nav
        self.robot = robot
        self.model = model
        self.defaults = defaults
        self.planner = planner
        self.recorder = recorder
        self._localizer_factory = localizer_factory
        self._event = event
        self._post = post
        self._side = SideTasks()
        self.estopped = False
        self._teleop: tuple[DriveCommand, float] | None = None
        self._planning_for: object = None  # the navigator's request being planned
        self._mission = 0
        self._waiter: asyncio.Future[Any] | None = None  # a GoTo's caller, until its plan

    def link_lost(self, why: str) -> None:
        """The robot link went down: the mission fails with the reason, its plan is dropped."""
        self._teleop = None
        self.planner.cancel()
        self._planning_for = None
        self.nav.fail(f"robot link lost: {why}")
        self.publish_nav_events()
        self.close_run()

    def internal_error(self, err: Exception) -> None:
        """A tick failed on a bug: the mission stops with the reason."""
        self.nav.fail(f"internal error, mission stopped: {type(err).__name__}: {err}")
        self.planner.cancel()
        self._planning_for = None

    async def close(self) -> None:
        """Cancel side work (an e-stop command, a map being prepared)."""
        await self._side.cancel_all()

    def handle(self, pending: Pending, obs: Observation, link_down: str | None) -> None:
        """Apply a request given the robot's newest report ``obs`` (on the map) and answer its
        caller; ``link_down`` says why the robot link is down (``None``: it is up)."""
        request, reply = pending.request, pending.reply
        if pending.abandoned:
            log.info("dropped a %s request: its caller has gone", type(request).__name__)
            return
        try:
            if isinstance(request, MOVES_ROBOT) and link_down is not None:
                raise RobotLinkError(link_down)
            result = self._apply(request, obs, reply)
        except CargaError as err:
            answer(reply, error=err)
            return
        except ValueError as err:  # core's word for a value it cannot use: the request's fault
            answer(reply, error=InvalidParameter(str(err)))
            return
        except Exception as err:
            answer(reply, error=err)
            raise
        if result is not _LATER:
            answer(reply, result)

    def _apply(self, request: Request | PlanDone | MapReady, obs: Observation, reply: Any) -> Any:
        if isinstance(request, PlanDone):
            return self._take_plan(request)
        if isinstance(request, MapReady):
            return self._take_map(request)
        if isinstance(request, (GoTo, Follow, Teleop)) and self.estopped:
            raise RobotLinkError("the robot is emergency-stopped; POST /robot/reset first")
        if isinstance(request, GoTo):
            self._new_mission("goal", request.overrides, request.goal)
            self.nav.start_goal(request.goal, request.start or obs.pose, **request.overrides)
            self._waiter = reply
            return _LATER
        if isinstance(request, Follow):
            self._new_mission("trajectory", request.overrides, None)
            self.nav.follow(request.reference, obs.pose, **request.overrides)
            return self.nav.state()
        if isinstance(request, (Cancel, Stop)):
            why = (
                "stopped by the operator"
                if isinstance(request, Stop)
                else "cancelled by the operator"
            )
            self.end_mission(why)
            return self.nav.state()
        if isinstance(request, EStop):
            self.estopped = True
            self.end_mission("emergency stop")
            self._side.spawn(self.robot.estop(), "emergency stop")
            self._event("estop", "emergency stop")
            return None
        if isinstance(request, Reset):
            if self.estopped:
                self.estopped = False
                self._side.spawn(self.robot.connect(), "reconnect after the emergency stop")
                self._event("reset", "emergency stop cleared")
            return None
        if isinstance(request, Teleop):
            self.end_mission("teleoperation")
            self._teleop = (
                DriveCommand(request.v_mps, request.omega_radps),
                obs.t_s + request.hold_s,
            )
            return None
        if isinstance(request, SetPose):
            self.nav.set_pose(request.pose, request.spread)
            return self.nav.localizer.estimate
        if isinstance(request, SetMap):
            self.end_mission("map changed")
            change = self._prepare_map(
                request.grid, obs.pose, self.nav.localizer, self._mission, reply
            )
            self._side.spawn(change, "map change")
            return _LATER
        raise TypeError(f"unknown request {request!r}")

    def _new_mission(self, kind: str, overrides: Mapping[str, Any], goal: Pose | None) -> None:
        self.close_run()
        self.planner.cancel()
        self._planning_for = None
        self._mission += 1
        self._teleop = None
        answer(self._waiter, self.nav.state())  # a goal replaced before its plan came
        self._waiter = None
        self.recorder.open(kind, {**self.defaults.__dict__, **dict(overrides)}, goal)

    def end_mission(self, reason: str) -> None:
        """Cancel the mission (and its plan) for ``reason``; the robot stops."""
        self._teleop = None
        self.nav.cancel(reason)
        if self.planner.cancel():
            log.info("plan cancelled: %s", reason)
        self._planning_for = None
        self._mission += 1

    # -- planning and maps off the loop -----------------------------------------------

    def plan_pending(self) -> None:
        """Plan what the navigator waits for, unless that very request is being planned."""
        request = self.nav.pending
        if request is None or (request is self._planning_for and self.planner.busy):
            return
        mission, start = self._mission, request.start
        self._planning_for = request

        def done(result: PlanResult | CargaError, crashed: bool) -> None:
            self._post(Pending(PlanDone(result, start, mission, crashed)))

        self.planner.plan(request, done)

    def _take_plan(self, done: PlanDone) -> None:
        if done.mission != self._mission:
            return None  # the mission it was made for has ended
        pending = self.nav.pending
        if done.crashed and pending is not None and pending.start == done.start:
            self.nav.fail(str(done.result))  # retrying a crash would crash again
            self._event("planning", str(done.result))
            taken = True
        else:
            taken = self.nav.accept_plan(done.result, done.start)
        if taken and isinstance(done.result, CargaError):
            answer(self._waiter, error=done.result)
            self._waiter = None
        return None

    async def _prepare_map(
        self, grid: OccupancyGrid, pose: Pose, current: Localizer, mission: int, reply: Any
    ) -> None:
        """Build the navigator (and localizer) of a new map in a thread; the loop swaps it in
        (``mission``: the runtime's mission when the map was asked for)."""
        try:
            nav = await asyncio.to_thread(self._navigator_for, grid, pose, current)
        except Exception as err:
            log.exception("preparing the new map failed")
            failure = (
                err
                if isinstance(err, CargaError)
                else InvalidParameter(f"the map cannot be used: {err}")
            )
            answer(reply, error=failure)
            return
        self._post(Pending(MapReady(nav, mission), reply))

    def _navigator_for(self, grid: OccupancyGrid, pose: Pose, current: Localizer) -> Navigator:
        localizer = current
        if self._localizer_factory is not None:
            localizer = self._localizer_factory(grid, pose)
        return Navigator(grid, self.model, self.defaults, self.nav.cycle_s, localizer=localizer)

    def _take_map(self, ready: MapReady) -> None:
        if ready.mission != self._mission:
            self.end_mission("map changed")  # a mission started while the map was prepared
        self.publish_nav_events()
        self.nav = ready.navigator
        self._planning_for = None
        self._mission += 1
        return None

    def command(self, obs: Observation) -> DriveCommand:
        """Step the navigator on the report ``obs``: the command to send (zero while
        e-stopped; the operator's while teleoperated)."""
        if self.estopped:
            self.nav.step(obs)  # keep the obstacle layer fresh
            return DriveCommand()
        if self._teleop is not None:
            cmd, until = self._teleop
            self.nav.step(obs)
            if obs.t_s <= until:
                return cmd
            self._teleop = None
            return DriveCommand()
        cmd = self.nav.step(obs)
        self.plan_pending()
        return cmd

    def publish_nav_events(self) -> None:
        """Publish the navigator's events; the first plan's outcome answers a waiting GoTo."""
        for event in self.nav.drain_events():
            self._event(event.kind, event.detail, event.t_s)
            if event.kind in ("planned", "failed", "cancelled"):
                answer(self._waiter, self.nav.state())
                self._waiter = None

    def close_run(self) -> None:
        """Finish the current run log with the mission's outcome."""
        if self.recorder.recording:
            state = self.nav.state()
            status = state.status if state.status not in ("moving", "planning") else "cancelled"
            self.recorder.close(status, state.reason)
