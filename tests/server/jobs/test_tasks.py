"""Stopping a background task that loses a cancel (Python 3.11's asyncio.timeout race)."""

from __future__ import annotations

import asyncio

from server.jobs.tasks import cancel_and_wait


async def test_a_task_that_loses_a_cancel_is_still_stopped() -> None:
    polls: list[int] = []

    async def waits_for_a_confirmation() -> None:
        lost = False
        while True:
            try:
                await asyncio.sleep(0.01)
            except asyncio.CancelledError:
                if lost:
                    raise
                lost = True  # what asyncio.timeout does on 3.11 when a cancel meets its deadline
            polls.append(1)

    task = asyncio.create_task(waits_for_a_confirmation())
    await asyncio.sleep(0.05)
    await asyncio.wait_for(cancel_and_wait(task), timeout=5.0)  # one cancel would hang here
    assert task.cancelled()
    seen = len(polls)
    await asyncio.sleep(0.05)
    assert len(polls) == seen  # it polls no more
