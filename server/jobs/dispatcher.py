"""The dispatcher: one per console, it gives its robot jobs from the shared queue and runs them.

When the robot is idle (at rest, no mission, link up, no e-stop) it claims the highest-priority,
oldest queued job and walks it through its states, each step first written to the store and
then published. Each state is a step that can be repeated, so a console that restarts resumes
a job from the state the store holds (see ``RESUME_STATE``). A failed leg (no path, blocked,
robot fault) is retried ``leg_retries`` times, then the job fails with the reason; an operator
who cancels the robot's mission, e-stops it or gives it another goal ends the job (failed)
instead, so that automation never overrides a person. Below ``battery_min_v`` the dispatcher
takes no job and sends the robot to its dock.

Every job this console works on is held by its :class:`Lease` (a token of this process), which
a heartbeat task renews every ``heartbeat_s``. A console that stops renewing (killed, frozen,
cut off from the database) loses its jobs: once the lease has expired another idle console
takes the job over and resumes it from its current leg. The loser's next change is refused by
the store, and its heartbeat notices the missing renewal; either way it stops its robot and
logs why. A job of this console's id that another live lease holds (a second console with the
same id, or this console's previous process whose lease has not run out) is left alone, and
no new job is taken meanwhile: the robot may still carry that job's load.

Dwell times are robot (simulated) seconds; polling intervals are wall seconds.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from core.catalogue import DEFAULT_PLANNER
from core.errors import CargaError
from core.geometry import Pose
from core.nav.navigator import Avoidance
from server.jobs.errors import JobConflict, JobStoreUnavailable
from server.jobs.events import JobEvents
from server.jobs.lease import HEARTBEAT_S, LEASE_S, LeaseKeeper
from server.jobs.models import Job, JobState, iso
from server.jobs.store import JobStore
from server.jobs.tasks import cancel_and_wait, start_task
from server.runtime import Cancel, GoTo, Runtime

log = logging.getLogger("carga.jobs")
T = TypeVar("T")

#: the robot is at rest below these speeds (ARIA calls 4 mm/s stopped; we allow more)
_REST_MPS = 0.02
_REST_RADPS = 0.05
#: how often (wall seconds) a running leg or dwell looks at the clock and the navigator
_TICK_S = 0.005


@dataclass(frozen=True)
class DispatchOptions:
    """How the dispatcher runs jobs.

    Args:
        robot_id: this console's name in the store (stable across restarts).
        dwell_s: robot seconds at a station before loading/unloading counts as done.
        auto_confirm: end a dwell by itself after ``dwell_s``; ``False`` waits for a confirm.
        leg_retries: failed tries of a leg repeated before the job fails.
        retry_delay_s: robot seconds between tries.
        battery_min_v: below this battery voltage no job is taken and the robot docks.
        battery_resume_v: jobs are taken again from this voltage on (hysteresis).
        poll_s: wall seconds between looks at the queue (and at a running job in the store).
        planner: the planner of job legs.
        avoid: obstacle avoidance of job legs.
        lease_s: wall seconds a claim or a renewal holds a job.
        heartbeat_s: wall seconds between renewals (at most a third of ``lease_s``).
    """

    robot_id: str
    dwell_s: float = 5.0
    auto_confirm: bool = True
    leg_retries: int = 3
    retry_delay_s: float = 2.0
    battery_min_v: float = 11.5
    battery_resume_v: float = 12.0
    poll_s: float = 0.5
    planner: str = DEFAULT_PLANNER
    avoid: Avoidance = "costmap"
    lease_s: float = LEASE_S
    heartbeat_s: float = HEARTBEAT_S


@dataclass(frozen=True)
class _LegFailure:
    why: str
    retry: bool


class _JobChanged(Exception):
    """Someone else (a cancel, another console) changed the job: stop working on it."""

    def __init__(self, job: Job) -> None:
        super().__init__(f"job {job.id} is {job.state}")
        self.job = job


class Dispatcher:
    """Runs this console's robot through the jobs of ``store``.

    Args:
        store: the job store (possibly shared with other consoles).
        runtime: this console's navigation runtime.
        events: where job changes are published.
        options: see :class:`DispatchOptions`.
    """

    def __init__(
        self, store: JobStore, runtime: Runtime, events: JobEvents, options: DispatchOptions
    ) -> None:
        self.store = store
        self.runtime = runtime
        self.events = events
        self.options = options
        self.completed: list[int] = []  # ids of the jobs this console delivered, in order
        self.current: Job | None = None
        self._keeper = LeaseKeeper(store, options.lease_s, options.heartbeat_s,
                                   self._renewed, self._lapsed)  # fmt: skip
        self.lease = self._keeper.lease
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        self._held_logged: set[int] = set()
        self._resume_why = "after a restart"
        self._docking = False
        self._target: Pose | None = None

    # -- lifecycle ----------------------------------------------------------------------

    def start(self) -> None:
        """Start dispatching (first resuming the jobs this console had in progress) and the
        lease heartbeat."""
        if self._task is None:
            self._task = start_task(self._run(), "carga-dispatcher")
            self._keeper.start()

    async def stop(self) -> None:
        """Stop dispatching; a job in progress stays in its state, released to be resumed by
        this console id at once (by others when its lease expires)."""
        if self._task is not None:
            task, self._task = self._task, None
            await cancel_and_wait(task)
        await self._keeper.stop()

    def wake(self) -> None:
        """Look at the queue (and at the running job) now rather than at the next poll."""
        self._wake.set()

    # -- the loop -----------------------------------------------------------------------

    async def _run(self) -> None:
        while True:
            try:
                job = await self._next_job()
                if job is None:
                    await self._pause(self.options.poll_s)
                else:
                    await self._carry(job)
            except Exception as err:
                if isinstance(err, JobStoreUnavailable):
                    log.warning("jobs database unavailable (%s); retrying", err)
                else:
                    log.exception("dispatcher error; resuming the job in progress")
                self._resume_why = f"after an error ({type(err).__name__}: {err})"
                await self._pause(4 * self.options.poll_s)

    async def _next_job(self) -> Job | None:
        """This console's jobs in progress first, then (robot idle) another console's whose
        lease expired, then the queue."""
        robot = self.options.robot_id
        takeable, held = await self._db(self.store.resumable, robot, self.lease)
        self._log_held(held)
        own = [j for j in takeable if j.robot == robot]
        if own:
            return await self._take(own[0])
        if held or not self._robot_idle() or await self._battery_low():
            return None
        for job in takeable:
            taken = await self._take(job)
            if taken is not None:
                return taken
        claimed = await self._db(self.store.claim, robot, None, self.lease)
        if claimed is not None:
            self.events.job_changed(claimed, f"claimed by {robot}")
        return claimed

    async def _take(self, job: Job) -> Job | None:
        """Hold ``job`` by this console's lease where it resumes; ``None`` if someone else
        got there first."""
        try:
            new = await self._db(self.store.take_over, job.id, self.options.robot_id,
                                 self.lease, self._resume_why)  # fmt: skip
        except JobConflict as err:
            log.info("dispatcher: not taking job %d: %s", job.id, err)
            return None
        self.events.job_changed(new, new.history[-1].detail)
        return new

    def _log_held(self, held: list[Job]) -> None:
        """Say once per job why this console leaves a job of its own id alone."""
        for job in held:
            if job.id not in self._held_logged:
                self._held_logged.add(job.id)
                self._event(
                    f"job {job.id} ({job.state}) of console id {job.robot!r} is held by another "
                    f"running console until {iso(job.lease_expires_s)}: if this console just "
                    "restarted it resumes the job when that lease expires, taking no new job "
                    "meanwhile; if not, two consoles share this id: give each its own "
                    "CARGA_CONSOLE_ID"
                )

    async def _carry(self, job: Job) -> None:
        self.current = job
        try:
            while not job.final:
                job = await self._step(job)
        except _JobChanged as changed:
            job = changed.job
            if not job.final and not job.held_by(self.lease):
                log.warning("dispatcher: job %d was taken over by %s (lease generation %d): "
                            "this console's lease lapsed; stopping the robot", job.id,
                            job.robot, job.lease_generation)  # fmt: skip
            await self._stop_robot_if_ours()
            self._target = None
        finally:
            self.current = None
        if job.final:
            self._target = None
        if job.final:
            with contextlib.suppress(ValueError):
                await self.runtime.robot.set_payload(0.0)
        if job.state == "done":
            self.completed.append(job.id)

    async def _step(self, job: Job) -> Job:
        s = job.spec
        if job.state == "assigned":
            return await self._set(job, "to_pickup", f"driving to {s.pickup}")
        if job.state == "to_pickup":
            return await self._leg(job, s.pickup, "loading", f"at {s.pickup}: loading")
        if job.state == "loading":
            await self._dwell(job)
            await self.runtime.robot.set_payload(s.payload_kg)
            return await self._set(
                job, "to_dropoff", f"loaded {s.payload_kg:g} kg; driving to {s.dropoff}"
            )
        if job.state == "to_dropoff":
            await self.runtime.robot.set_payload(s.payload_kg)  # again after a restart
            return await self._leg(job, s.dropoff, "unloading", f"at {s.dropoff}: unloading")
        if job.state == "unloading":
            await self._dwell(job)
            await self.runtime.robot.set_payload(0.0)
            return await self._set(job, "done", f"delivered to {s.dropoff}")
        raise AssertionError(f"no step from {job.state}")

    # -- legs -----------------------------------------------------------------------------

    async def _leg(self, job: Job, station: str, then: JobState, detail: str) -> Job:
        leg = f"the leg to {station}"
        grid = self.runtime.grid
        if station not in grid.stations:
            why = f"station {station!r} is not on the active map {grid.name!r}"
            return await self._set(job, "failed", f"{leg}: {why}", reason=why)
        failure = await self._drive(job, Pose(*grid.stations[station]))
        if failure is None:
            return await self._set(job, then, detail, attempts=0)
        tries = job.attempts + 1
        if not failure.retry:
            why = f"{leg} ended: {failure.why}"
            return await self._set(job, "failed", why, reason=why)
        if tries > self.options.leg_retries:
            why = f"{leg} failed {tries} times; last: {failure.why}"
            return await self._set(job, "failed", why, reason=why)
        job = await self._set(
            job, job.state, f"try {tries} of {self.options.leg_retries + 1} of {leg} failed "
            f"({failure.why}); trying again", attempts=tries,
        )  # fmt: skip
        await self._wait_robot_s(job, self.options.retry_delay_s)
        return job

    async def _drive(self, job: Job, goal: Pose) -> _LegFailure | None:
        """Drive to ``goal``; ``None`` on arrival."""
        obs = self.runtime.observation
        tolerance = self.runtime.defaults.goal_tolerance_m
        if obs is not None and math.hypot(obs.pose.x - goal.x, obs.pose.y - goal.y) <= tolerance:
            return None  # already there (a job that starts where the last one ended)
        self._target = goal
        overrides = {"planner": self.options.planner, "avoid": self.options.avoid}
        try:
            await self.runtime.submit(GoTo(goal, None, overrides))
        except CargaError as err:
            return _LegFailure(f"{err.kind}: {err}", retry=True)
        except TimeoutError:
            return _LegFailure("the navigation loop did not answer in time", retry=True)
        next_check = time.monotonic() + self.options.poll_s
        while True:
            s = self.runtime.state()
            if s.goal is None or math.hypot(s.goal.x - goal.x, s.goal.y - goal.y) > 1e-6:
                return _LegFailure("the robot was given another mission", retry=False)
            if s.status == "arrived":
                self._target = None
                return None
            if s.status == "failed":
                return _LegFailure(s.reason or "navigation failed", retry=True)
            if s.status == "cancelled":
                return _LegFailure(s.reason or "navigation cancelled", retry=False)
            woken = await self._pause(_TICK_S)
            if woken or time.monotonic() >= next_check:
                await self._check(job)
                next_check = time.monotonic() + self.options.poll_s

    async def _dwell(self, job: Job) -> None:
        """Wait at the station for a confirmation or, by default, ``dwell_s`` robot seconds."""
        end = self._robot_s() + self.options.dwell_s
        # no confirmation can predate the dwell (the store refuses one before it), so the
        # first look at the store waits a poll
        check_now, next_check = False, time.monotonic() + self.options.poll_s
        while True:
            if check_now or time.monotonic() >= next_check:
                if (await self._check(job)).confirmed == job.state:
                    return
                next_check = time.monotonic() + self.options.poll_s
            if self.options.auto_confirm and self._robot_s() >= end:
                return
            check_now = await self._pause(_TICK_S)

    async def _wait_robot_s(self, job: Job, duration_s: float) -> None:
        end = self._robot_s() + duration_s
        next_check = time.monotonic() + self.options.poll_s
        while self._robot_s() < end:
            woken = await self._pause(_TICK_S)
            if woken or time.monotonic() >= next_check:
                await self._check(job)
                next_check = time.monotonic() + self.options.poll_s

    async def _check(self, job: Job) -> Job:
        """The job as stored; :class:`_JobChanged` if its state moved under us."""
        current = await self._db(self.store.get, job.id)
        if current.state != job.state or not current.held_by(self.lease):
            raise _JobChanged(current)
        return current

    async def _stop_robot_if_ours(self) -> None:
        s, target = self.runtime.state(), self._target
        if target is None or s.status not in ("planning", "moving") or s.goal is None:
            return
        if math.hypot(s.goal.x - target.x, s.goal.y - target.y) <= 1e-6:
            with contextlib.suppress(CargaError, TimeoutError):
                await self.runtime.submit(Cancel())

    # -- the lease ------------------------------------------------------------------------

    def _renewed(self, held: list[int]) -> None:
        current = self.current
        if current is not None and not current.final and current.id not in held:
            self.wake()  # the next look at the store finds the job gone, and stops the robot

    async def _lapsed(self, late_s: float) -> None:
        if self._target is not None:
            self._event(f"jobs lease lapsed ({late_s:.0f} s without the database): stopping "
                        "the robot; another console may take the job over")  # fmt: skip
            await self._stop_robot_if_ours()
            self._target = None

    # -- robot state ----------------------------------------------------------------------

    def _robot_idle(self) -> bool:
        rt = self.runtime
        obs = rt.observation
        if obs is None or not rt.link_ok or rt.estopped:
            return False
        if abs(obs.v_mps) > _REST_MPS or abs(obs.omega_radps) > _REST_RADPS:
            return False  # e.g. teleoperated
        return rt.state().status not in ("planning", "moving")

    async def _battery_low(self) -> bool:
        obs = self.runtime.observation
        volts = obs.battery_v if obs is not None else math.nan
        if not math.isfinite(volts):
            return False
        o = self.options
        if self._docking and volts >= o.battery_resume_v:
            self._docking = False
            self._event(f"battery {volts:.1f} V: taking jobs again")
        elif not self._docking and volts < o.battery_min_v:
            self._docking = True
            await self._go_dock(volts)
        return self._docking

    async def _go_dock(self, volts: float) -> None:
        grid = self.runtime.grid
        docks = [n for n, k in grid.station_kinds.items() if k == "dock" and n in grid.stations]
        why = f"battery {volts:.1f} V is below {self.options.battery_min_v:.1f} V: taking no jobs"
        if not docks:
            self._event(f"{why}; the map has no dock station to send the robot to")
            return
        self._event(f"{why}; driving to {docks[0]}")
        overrides = {"planner": self.options.planner, "avoid": self.options.avoid}
        try:
            await self.runtime.submit(GoTo(Pose(*grid.stations[docks[0]]), None, overrides))
        except CargaError as err:
            self._event(f"cannot drive to {docks[0]}: {err}")

    # -- helpers --------------------------------------------------------------------------

    async def _set(self, job: Job, to: JobState, detail: str, **fields: Any) -> Job:
        try:
            new = await self._db(
                self.store.transition, job.id, to, detail,
                robot=self.options.robot_id, expect=job.state, lease=self.lease, **fields,
            )  # fmt: skip
        except JobConflict:
            raise _JobChanged(await self._db(self.store.get, job.id)) from None
        self.events.job_changed(new, detail)
        return new

    async def _db(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        return await asyncio.to_thread(fn, *args, **kwargs)

    async def _pause(self, wall_s: float) -> bool:
        """Sleep up to ``wall_s``; ``True`` if :meth:`wake` cut it short."""
        # not asyncio.wait_for: on Python 3.11 it swallows a cancel that meets a wake-up
        try:
            async with asyncio.timeout(wall_s):
                await self._wake.wait()
        except TimeoutError:
            return False
        self._wake.clear()
        return True

    def _robot_s(self) -> float:
        obs = self.runtime.observation
        return obs.t_s if obs is not None else 0.0

    def _event(self, detail: str) -> None:
        log.info("dispatcher: %s", detail)
        message = {"type": "event", "t_s": self._robot_s(), "kind": "dispatch", "detail": detail}
        self.runtime.telemetry.publish(message)
