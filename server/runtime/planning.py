"""Planning off the control loop: one worker (a process by default), cancellable.

A thread would share the interpreter lock with the loop, and a pure-Python planner would
starve it, so the default worker is a process of its own. Whatever planning raises reaches the
loop as an error for that plan: a planner's own :class:`~core.errors.PlanningError` as it is,
anything else (a bug, ``MemoryError``, a dead worker) as :class:`PlannerFailed`, so a mission
never waits for a plan that will not come. Cancelling a plan in a worker process ends that
process (a new one starts), so the next goal does not queue behind an abandoned search.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Literal

from core.errors import CargaError, PlanningError
from core.maps.grid import OccupancyGrid
from core.nav.navigator import ReplanRequest, compute_plan
from core.planning import PlanResult

log = logging.getLogger("carga.runtime.planning")

PlanningMode = Literal["process", "thread"]


class PlannerFailed(PlanningError):
    """Planning raised what no planner raises on purpose (a bug, memory, a dead worker); the
    mission fails rather than retrying."""


#: Told the outcome of a plan: the result or the error, and whether planning crashed.
PlanCallback = Callable[[PlanResult | CargaError, bool], None]


def warm_up_planners() -> None:
    """Plan once on a tiny map with every planner (loads their compiled code in a worker)."""
    import numpy as np

    from core.planning import PLANNERS, plan

    grid = OccupancyGrid.from_array(np.zeros((40, 40), dtype=bool), 0.1)
    for name in PLANNERS:
        with contextlib.suppress(CargaError):
            plan(grid, (0.5, 0.5, 0.0), (3.5, 3.5, 0.0), name, seed=0)


def _new_pool() -> ProcessPoolExecutor:
    return ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))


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
        if self._pool is None:
            return ()
        return tuple((self._pool._processes or {}).keys())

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
        except BrokenProcessPool:
            self._pool = _new_pool() if self.mode == "process" else None
            result, crashed = PlannerFailed("the planning worker died; the plan was not made"), True
        except Exception as err:
            log.exception("planning failed")
            result = PlannerFailed(f"planning failed: {type(err).__name__}: {err}")
            crashed = True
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
            for process in list((old._processes or {}).values()):
                process.terminate()
            old.shutdown(wait=False, cancel_futures=True)
        pool = self._pool
        loop = asyncio.get_running_loop()
        self._warm = loop.create_task(self._warm_up(pool), name="carga-plan-warm-up")

    async def _warm_up(self, pool: ProcessPoolExecutor) -> None:
        try:
            await asyncio.get_running_loop().run_in_executor(pool, warm_up_planners)
        except (BrokenProcessPool, RuntimeError):
            pass  # replaced or shut down again before it was warm: nothing to load
        except Exception:
            log.exception("warming up the planning worker failed")

    async def close(self) -> None:
        """Cancel any plan and stop the worker."""
        for task in (self._task, self._warm):
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
        self._task = self._warm = None
        if self._pool is not None:
            for process in list((self._pool._processes or {}).values()):
                process.terminate()
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
