"""What keeps the runtime safe around its loop: the watchdog, supervised side tasks, and
answering callers that still wait."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable, Coroutine
from typing import Any

from server.robots import Robot

log = logging.getLogger("carga.runtime")


class Watchdog:
    """Stops the robot when the loop has not ticked for ``stall_s`` wall seconds.

    It checks four times per ``stall_s``; the loop calls :meth:`ticked` each tick, and
    ``on_stall`` is told once per stall (after the robot was told to stop).
    """

    def __init__(self, robot: Robot, stall_s: float, on_stall: Callable[[], None]) -> None:
        self.robot = robot
        self.stall_s = stall_s
        self._on_stall = on_stall
        self.last_tick_wall_s = time.monotonic()
        self.checks = 0  # checks made: their count over a time says whether it kept its period

    def ticked(self, wall_s: float) -> None:
        """The loop ticked at host monotonic time ``wall_s``."""
        self.last_tick_wall_s = wall_s

    async def run(self) -> None:
        """Watch until cancelled."""
        stalled = False
        while True:
            await asyncio.sleep(self.stall_s / 4)
            self.checks += 1
            late = time.monotonic() - self.last_tick_wall_s > self.stall_s
            if late and not stalled:
                stalled = True
                log.warning("navigation loop stalled; stopping the robot")
                with contextlib.suppress(Exception):
                    await self.robot.stop()
                self._on_stall()
            elif not late:
                stalled = False


class SideTasks:
    """Work that runs beside the loop (an e-stop command, a map being prepared): kept
    referenced until done, its failure logged, all cancelled on :meth:`cancel_all`."""

    def __init__(self) -> None:
        self._tasks: set[asyncio.Task[Any]] = set()

    def spawn(self, work: Coroutine[Any, Any, Any], what: str) -> None:
        """Run ``work``; ``what`` names it in the log if it fails."""
        task = asyncio.get_running_loop().create_task(work, name=f"carga-{what}")
        self._tasks.add(task)

        def finished(t: asyncio.Task[Any]) -> None:
            self._tasks.discard(t)
            if not t.cancelled() and t.exception() is not None:
                log.error("%s failed", what, exc_info=t.exception())

        task.add_done_callback(finished)

    async def cancel_all(self) -> None:
        """Cancel every task still running and wait for them."""
        for task in list(self._tasks):
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task


def answer(
    reply: asyncio.Future[Any] | None, result: Any = None, error: BaseException | None = None
) -> None:
    """Answer a caller that still waits (one that has gone is not answered)."""
    if reply is None or reply.done():
        return
    if error is not None:
        reply.set_exception(error)
    else:
        reply.set_result(result)
