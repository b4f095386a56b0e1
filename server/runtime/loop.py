"""The live navigation loop: one asyncio task owns the navigator and the robot.

Every outside input (REST, WebSocket, GUI, VDA 5050) becomes a request on one queue. A reader
task asks the robot for one report after another and leaves the newest for the loop task, which
wakes for each report, request and finished plan alike and handles requests first, as soon as
they arrive (a goal starts planning at once and its plan is taken at once, so the first command
goes out with the next report). At each report the loop steps
:class:`core.nav.navigator.Navigator` (whose localizer moves the odometric report onto the
map), sends the command, logs the tick and publishes telemetry. Planning runs in a worker
(:mod:`server.runtime.planning`), run logs in a writer thread (:mod:`server.runtime.runs`) and
map changes are prepared in a thread, so the loop never blocks. A watchdog stops the robot when
the loop stalls; while the robot link is down, requests that would move the robot are refused
at once, and requests whose caller has gone are dropped.

The loop runs once per robot report: the simulated robot reports every ``1 / loop_hz`` of
simulated time; a real P3-DX sends its SIP every 100 ms.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections import deque
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any, Literal

from core.errors import RobotLinkError
from core.geometry import Pose
from core.localization.base import Localizer, OdometryLocalizer, PoseEstimate, PoseSpread
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation
from core.nav.navigator import Navigator, NavigatorConfig, NavState
from core.nav.warmup import warm_up_navigation
from core.planning import PlanResult
from core.planning.base import check_pose_on_map
from core.robot import P3DX, RobotModel
from server.broadcast import Broadcast
from server.robots import Robot
from server.runlog import RunStore
from server.runtime.missions import Missions
from server.runtime.options import RuntimeOptions
from server.runtime.planning import OneOffPlans, PlanQuery, PlanWorker
from server.runtime.requests import (
    MOVES_ROBOT,
    LocalizerFactory,
    Pending,
    Request,
    SetPose,
)
from server.runtime.runs import RunRecorder
from server.runtime.supervision import Watchdog
from server.runtime.telemetry import EventMessage, TickMessage, to_wire

log = logging.getLogger("carga.runtime")

_LATER: Literal["later"] = "later"  # the reply comes later (a plan, a map being prepared)
#: How long the loop waits before asking a link that is down for a report again.
LINK_RETRY_S = 0.1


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
        nav = Navigator(
            grid,
            model,
            self.defaults,
            cycle_s=1.0 / self.options.loop_hz,
            localizer=localizer if localizer is not None else OdometryLocalizer(initial_pose),
        )
        self.runs = RunStore(data_dir / "runs", keep=self.options.runs_keep)
        #: the stream of telemetry in its wire form (see :mod:`server.runtime.telemetry`)
        self.telemetry: Broadcast[dict[str, Any]] = Broadcast(backlog=64)
        self.last_tick: TickMessage | None = None
        self.link_ok = False
        self.link_detail = "not connected yet"
        self.ticks = 0
        self.tick_wall_s: deque[float] = deque(maxlen=2000)  # wall time of recent ticks
        self._queue: asyncio.Queue[Pending] = asyncio.Queue()
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        self._watchdog: asyncio.Task[None] | None = None
        self._reader: asyncio.Task[None] | None = None
        self._report: Observation | RobotLinkError | None = None  # the newest, not yet ticked
        self._obs: Observation | None = None
        recorder = RunRecorder(self.runs, self._run_log_failed)
        planner = PlanWorker(self.options.planning)
        #: dry-run plans (``POST /plan``), in workers of their own
        self.one_off = OneOffPlans(self.options.planning)
        self.missions = Missions(
            nav, robot, model, self.defaults, planner, recorder, localizer_factory,
            self._publish_event, self._post,
        )  # fmt: skip
        self.watchdog = Watchdog(
            robot,
            self.options.stall_s,
            lambda: self._publish_event("watchdog", "loop stalled: robot stopped"),
        )

    @property
    def nav(self) -> Navigator:
        """The navigator (owned by the loop task: read it, never drive it from elsewhere)."""
        return self.missions.nav

    @property
    def estopped(self) -> bool:
        """The robot is emergency-stopped (until a :class:`Reset`)."""
        return self.missions.estopped

    @property
    def grid(self) -> OccupancyGrid:
        """The map navigation runs on."""
        return self.nav.grid

    # -- lifecycle --------------------------------------------------------------------

    async def start(self) -> None:
        """Compile the loop's kernels, start the planning workers (the mission's and the one-off
        plans'), connect the robot, start the loop and the watchdog (a first tick that compiled
        would stall past the watchdog)."""
        await asyncio.gather(
            asyncio.to_thread(warm_up_navigation, self.model, self.nav.defaults, self.nav.cycle_s),
            self.missions.planner.start(),
            self.one_off.start(),
        )
        await self.robot.connect()
        self.link_ok, self.link_detail = True, ""
        self._task = asyncio.create_task(self._loop(), name="carga-runtime")
        self._reader = asyncio.create_task(self._pump(), name="carga-robot-reports")
        self._watchdog = asyncio.create_task(self.watchdog.run(), name="carga-watchdog")

    async def stop(self) -> None:
        """Stop the robot, the loop and the watchdog, and close the robot."""
        for task in (self._watchdog, self._reader, self._task):
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
        await self.missions.close()
        await self.missions.planner.close()
        await self.one_off.close()
        with contextlib.suppress(Exception):
            await self.robot.stop()
        self.missions.close_run()
        await asyncio.to_thread(self.missions.recorder.shutdown)
        await self.robot.close()
        self.telemetry.close()

    async def submit(self, request: Request, timeout_s: float = 30.0) -> Any:
        """Hand a request to the loop and wait for its answer (raises what the loop raised).

        Refused at once (:class:`RobotLinkError`) when the loop is not running, and for a
        request that moves the robot while the link is down. A caller that gives up (its
        timeout, a cancelled task) takes its request back: the loop drops it unapplied.
        """
        if self._task is None or self._task.done():
            raise RobotLinkError("the navigation loop is not running")
        if isinstance(request, MOVES_ROBOT) and not self.link_ok:
            raise RobotLinkError(self._link_refusal())
        reply: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._post(Pending(request, reply))
        return await asyncio.wait_for(reply, timeout_s)

    def _post(self, pending: Pending) -> None:
        """Queue a request for the loop and wake it."""
        self._queue.put_nowait(pending)
        self._wake.set()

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
        under way replans from there. Returns the estimate after it.

        Raises OutOfMap or StartOccupied (saying where the nearest free cell is) when the pose
        is off the map or inside a mapped obstacle: the robot cannot stand there."""
        check_pose_on_map(self.grid, pose, "pose")
        result: PoseEstimate = await self.submit(SetPose(pose, spread))
        return result

    async def plan_once(self, query: PlanQuery) -> PlanResult:
        """Plan ``query`` in a one-off worker, off the loop, without moving the robot.

        At most :data:`~server.runtime.planning.PLAN_SLOTS` at once; cancelling the call (its
        caller went away) ends the worker's search. Raises InvalidOption (a bound broken,
        before any work), PlanSlotsBusy, or the planning error (NoPath, StartOccupied…;
        PlannerFailed for a crash, a dead worker or the deadline)."""
        return await self.one_off.plan(query)

    def subscribe(self) -> AsyncIterator[dict[str, Any]]:
        """Telemetry messages from now on (ticks and events, in their wire form; read them
        with :func:`server.runtime.telemetry.from_wire`)."""
        return self.telemetry.subscribe()

    # -- the loop ---------------------------------------------------------------------

    async def _loop(self) -> None:
        """Wake for each request, finished plan and robot report; handle requests first."""
        while True:
            await self._wake.wait()
            self._wake.clear()
            self._serve()
            report, self._report = self._report, None
            if report is None:
                continue
            try:
                if isinstance(report, RobotLinkError):
                    raise report
                await self._tick(report)
                self._serve()  # requests that waited for the first report
            except RobotLinkError as err:
                await self._link_lost(str(err))
            except Exception as err:  # a bug must not take the robot's only driver down
                log.exception("navigation tick failed")
                self.missions.internal_error(err)
                with contextlib.suppress(Exception):
                    await self.robot.stop()

    async def _pump(self) -> None:
        """Ask the robot for one report after another and leave the newest for the loop (or
        why none came). It asks again at once, so no report is missed while the loop works."""
        while True:
            try:
                self._report = await self.robot.next_observation(self.options.link_timeout_s)
            except RobotLinkError as err:
                self._report = err
            except Exception as err:  # a backend bug: as good as a lost link, and logged
                log.exception("reading the robot failed")
                self._report = RobotLinkError(f"the robot backend failed: {err}")
            self._wake.set()
            if isinstance(self._report, RobotLinkError):
                await asyncio.sleep(LINK_RETRY_S)

    async def _tick(self, obs: Observation) -> None:
        if not self.link_ok:
            self.link_ok, self.link_detail = True, ""
            self._publish_event("link", "robot link restored")
        # requests see the report moved onto the map by the latest correction; the step then
        # localizes it anew
        self._obs = self.nav.to_map(obs)
        cmd = self.missions.command(obs)
        obs = self.nav.observation or self._obs
        self._obs = obs
        if not self.estopped:
            await self.robot.drive(cmd.v_mps, cmd.omega_radps)
        self._after_tick(obs, cmd)
        self.nav.refine()  # the kidnap test, once the command is out (telemetry queued)

    def _after_tick(self, obs: Observation, cmd: DriveCommand) -> None:
        self.ticks += 1
        now = time.monotonic()
        self.watchdog.ticked(now)
        self.tick_wall_s.append(now)
        state = self.nav.state()
        true_pose = getattr(self.robot, "true_pose", None)
        true_pose = true_pose if isinstance(true_pose, Pose) else None
        recorder = self.missions.recorder
        if recorder.recording:
            recorder.write(obs, cmd, state, true_pose)
            if state.status not in ("moving", "planning"):
                self.missions.close_run()
        self.missions.publish_nav_events()
        if self.ticks % self.options.telemetry_every == 0:
            o = self.options
            cloud = None
            if o.cloud_max > 0 and self.ticks % o.cloud_every == 0:
                cloud = self.nav.localizer.particles(o.cloud_max)
            tick = TickMessage.of(
                self.ticks, now, obs, cmd, state, true_pose=true_pose,
                estopped=self.estopped, link_ok=self.link_ok, particles=cloud,
            )  # fmt: skip
            self.last_tick = tick
            self.telemetry.publish(to_wire(tick))

    # -- requests ---------------------------------------------------------------------

    def _serve(self) -> None:
        """Handle every queued request (once the robot has reported: they need its pose)."""
        obs = self._obs
        if obs is None or self._queue.empty():
            return
        link_down = None if self.link_ok else self._link_refusal()
        while not self._queue.empty():
            self.missions.handle(self._queue.get_nowait(), obs, link_down)
        self.missions.plan_pending()
        self.missions.publish_nav_events()

    # -- faults -----------------------------------------------------------------------

    def _link_refusal(self) -> str:
        return (
            f"the robot link is down ({self.link_detail or 'no reports'}); the console "
            "reconnects by itself: retry once GET /robot says connected"
        )

    async def _link_lost(self, why: str) -> None:
        self.link_detail = why
        if self.link_ok:
            self.link_ok = False
            log.warning("robot link lost: %s", why)
            self._publish_event("link", f"robot link lost: {why}")
            self.missions.link_lost(why)
        with contextlib.suppress(Exception):
            await self.robot.stop()

    # -- telemetry and logs -----------------------------------------------------------

    def _publish_event(self, kind: str, detail: str, t_s: float | None = None) -> None:
        t = t_s if t_s is not None else (self._obs.t_s if self._obs else 0.0)
        log.info("event %s at t=%.2f s: %s", kind, t, detail)  # the console's log keeps them
        self.telemetry.publish(to_wire(EventMessage(t, kind, detail)))

    def _run_log_failed(self, why: str) -> None:
        self._publish_event("runlog", f"{why}; the mission goes on")
