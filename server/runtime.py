"""The live navigation loop: one asyncio task owns the navigator and the robot.

Every outside input (REST, WebSocket, GUI) becomes a :class:`Request` on one queue; the loop
drains it each tick, steps :class:`core.nav.navigator.Navigator` with the robot's newest
(odometric) report, which the navigator's localizer moves onto the map, sends the command,
logs the tick and publishes telemetry. Planning runs in a worker process
(a thread would share the interpreter lock with the loop, and a pure-Python planner would
starve it), so the loop keeps its rate while a slow plan is computed. A watchdog stops the
robot when the loop or the robot link stalls.

The loop runs once per robot report: the simulated robot reports every ``1 / loop_hz`` of
simulated time; a real P3-DX sends its SIP every 100 ms.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import multiprocessing
import time
import uuid
from collections.abc import AsyncIterator, Callable, Mapping
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from core.errors import CargaError, InvalidParameter, PlanningError, RobotLinkError
from core.geometry import Pose
from core.localization.base import Localizer, OdometryLocalizer, PoseEstimate, PoseSpread
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation
from core.nav.navigator import Navigator, NavigatorConfig, NavState, compute_plan
from core.planning import PlanResult
from core.robot import P3DX, RobotModel
from core.trajectory import Reference
from server.broadcast import Broadcast
from server.robots import Robot
from server.runlog import RunInfo, RunLog, RunStore

log = logging.getLogger("carga.runtime")


@dataclass(frozen=True)
class GoTo:
    """Plan to ``goal`` (from ``start`` or the robot's pose) and drive there."""

    goal: Pose
    start: Pose | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Follow:
    """Track a formula trajectory anchored at the robot's pose."""

    reference: Reference
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Cancel:
    """End the mission; the robot stops."""


@dataclass(frozen=True)
class Stop:
    """Stop the robot (and the mission) now."""


@dataclass(frozen=True)
class EStop:
    """Emergency stop: motors off until a :class:`Reset`."""


@dataclass(frozen=True)
class Reset:
    """Clear an emergency stop."""


@dataclass(frozen=True)
class Teleop:
    """Drive directly for at most ``hold_s`` (a dead-man: repeat to keep moving)."""

    v_mps: float
    omega_radps: float
    hold_s: float = 0.5


@dataclass(frozen=True)
class SetMap:
    """Navigate on another map from now on."""

    grid: OccupancyGrid


@dataclass(frozen=True)
class SetPose:
    """The robot stands at ``pose`` on the map (an operator's "set pose"; ``spread`` is how
    sure the operator is)."""

    pose: Pose
    spread: PoseSpread | None = None


Request = GoTo | Follow | Cancel | Stop | EStop | Reset | Teleop | SetMap | SetPose

#: Makes the localizer for a map, given the robot's map pose at its next report.
LocalizerFactory = Callable[[OccupancyGrid, Pose], Localizer]


@dataclass(frozen=True)
class _PlanDone:
    result: PlanResult | CargaError
    start: Pose
    mission: int


@dataclass
class _Pending:
    request: Request | _PlanDone
    reply: asyncio.Future[Any] | None


@dataclass(frozen=True)
class RuntimeOptions:
    """How the loop runs.

    Args:
        loop_hz: ticks per second of robot time (the simulated robot reports this often).
        stall_s: wall seconds without a tick after which the watchdog stops the robot.
        link_timeout_s: wall seconds without a robot report before the link counts as lost.
        telemetry_every: publish telemetry every this many ticks.
        planning: ``process`` (a worker process, the default) or ``thread``.
    """

    loop_hz: float = 10.0
    stall_s: float = 1.0
    link_timeout_s: float = 2.0
    telemetry_every: int = 1
    planning: Literal["process", "thread"] = "process"


class Runtime:
    """Owns navigation state; everything else talks to it through :meth:`submit`.

    Args:
        robot: the robot backend (connected by :meth:`start`).
        grid: the navigation map.
        data_dir: where run logs go.
        defaults: default mission settings.
        options: loop settings.
        model: the robot model.
        initial_pose: where the robot stands on the map when its odometry reads zero (a
            P3-DX's odometry starts at (0, 0, 0) wherever it is switched on): the default
            localizer, dead reckoning, composes this pose with the odometry.
        localizer: the navigator's pose source (default: dead reckoning from
            ``initial_pose``).
        localizer_factory: makes the localizer for a new map (:class:`SetMap`) from the
            robot's map pose; without it the localizer is kept across map changes.
    """

    def __init__(
        self,
        robot: Robot,
        grid: OccupancyGrid,
        data_dir: Path,
        defaults: NavigatorConfig | None = None,
        options: RuntimeOptions | None = None,
        model: RobotModel = P3DX,
        initial_pose: Pose = Pose(),
        localizer: Localizer | None = None,
        localizer_factory: LocalizerFactory | None = None,
    ) -> None:
        self.robot = robot
        self.model = model
        self.options = options or RuntimeOptions()
        self.defaults = defaults or NavigatorConfig(replan="deferred")
        self._localizer_factory = localizer_factory
        self.nav = Navigator(
            grid,
            model,
            self.defaults,
            cycle_s=1.0 / self.options.loop_hz,
            localizer=localizer if localizer is not None else OdometryLocalizer(initial_pose),
        )
        self.runs = RunStore(data_dir / "runs")
        self.telemetry: Broadcast[dict[str, Any]] = Broadcast(backlog=64)
        self.estopped = False
        self.link_ok = False
        self.ticks = 0
        self.tick_wall_s: list[float] = []  # wall time of recent ticks (for rate checks)
        self._queue: asyncio.Queue[_Pending] = asyncio.Queue()
        self._task: asyncio.Task[None] | None = None
        self._watchdog: asyncio.Task[None] | None = None
        self._planning: asyncio.Task[None] | None = None
        self._mission = 0
        self._waiters: dict[int, asyncio.Future[Any]] = {}
        self._teleop: tuple[DriveCommand, float] | None = None
        self._run: RunLog | None = None
        self._last_tick_wall = time.monotonic()
        self._last_cmd = DriveCommand()
        self._obs: Observation | None = None
        self._pool: ProcessPoolExecutor | None = None

    @property
    def grid(self) -> OccupancyGrid:
        """The map navigation runs on."""
        return self.nav.grid

    # -- lifecycle --------------------------------------------------------------------

    async def start(self) -> None:
        """Start the planning worker, connect the robot, start the loop and the watchdog."""
        if self.options.planning == "process":
            self._pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
            # load the planners (and their compiled code) in the worker before a goal comes
            await asyncio.get_running_loop().run_in_executor(self._pool, warm_up_planners)
        await self.robot.connect()
        self.link_ok = True
        self._task = asyncio.create_task(self._loop(), name="carga-runtime")
        self._watchdog = asyncio.create_task(self._watch(), name="carga-watchdog")

    async def stop(self) -> None:
        """Stop the robot, the loop and the watchdog, and close the robot."""
        for task in (self._watchdog, self._task, self._planning):
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
        with contextlib.suppress(Exception):
            await self.robot.stop()
        self._close_run()
        await self.robot.close()
        self.telemetry.close()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    async def submit(self, request: Request, timeout_s: float = 30.0) -> Any:
        """Hand a request to the loop and wait for its answer (raises what the loop raised)."""
        if self._task is None or self._task.done():
            raise RobotLinkError("the navigation loop is not running")
        reply: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._queue.put_nowait(_Pending(request, reply))
        return await asyncio.wait_for(reply, timeout_s)

    def state(self) -> NavState:
        """The navigator's snapshot."""
        return self.nav.state()

    @property
    def observation(self) -> Observation | None:
        """The robot's newest report, its pose on the map."""
        return self._obs

    def localization(self) -> PoseEstimate:
        """The localizer's newest estimate (pose, covariance, status, score)."""
        return self.nav.localizer.estimate

    def particles(self, max_count: int = 200) -> Any:
        """Up to ``max_count`` of the localizer's hypotheses, an (N, 3) array of map poses."""
        return self.nav.localizer.particles(max_count)

    async def set_pose(self, pose: Pose, spread: PoseSpread | None = None) -> PoseEstimate:
        """Tell the localizer where the robot is (through the loop, like every input); a goal
        under way replans from there. Returns the estimate after it."""
        result: PoseEstimate = await self.submit(SetPose(pose, spread))
        return result

    def subscribe(self) -> AsyncIterator[dict[str, Any]]:
        """Telemetry messages from now on (ticks and events)."""
        return self.telemetry.subscribe()

    # -- the loop ---------------------------------------------------------------------

    async def _loop(self) -> None:
        while True:
            try:
                obs = await self.robot.next_observation(self.options.link_timeout_s)
            except RobotLinkError as err:
                await self._link_lost(str(err))
                continue
            try:
                await self._tick(obs)
            except RobotLinkError as err:
                await self._link_lost(str(err))
            except Exception as err:  # a bug must not take the robot's only driver down
                log.exception("navigation tick failed")
                self.nav.fail(f"internal error, mission stopped: {type(err).__name__}: {err}")
                with contextlib.suppress(Exception):
                    await self.robot.stop()

    async def _tick(self, obs: Observation) -> None:
        if not self.link_ok:
            self.link_ok = True
            self._publish_event("link", "robot link restored")
        # requests see the report moved onto the map by the latest correction; the step then
        # localizes it anew
        self._obs = self.nav.to_map(obs)
        while not self._queue.empty():
            self._handle(self._queue.get_nowait(), self._obs)
        cmd = self._command(obs)
        obs = self.nav.observation or self._obs
        self._obs = obs
        if not self.estopped:
            await self.robot.drive(cmd.v_mps, cmd.omega_radps)
        self._last_cmd = cmd
        self._after_tick(obs, cmd)

    def _command(self, obs: Observation) -> DriveCommand:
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
        if self.nav.pending is not None and self._planning is None:
            self._start_planning(obs)
        return cmd

    def _after_tick(self, obs: Observation, cmd: DriveCommand) -> None:
        self.ticks += 1
        now = time.monotonic()
        self._last_tick_wall = now
        self.tick_wall_s.append(now)
        if len(self.tick_wall_s) > 2000:
            del self.tick_wall_s[:1000]
        state = self.nav.state()
        if self._run is not None:
            self._log_tick(obs, cmd, state)
            if state.status not in ("moving", "planning"):
                self._close_run()
        for event in self.nav.drain_events():
            self._publish_event(event.kind, event.detail, event.t_s)
            self._resolve_waiters(event.kind)
        if self.ticks % self.options.telemetry_every == 0:
            self.telemetry.publish(self._tick_message(obs, cmd, state))

    # -- requests ---------------------------------------------------------------------

    def _handle(self, pending: _Pending, obs: Observation) -> None:
        request, reply = pending.request, pending.reply
        try:
            result = self._apply(request, obs, reply)
        except CargaError as err:
            if reply is not None and not reply.done():
                reply.set_exception(err)
            return
        except ValueError as err:  # core's word for a value it cannot use: the request's fault
            if reply is not None and not reply.done():
                reply.set_exception(InvalidParameter(str(err)))
        except Exception as err:
            if reply is not None and not reply.done():
                reply.set_exception(err)
            raise
        if reply is not None and not reply.done() and result is not _LATER:
            reply.set_result(result)

    def _apply(self, request: Request | _PlanDone, obs: Observation, reply: Any) -> Any:
        if isinstance(request, _PlanDone):
            if request.mission == self._mission:
                taken = self.nav.accept_plan(request.result, request.start)
                if taken and isinstance(request.result, CargaError):
                    waiter = self._waiters.pop(request.mission, None)
                    if waiter is not None and not waiter.done():
                        waiter.set_exception(request.result)
            return None
        if isinstance(request, (GoTo, Follow)) and self.estopped:
            raise RobotLinkError("the robot is emergency-stopped; POST /robot/reset first")
        if isinstance(request, GoTo):
            self._new_mission("goal", request.overrides, request.goal)
            self.nav.start_goal(request.goal, request.start or obs.pose, **request.overrides)
            self._start_planning(obs)
            self._waiters[self._mission] = reply
            return _LATER
        if isinstance(request, Follow):
            self._new_mission("trajectory", request.overrides, None)
            self.nav.follow(request.reference, obs.pose, **request.overrides)
            return self.nav.state()
        if isinstance(request, (Cancel, Stop)):
            self._teleop = None
            self.nav.cancel("stopped by the operator" if isinstance(request, Stop) else
                            "cancelled by the operator")  # fmt: skip
            self._mission += 1
            return self.nav.state()
        if isinstance(request, EStop):
            self.estopped = True
            self._teleop = None
            self.nav.cancel("emergency stop")
            self._mission += 1
            asyncio.get_running_loop().create_task(self.robot.estop())
            self._publish_event("estop", "emergency stop")
            return None
        if isinstance(request, Reset):
            if self.estopped:
                self.estopped = False
                asyncio.get_running_loop().create_task(self.robot.connect())
                self._publish_event("reset", "emergency stop cleared")
            return None
        if isinstance(request, Teleop):
            if self.estopped:
                raise RobotLinkError("the robot is emergency-stopped; POST /robot/reset first")
            self.nav.cancel("teleoperation")
            self._teleop = (
                DriveCommand(request.v_mps, request.omega_radps),
                obs.t_s + request.hold_s,
            )
            return None
        if isinstance(request, SetPose):
            self.nav.set_pose(request.pose, request.spread)
            return self.nav.localizer.estimate
        if isinstance(request, SetMap):
            self.nav.cancel("map changed")
            localizer = self.nav.localizer
            if self._localizer_factory is not None:
                localizer = self._localizer_factory(request.grid, obs.pose)
            self.nav = Navigator(
                request.grid, self.model, self.defaults, self.nav.cycle_s, localizer=localizer
            )
            self._mission += 1
            return None
        raise TypeError(f"unknown request {request!r}")

    def _new_mission(self, kind: str, overrides: Mapping[str, Any], goal: Pose | None) -> None:
        self._close_run()
        self._mission += 1
        self._teleop = None
        cfg = {**self.defaults.__dict__, **dict(overrides)}
        info = RunInfo(
            id=time.strftime("%Y%m%d-%H%M%S-") + uuid.uuid4().hex[:6],
            kind=kind,
            started_at=time.time(),
            planner=str(cfg["planner"]),
            controller=str(cfg["controller"]),
            goal={"x": goal.x, "y": goal.y, "theta": goal.theta} if goal else None,
        )
        self._run = self.runs.open(info)

    def _start_planning(self, obs: Observation) -> None:
        request = self.nav.pending
        if request is None:
            return
        mission = self._mission
        start = request.start

        async def plan_off_loop() -> None:
            loop = asyncio.get_running_loop()
            try:
                if self._pool is not None:
                    result: PlanResult | CargaError = await loop.run_in_executor(
                        self._pool, compute_plan, request
                    )
                else:
                    result = await asyncio.to_thread(compute_plan, request)
            except CargaError as err:
                result = err
            except BrokenProcessPool:
                self._pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
                result = PlanningError("the planning worker died; the plan was not made, retry")
            finally:
                self._planning = None
            self._queue.put_nowait(_Pending(_PlanDone(result, start, mission), None))

        self._planning = asyncio.get_running_loop().create_task(plan_off_loop())

    def _resolve_waiters(self, kind: str) -> None:
        if kind in ("planned", "failed", "cancelled"):
            waiter = self._waiters.pop(self._mission, None)
            if waiter is not None and not waiter.done():
                waiter.set_result(self.nav.state())

    # -- faults -----------------------------------------------------------------------

    async def _link_lost(self, why: str) -> None:
        if self.link_ok:
            self.link_ok = False
            log.warning("robot link lost: %s", why)
            self.nav.fail(f"robot link lost: {why}")
            self._publish_event("link", f"robot link lost: {why}")
            self._close_run()
        with contextlib.suppress(Exception):
            await self.robot.stop()
        await asyncio.sleep(0.1)

    async def _watch(self) -> None:
        """Stop the robot when the loop has not ticked for ``stall_s``."""
        stalled = False
        while True:
            await asyncio.sleep(self.options.stall_s / 4)
            late = time.monotonic() - self._last_tick_wall > self.options.stall_s
            if late and not stalled:
                stalled = True
                log.warning("navigation loop stalled; stopping the robot")
                with contextlib.suppress(Exception):
                    await self.robot.stop()
                self._publish_event("watchdog", "loop stalled: robot stopped")
            elif not late:
                stalled = False

    # -- telemetry and logs -----------------------------------------------------------

    def _publish_event(self, kind: str, detail: str, t_s: float | None = None) -> None:
        t = t_s if t_s is not None else (self._obs.t_s if self._obs else 0.0)
        self.telemetry.publish({"type": "event", "t_s": t, "kind": kind, "detail": detail})

    def _tick_message(self, obs: Observation, cmd: DriveCommand, s: NavState) -> dict[str, Any]:
        ref = s.reference
        true_pose = getattr(self.robot, "true_pose", None)
        return {
            "type": "tick",
            "seq": self.ticks,
            "wall_s": self._last_tick_wall,
            "t_s": obs.t_s,
            "status": s.status,
            "reason": s.reason,
            "mode": s.mode,
            "pose": _pose(obs.pose),
            "true_pose": _pose(true_pose) if isinstance(true_pose, Pose) else None,
            "reference": {"x": ref.x_m, "y": ref.y_m, "theta": ref.theta_rad} if ref else None,
            "goal": _pose(s.goal) if s.goal else None,
            "error_m": s.error_m,
            "v_mps": obs.v_mps,
            "omega_radps": obs.omega_radps,
            "left_mps": obs.left_mps,
            "right_mps": obs.right_mps,
            "cmd": {"v_mps": cmd.v_mps, "omega_radps": cmd.omega_radps},
            "sonar_m": [r if math.isfinite(r) else None for r in obs.sonar_ranges_m],
            "battery_v": obs.battery_v,
            "stalled": obs.stalled,
            "zone": s.zone,
            "replans": s.replans,
            "estopped": self.estopped,
            "link_ok": self.link_ok,
        }

    def _log_tick(self, obs: Observation, cmd: DriveCommand, s: NavState) -> None:
        assert self._run is not None
        ref = s.reference
        self._run.write(
            {
                "t_s": obs.t_s,
                "status": s.status,
                "ref_x_m": ref.x_m if ref else math.nan,
                "ref_y_m": ref.y_m if ref else math.nan,
                "ref_theta_rad": ref.theta_rad if ref else math.nan,
                "odom_x_m": obs.pose.x,
                "odom_y_m": obs.pose.y,
                "odom_theta_rad": obs.pose.theta,
                "cmd_v_mps": cmd.v_mps,
                "cmd_omega_radps": cmd.omega_radps,
                "left_mps": obs.left_mps,
                "right_mps": obs.right_mps,
                "error_m": s.error_m,
                "zone": s.zone,
                "sonar_m": obs.sonar_ranges_m,
            }
        )

    def _close_run(self) -> None:
        if self._run is not None:
            state = self.nav.state()
            status = state.status if state.status not in ("moving", "planning") else "cancelled"
            self._run.close(status, state.reason)
            self._run = None


_LATER: Literal["later"] = "later"


def warm_up_planners() -> None:
    """Plan once on a tiny map with every planner (loads their compiled code in a worker)."""
    import numpy as np

    from core.planning import PLANNERS, plan

    grid = OccupancyGrid.from_array(np.zeros((40, 40), dtype=bool), 0.1)
    for name in PLANNERS:
        with contextlib.suppress(CargaError):
            plan(grid, (0.5, 0.5, 0.0), (3.5, 3.5, 0.0), name, seed=0)


def _pose(p: Pose) -> dict[str, float]:
    return {"x": p.x, "y": p.y, "theta": p.theta}
