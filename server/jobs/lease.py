"""The lease keeper: holds one dispatcher's :class:`Lease` and renews it on a heartbeat.

The keeper knows nothing of robots: after each renewal it hands the dispatcher the ids of the
jobs still held, and when renewals have failed for longer than a lease it says so, because
another console may have taken the jobs over by then.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable

from server.jobs.errors import JobStoreUnavailable
from server.jobs.models import Lease
from server.jobs.store import JobStore
from server.jobs.tasks import cancel_and_wait, start_task

log = logging.getLogger("carga.jobs")

#: how long a claim or a renewal holds a job (wall seconds): how soon another console takes over
LEASE_S = 15.0
#: wall seconds between renewals; two may fail (a slow database) before the lease runs out
HEARTBEAT_S = 3.0


class LeaseKeeper:
    """Renew ``lease`` every ``heartbeat_s`` while started.

    Args:
        store: the job store holding the leases.
        lease_s: wall seconds a claim or a renewal holds a job.
        heartbeat_s: wall seconds between renewals, at most a third of ``lease_s``.
        renewed: called with the ids of the jobs still held after each renewal.
        lapsed: awaited with the seconds since the last renewal, at each failed renewal once
            that exceeds ``lease_s``.
    """

    def __init__(
        self,
        store: JobStore,
        lease_s: float,
        heartbeat_s: float,
        renewed: Callable[[list[int]], None],
        lapsed: Callable[[float], Awaitable[None]],
    ) -> None:
        if not 0 < 3 * heartbeat_s <= lease_s:
            raise ValueError(
                f"jobs heartbeat_s {heartbeat_s:g} must be > 0 and at most a third of lease_s "
                f"{lease_s:g}, so that two renewals may fail before a lease expires"
            )
        self.store = store
        self.lease = Lease(lease_s)
        self.heartbeat_s = heartbeat_s
        self._renewed = renewed
        self._lapsed = lapsed
        self._renewed_at = time.monotonic()
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        """Start the heartbeat."""
        if self._task is None:
            self._renewed_at = time.monotonic()
            self._task = start_task(self._beat(), "carga-jobs-heartbeat")

    async def stop(self, release: bool = True) -> None:
        """Stop the heartbeat and (``release``) let go of the jobs held, so that this console
        id resumes them at once after a restart; other consoles wait for the expiry."""
        if self._task is None:
            return
        task, self._task = self._task, None
        await cancel_and_wait(task)
        if release:
            try:
                await asyncio.to_thread(self.store.release, self.lease)
            except JobStoreUnavailable as err:
                log.warning("could not release the jobs' leases (%s); they expire by themselves",
                            err)  # fmt: skip

    async def _beat(self) -> None:
        while True:
            await asyncio.sleep(self.heartbeat_s)
            try:
                renewed = await asyncio.to_thread(self.store.renew, self.lease)
            except JobStoreUnavailable as err:
                late_s = time.monotonic() - self._renewed_at
                log.warning("jobs lease not renewed for %.1f s: %s", late_s, err)
                if late_s > self.lease.duration_s:
                    await self._lapsed(late_s)
                continue
            self._renewed_at = time.monotonic()
            self._renewed(renewed)
