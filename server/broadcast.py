"""A latest-value broadcast for asyncio: every subscriber gets every item, slow ones lose the
oldest (a control loop wants fresh state, not a backlog)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Generic, TypeVar

T = TypeVar("T")


class Broadcast(Generic[T]):
    """Fan one stream of items out to any number of async iterators.

    Args:
        backlog: items a subscriber may fall behind before the oldest is dropped.
    """

    def __init__(self, backlog: int = 32) -> None:
        self._backlog = backlog
        self._queues: set[asyncio.Queue[T | None]] = set()
        self.latest: T | None = None
        self._closed = False

    def publish(self, item: T) -> None:
        """Hand ``item`` to every subscriber without waiting."""
        self.latest = item
        for q in self._queues:
            if q.full():
                q.get_nowait()
            q.put_nowait(item)

    def close(self) -> None:
        """End every subscription (iterators stop)."""
        self._closed = True
        for q in self._queues:
            if q.full():
                q.get_nowait()
            q.put_nowait(None)

    def reopen(self) -> None:
        """Accept subscribers again after :meth:`close`."""
        self._closed = False

    async def subscribe(self) -> AsyncIterator[T]:
        """Items published from now on, until :meth:`close`."""
        q: asyncio.Queue[T | None] = asyncio.Queue(self._backlog)
        self._queues.add(q)
        try:
            while not self._closed:
                item = await q.get()
                if item is None:
                    return
                yield item
        finally:
            self._queues.discard(q)

    async def next(self, timeout_s: float) -> T:
        """The next item published; :class:`TimeoutError` after ``timeout_s`` or on close."""
        q: asyncio.Queue[T | None] = asyncio.Queue(1)
        self._queues.add(q)
        try:
            async with asyncio.timeout(timeout_s):
                item = await q.get()
        finally:
            self._queues.discard(q)
        if item is None:
            raise TimeoutError("the stream closed")
        return item
