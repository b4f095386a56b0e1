"""Job events: on the console's telemetry stream and, optionally, POSTed to a webhook.

Each event is ``{"type": "job", "t_s": robot time, "kind": <state>, "detail": …, "job": {…}}``
with the job as ``GET /jobs/{id}`` returns it. Webhook deliveries keep their order (one sender
task), are retried a few times with back-off, and are signed when a secret is set:
``X-Carga-Signature: sha256=<hex HMAC-SHA256 of the body>``.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import json
import logging
from collections.abc import Callable
from typing import Any

import httpx

from server.jobs.models import Job, job_to_dict

log = logging.getLogger("carga.jobs")

Publish = Callable[[dict[str, Any]], None]


class JobEvents:
    """Publish job changes.

    Args:
        publish: hands a message to the telemetry stream (the runtime's broadcast).
        clock_s: the robot time to stamp events with.
        webhook_url: where to POST each event (empty: no webhook).
        webhook_secret: key of the body's HMAC signature (empty: unsigned).
        attempts: deliveries tried per event before it is dropped (logged).
        backlog: events kept while the webhook is slow; the oldest is dropped beyond.
    """

    def __init__(
        self,
        publish: Publish,
        clock_s: Callable[[], float],
        webhook_url: str = "",
        webhook_secret: str = "",
        attempts: int = 3,
        backlog: int = 1000,
    ) -> None:
        self._publish = publish
        self._clock_s = clock_s
        self.webhook_url = webhook_url
        self._secret = webhook_secret.encode()
        self._attempts = attempts
        self._queue: asyncio.Queue[bytes] = asyncio.Queue(backlog)
        self._sender: asyncio.Task[None] | None = None
        self.delivered = 0
        self.dropped = 0

    def start(self) -> None:
        """Start the webhook sender (if a webhook is set)."""
        if self.webhook_url and self._sender is None:
            self._sender = asyncio.create_task(self._send_all(), name="carga-job-webhook")

    async def stop(self, drain_s: float = 2.0) -> None:
        """Give queued webhook deliveries ``drain_s`` to go out, then stop the sender."""
        if self._sender is None:
            return
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(drain_s):
                await self._queue.join()
        self._sender.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await self._sender
        self._sender = None

    def job_changed(self, job: Job, detail: str = "") -> None:
        """Tell every listener that ``job`` entered (or repeated) its state."""
        message = {
            "type": "job",
            "t_s": self._clock_s(),
            "kind": job.state,
            "detail": detail,
            "job": job_to_dict(job),
        }
        self._publish(message)
        if self.webhook_url:
            if self._queue.full():
                self._queue.get_nowait()
                self._queue.task_done()
                self.dropped += 1
                log.warning("job webhook is behind; dropped the oldest event")
            self._queue.put_nowait(json.dumps(message).encode())

    def _headers(self, body: bytes) -> dict[str, str]:
        headers = {"Content-Type": "application/json", "User-Agent": "carga-jobs"}
        if self._secret:
            digest = hmac.new(self._secret, body, hashlib.sha256).hexdigest()
            headers["X-Carga-Signature"] = f"sha256={digest}"
        return headers

    async def _send_all(self) -> None:
        async with httpx.AsyncClient(timeout=5.0) as client:
            while True:
                body = await self._queue.get()
                try:
                    await self._send(client, body)
                finally:
                    self._queue.task_done()

    async def _send(self, client: httpx.AsyncClient, body: bytes) -> None:
        for attempt in range(1, self._attempts + 1):
            try:
                r = await client.post(self.webhook_url, content=body, headers=self._headers(body))
                if r.status_code < 300:
                    self.delivered += 1
                    return
                why = f"HTTP {r.status_code}"
            except httpx.HTTPError as err:
                why = f"{type(err).__name__}: {err}"
            if attempt < self._attempts:
                await asyncio.sleep(0.5 * 2 ** (attempt - 1))
        self.dropped += 1
        log.warning("job webhook %s failed %d times (%s); event dropped",
                    self.webhook_url, self._attempts, why)  # fmt: skip
