"""Background tasks of the jobs package whose failures are logged instead of lost.

An ``asyncio`` task that nobody awaits keeps its exception to itself until it is garbage
collected; the dispatcher, the lease heartbeat and the webhook sender are such tasks, so each
is started here with a callback that logs how it ended if it did not end by cancellation.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Coroutine
from typing import Any, TypeVar

log = logging.getLogger("carga.jobs")
T = TypeVar("T")


def start_task(coro: Coroutine[Any, Any, T], name: str) -> asyncio.Task[T]:
    """``asyncio.create_task(coro)`` whose exception, if it ever raises one, is logged."""
    task = asyncio.create_task(coro, name=name)
    task.add_done_callback(_log_failure)
    return task


def _log_failure(task: asyncio.Task[Any]) -> None:
    if task.cancelled():
        return
    err = task.exception()
    if err is not None:
        log.error("background task %s stopped: %s: %s", task.get_name(), type(err).__name__,
                  err, exc_info=err)  # fmt: skip


#: How long :func:`cancel_and_wait` waits for a cancelled task before cancelling it again.
RECANCEL_S = 0.5


async def cancel_and_wait(task: asyncio.Task[Any]) -> None:
    """Cancel ``task`` and wait until it has ended, cancelling again while it runs on.

    On Python 3.11 a cancel that arrives as an ``asyncio.timeout`` block reaches its own
    deadline is turned into a ``TimeoutError`` and lost, and a loop that polls with short
    timeouts (the dispatcher waiting for a confirmation) carries on; one cancel would then
    leave ``stop`` waiting for ever.
    """
    while not task.done():
        task.cancel()
        await asyncio.wait({task}, timeout=RECANCEL_S)
