"""Job events: on the console's telemetry stream and, optionally, POSTed to a webhook.

Each event is ``{"type": "job", "t_s": robot time, "kind": <state>, "detail": …, "job": {…}}``
with the job as ``GET /jobs/{id}`` returns it. Webhook deliveries keep their order (one sender
task) and are retried with exponential back-off a bounded number of times; every failed try is
logged with its reason, and so is an event given up. With a secret set, each try is signed::

    X-Carga-Signature: t=<unix seconds>,v1=<hex HMAC-SHA256 of "<t>." + body>

The time is inside the MAC, so a receiver that refuses signatures older than a few minutes
(:func:`verify_signature` does) cannot be fed a recorded request again later.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import json
import logging
import time
from collections.abc import Callable
from typing import Any

import httpx

from server.jobs.errors import InvalidWebhook
from server.jobs.models import Job, job_to_dict
from server.jobs.tasks import start_task

log = logging.getLogger("carga.jobs")

Publish = Callable[[dict[str, Any]], None]

SIGNATURE_HEADER = "X-Carga-Signature"
#: how old a signature :func:`verify_signature` accepts by default
SIGNATURE_TOLERANCE_S = 300.0


def sign(secret: bytes, body: bytes, t_s: int) -> str:
    """The ``X-Carga-Signature`` value of ``body`` sent at Unix second ``t_s``."""
    mac = hmac.new(secret, f"{t_s}.".encode() + body, hashlib.sha256).hexdigest()
    return f"t={t_s},v1={mac}"


def verify_signature(
    secret: bytes, header: str, body: bytes, now_s: float | None = None,
    tolerance_s: float = SIGNATURE_TOLERANCE_S,
) -> bool:  # fmt: skip
    """Whether ``header`` signs ``body`` with ``secret`` at most ``tolerance_s`` ago (what a
    webhook receiver checks)."""
    fields = dict(part.partition("=")[::2] for part in header.split(","))
    try:
        t_s = int(fields["t"])
    except (KeyError, ValueError):
        return False
    now = time.time() if now_s is None else now_s
    if abs(now - t_s) > tolerance_s:
        return False
    return hmac.compare_digest(sign(secret, body, t_s), header)


def check_webhook_url(url: str) -> None:
    """Raise :class:`InvalidWebhook` unless ``url`` is empty or an absolute http(s) URL."""
    if not url:
        return
    try:
        parsed = httpx.URL(url)
    except httpx.InvalidURL as err:
        raise InvalidWebhook(f"the jobs webhook URL {url!r} is not a URL ({err})") from err
    if parsed.scheme not in ("http", "https") or not parsed.host:
        raise InvalidWebhook(
            f"the jobs webhook URL {url!r} must be http:// or https:// with a host, e.g. "
            "https://mes.example/carga-events (CARGA_JOBS_WEBHOOK_URL)"
        )


def _shown(url: str) -> str:
    """The webhook URL for logs: without user info and query, where tokens tend to sit."""
    if not url:
        return ""
    parsed = httpx.URL(url)
    port = f":{parsed.port}" if parsed.port is not None else ""
    return f"{parsed.scheme}://{parsed.host}{port}{parsed.path}"


class JobEvents:
    """Publish job changes.

    Args:
        publish: hands a message to the telemetry stream (the runtime's broadcast).
        clock_s: the robot time to stamp events with.
        webhook_url: where to POST each event (empty: no webhook); checked here.
        webhook_secret: key of the signature (empty: unsigned).
        attempts: deliveries tried per event before it is dropped (logged).
        backoff_s: wall seconds before the second try; each later wait doubles.
        backoff_max_s: the longest wait between two tries.
        timeout_s: how long one try may take.
        backlog: events kept while the webhook is slow; the oldest is dropped beyond.
    """

    def __init__(
        self,
        publish: Publish,
        clock_s: Callable[[], float],
        webhook_url: str = "",
        webhook_secret: str = "",
        attempts: int = 5,
        backoff_s: float = 0.5,
        backoff_max_s: float = 30.0,
        timeout_s: float = 5.0,
        backlog: int = 1000,
    ) -> None:
        check_webhook_url(webhook_url)
        if attempts < 1:
            raise InvalidWebhook(f"webhook attempts must be at least 1, not {attempts}")
        self._publish = publish
        self._clock_s = clock_s
        self.webhook_url = webhook_url
        self._shown_url = _shown(webhook_url)
        self._secret = webhook_secret.encode()
        self._attempts = attempts
        self._backoff_s = backoff_s
        self._backoff_max_s = backoff_max_s
        self._timeout_s = timeout_s
        self._queue: asyncio.Queue[bytes] = asyncio.Queue(backlog)
        self._sender: asyncio.Task[None] | None = None
        self.delivered = 0
        self.dropped = 0

    def start(self) -> None:
        """Start the webhook sender (if a webhook is set)."""
        if self.webhook_url and self._sender is None:
            self._sender = start_task(self._send_all(), "carga-job-webhook")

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
            headers[SIGNATURE_HEADER] = sign(self._secret, body, int(time.time()))
        return headers

    async def _send_all(self) -> None:
        async with httpx.AsyncClient(timeout=self._timeout_s) as client:
            while True:
                body = await self._queue.get()
                try:
                    await self._send(client, body)
                except Exception:  # one bad event must not end the sender
                    self.dropped += 1
                    log.exception("job webhook %s: event dropped", self._shown_url)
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
            if attempt == self._attempts:
                break
            wait_s = min(self._backoff_max_s, self._backoff_s * 2 ** (attempt - 1))
            log.warning("job webhook %s: try %d of %d failed (%s); next in %.3g s",
                        self._shown_url, attempt, self._attempts, why, wait_s)  # fmt: skip
            await asyncio.sleep(wait_s)
        self.dropped += 1
        log.error("job webhook %s failed %d times (last: %s); event dropped",
                  self._shown_url, self._attempts, why)  # fmt: skip
