"""Planning off the control loop: one worker (a process by default), cancellable.

A thread would share the interpreter lock with the loop, and a pure-Python planner would
starve it, so the default worker is a process of its own. Whatever planning raises reaches the
loop as an error for that plan: a planner's own :class:`~core.errors.PlanningError` as it is,
anything else (a bug, ``MemoryError``, a dead worker) as :class:`PlannerFailed`, so a mission
never waits for a plan that will not come. Cancelling a plan in a worker process ends that
process (a new one starts), so the next goal does not queue behind an abandoned search.

One-off plans (``POST /plan``, :class:`OneOffPlans`) run in worker processes of their own,
at most :data:`PLAN_SLOTS` at once, so a dry run never delays a mission's plan; the same
rules hold for them (every failure a planning error, a cancelled plan ends its process). Their
workers start and load the planners with the runtime, and a worker that was ended is replaced
and warmed at once: a worker that starts imports and loads compiled code for seconds of CPU,
which on a small machine starved the loop and the REST answers while the console served.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Literal

from core.errors import CargaError, PlanningError
from core.maps.grid import OccupancyGrid
from core.nav.navigator import ReplanRequest, compute_plan
from core.planning import PlanResult, plan, planner_spec
from core.planning.params import MAX_TIME_LIMIT_S

log = logging.getLogger("carga.runtime.planning")

PlanningMode = Literal["process", "thread"]


class PlannerFailed(PlanningError):
    """Planning raised what no planner raises on purpose (a bug, memory, a dead worker); the
    mission fails rather than retrying."""


class PlanSlotsBusy(CargaError, RuntimeError):
    """Every one-off planning slot is taken; retry when a plan has finished."""


#: Told the outcome of a plan: the result or the error, and whether planning crashed.
PlanCallback = Callable[[PlanResult | CargaError, bool], None]

#: One-off plans made at once (one per core of the machine the console is sized for); more
#: are refused at once instead of queueing processes that each hold a planner's memory.
PLAN_SLOTS = 2
#: A one-off plan still running after this long is ended (a planner's own budget stops it at
#: MAX_TIME_LIMIT_S; the rest is for the worker to start and the map to travel to it).
ONE_OFF_DEADLINE_S = 2 * MAX_TIME_LIMIT_S


def failure_of(err: BaseException, planner: str) -> CargaError:
    """The planning error that reports ``err``, raised while ``planner`` planned.

    carga's own errors (``NoPath``, ``StartOccupied``…) are kept; anything else (a dead
    worker, ``MemoryError``, a bug) becomes :class:`PlannerFailed` naming what failed.
    """
    if isinstance(err, CargaError):
        return err
    if isinstance(err, BrokenProcessPool):
        return PlannerFailed(
            f"the planning worker died while {planner!r} planned; no path was made"
        )
    if isinstance(err, MemoryError):
        return PlannerFailed(
            f"planner {planner!r} ran out of memory (MemoryError: {err}); lower "
            "options.iterations or options.time_limit_s (GET /planners lists their limits)"
        )
    return PlannerFailed(
        f"planner {planner!r} failed with {type(err).__name__}: {err}; no path was made "
        "(a fault of carga, not of the request: report it with the request body)"
    )


def warm_up_planners() -> None:
    """Plan once on a tiny map with every planner (loads their compiled code in a worker)."""
    import numpy as np

    from core.planning import PLANNERS, plan

    grid = OccupancyGrid.from_array(np.zeros((40, 40), dtype=bool), 0.1)
    for name in PLANNERS:
        with contextlib.suppress(CargaError):
            plan(grid, (0.5, 0.5, 0.0), (3.5, 3.5, 0.0), name, seed=0)
        if PLANNERS[name].capabilities.supports_dubins:
            with contextlib.suppress(CargaError):
                plan(grid, (0.5, 0.5, 0.0), (3.5, 3.5, 0.0), name, seed=0, steering="dubins")


def _new_pool() -> ProcessPoolExecutor:
    return ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))


def _end_pool(pool: ProcessPoolExecutor) -> None:
    """End a worker pool now, mid-search if need be (its processes are terminated)."""
    for process in list((pool._processes or {}).values()):
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


async def _warm(pool: ProcessPoolExecutor) -> None:
    """Load the planners in ``pool``'s worker (a no-op if it is ended first)."""
    try:
        await asyncio.get_running_loop().run_in_executor(pool, warm_up_planners)
    except (BrokenProcessPool, RuntimeError):
        pass  # ended or shut down before it was warm: the next plan replaces it
    except Exception:
        log.exception("warming up a planning worker failed")


def _pids(pool: ProcessPoolExecutor | None) -> tuple[int, ...]:
    return () if pool is None else tuple((pool._processes or {}).keys())


class PlanWorker:
    """Runs one plan at a time off the loop and tells a callback on the loop how it went.

    Args:
        mode: ``process`` (a worker process) or ``thread``.
    """

    def __init__(self, mode: PlanningMode = "process") -> None:
        self.mode = mode
        self._pool: ProcessPoolExecutor | None = None
        self._task: asyncio.Task[None] | None = None
        self._warm: asyncio.Task[None] | None = None

    @property
    def busy(self) -> bool:
        """A plan is being made."""
        return self._task is not None and not self._task.done()

    @property
    def worker_pids(self) -> tuple[int, ...]:
        """Process ids of the planning worker (empty in thread mode or before it spawned)."""
        return _pids(self._pool)

    async def start(self) -> None:
        """Start the worker and load the planners in it before a goal comes."""
        if self.mode == "process":
            self._pool = _new_pool()
            await asyncio.get_running_loop().run_in_executor(self._pool, warm_up_planners)

    def plan(self, request: ReplanRequest, done: PlanCallback) -> None:
        """Plan ``request``; ``done(result, crashed)`` is called on the loop when it ends
        (not if the plan is cancelled first)."""
        self.cancel()
        self._task = asyncio.get_running_loop().create_task(
            self._run(request, done), name="carga-plan"
        )

    async def _run(self, request: ReplanRequest, done: PlanCallback) -> None:
        crashed = False
        try:
            result: PlanResult | CargaError = await self._compute(request)
        except asyncio.CancelledError:
            raise
        except PlanningError as err:
            result = err
        except CargaError as err:  # a bad option the catalogue let through: this plan's fault
            result = err
        except BrokenProcessPool as err:
            self._pool = _new_pool() if self.mode == "process" else None
            result, crashed = failure_of(err, request.planner), True
        except Exception as err:
            log.exception("planning failed")
            result, crashed = failure_of(err, request.planner), True
        done(result, crashed)

    async def _compute(self, request: ReplanRequest) -> PlanResult:
        if self._pool is not None:
            loop = asyncio.get_running_loop()
            return await loop.run_in_executor(self._pool, compute_plan, request)
        return await asyncio.to_thread(compute_plan, request)

    def cancel(self) -> bool:
        """Drop the plan being made, if any; in a worker process the search is ended (the
        process is replaced). Returns whether a plan was running."""
        task, self._task = self._task, None
        if task is None or task.done():
            return False
        task.cancel()
        if self._pool is not None:
            self._replace_pool()
        return True

    def _replace_pool(self) -> None:
        """End the worker process mid-search and start a fresh one, warmed up off the loop."""
        old, self._pool = self._pool, _new_pool()
        if old is not None:
            _end_pool(old)
        pool = self._pool
        loop = asyncio.get_running_loop()
        self._warm = loop.create_task(_warm(pool), name="carga-plan-warm-up")

    async def close(self) -> None:
        """Cancel any plan and stop the worker."""
        for task in (self._task, self._warm):
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
        self._task = self._warm = None
        if self._pool is not None:
            _end_pool(self._pool)
            self._pool = None


@dataclass(frozen=True)
class PlanQuery:
    """A one-off plan, as :func:`core.planning.plan` takes it.

    Args:
        grid: the map (inflated by ``options["inflate_m"]`` before planning).
        start: (x, y) or (x, y, θ) in m and rad; without θ the heading is free.
        goal: (x, y) or (x, y, θ).
        planner: a planner of the catalogue.
        options: the planner's options (checked against its bounds).
    """

    grid: OccupancyGrid
    start: tuple[float, ...]
    goal: tuple[float, ...]
    planner: str
    options: Mapping[str, Any]


def plan_query(query: PlanQuery) -> PlanResult:
    """Plan ``query`` (what a one-off worker runs)."""
    return plan(query.grid, query.start, query.goal, query.planner, **dict(query.options))


class OneOffPlans:
    """One-off plans, each in a worker of its own, at most ``slots`` at once.

    A request over a bound is refused before a slot is taken; a request beyond the slots is
    refused at once (:class:`PlanSlotsBusy`). Cancelling a plan (its caller went away) ends
    its worker process; a new one starts with the next plan. In thread mode a cancelled plan
    keeps its slot until the thread has finished (a thread cannot be ended).

    Args:
        mode: ``process`` (worker processes, started with their first plan) or ``thread``.
        slots: plans made at once.
        deadline_s: a plan still running after this long is ended and reported as failed.
    """

    def __init__(
        self,
        mode: PlanningMode = "process",
        slots: int = PLAN_SLOTS,
        deadline_s: float = ONE_OFF_DEADLINE_S,
    ) -> None:
        self.mode, self.slots, self.deadline_s = mode, slots, deadline_s
        self._lanes: list[ProcessPoolExecutor | None] = [None] * slots
        self._free: list[int] = list(range(slots))
        self._threads = 0  # thread-mode plans still running
        self._warming: set[asyncio.Task[None]] = set()
        self._started = False

    async def start(self) -> None:
        """Start every worker and load the planners in it (process mode), so the first plans
        and the console's answers meanwhile do not wait for a worker's start."""
        self._started = True
        if self.mode == "process":
            pools = [self._new_lane(lane) for lane in range(self.slots)]
            await asyncio.gather(*(_warm(pool) for pool in pools))

    def _new_lane(self, lane: int) -> ProcessPoolExecutor:
        pool = self._lanes[lane] = _new_pool()
        return pool

    def _replace_lane(self, lane: int) -> None:
        """Give ``lane`` (whose worker was ended) a fresh worker, warmed off the loop."""
        if not self._started:
            return  # never started: the next plan starts its worker
        task = asyncio.get_running_loop().create_task(
            _warm(self._new_lane(lane)), name="carga-one-off-warm-up"
        )
        self._warming.add(task)
        task.add_done_callback(self._warming.discard)

    @property
    def busy_pids(self) -> tuple[int, ...]:
        """Process ids of the workers making a plan now (empty in thread mode)."""
        busy = set(range(self.slots)) - set(self._free)
        return tuple(pid for k in sorted(busy) for pid in _pids(self._lanes[k]))

    @property
    def running(self) -> int:
        """Plans being made now (in thread mode, also cancelled ones not yet finished)."""
        return self.slots - len(self._free) if self.mode == "process" else self._threads

    @property
    def worker_pids(self) -> tuple[int, ...]:
        """Process ids of the one-off workers alive now (empty in thread mode)."""
        return tuple(pid for lane in self._lanes for pid in _pids(lane))

    async def plan(self, query: PlanQuery) -> PlanResult:
        """Plan ``query`` in a free slot and return the result.

        Raises:
            InvalidOption: an unknown planner or an option out of its bounds (no slot taken).
            PlanSlotsBusy: every slot is taken.
            PlanningError: the planner's own failure (NoPath, StartOccupied…) as it is;
                anything else, a dead worker or the deadline as :class:`PlannerFailed`.
        """
        planner_spec(query.planner).options(query.options)
        if self.running >= self.slots:
            raise PlanSlotsBusy(
                f"{self.slots} plans are being made already; retry when one has finished"
            )
        try:
            async with asyncio.timeout(self.deadline_s):
                if self.mode == "thread":
                    return await self._in_thread(query)
                return await self._in_process(query)
        except CargaError:
            raise
        except TimeoutError as err:
            raise PlannerFailed(
                f"planner {query.planner!r} did not finish within {self.deadline_s:g} s and "
                "was ended; lower options.iterations or options.time_limit_s"
            ) from err
        except Exception as err:
            if not isinstance(err, BrokenProcessPool):
                log.exception("one-off plan with %r failed", query.planner)
            raise failure_of(err, query.planner) from err

    async def _in_thread(self, query: PlanQuery) -> PlanResult:
        self._threads += 1
        future = asyncio.get_running_loop().run_in_executor(None, plan_query, query)

        def finished(_: object) -> None:
            self._threads -= 1

        future.add_done_callback(finished)
        return await asyncio.shield(future)

    async def _in_process(self, query: PlanQuery) -> PlanResult:
        lane = self._free.pop()
        pool = self._lanes[lane]
        if pool is None:
            pool = self._lanes[lane] = _new_pool()
        try:
            return await asyncio.get_running_loop().run_in_executor(pool, plan_query, query)
        except (asyncio.CancelledError, BrokenProcessPool):
            # cancelled, past the deadline or crashed: the worker is ended (and replaced), so
            # no abandoned search holds a core or a slot
            self._lanes[lane] = None
            _end_pool(pool)
            self._replace_lane(lane)
            raise
        finally:
            self._free.append(lane)

    async def close(self) -> None:
        """End every worker (plans being made are dropped)."""
        self._started = False
        for task in list(self._warming):
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for k, pool in enumerate(self._lanes):
            if pool is not None:
                _end_pool(pool)
            self._lanes[k] = None
