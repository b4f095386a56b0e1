"""Webhook deliveries against a real HTTP server on loopback: failed tries are logged and
retried with back-off up to a bound, each try carries a timestamped signature, and a bad URL is
refused when the console starts instead of killing the sender silently."""

from __future__ import annotations

import http.server
import json
import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from server.jobs.errors import InvalidWebhook
from server.jobs.events import JobEvents, sign, verify_signature
from server.jobs.models import Job, JobSpec

SECRET = b"s3cret-key"


@dataclass
class Hook:
    """What the server saw, and how many tries it answers 503 before 204."""

    url: str
    fail_first: int
    seen: list[tuple[float, str, bytes]] = field(default_factory=list)


@pytest.fixture
def hook(request: pytest.FixtureRequest) -> Iterator[Hook]:
    state = Hook("", getattr(request, "param", 0))

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_POST(self) -> None:  # noqa: N802 (http.server's name)
            body = self.rfile.read(int(self.headers["Content-Length"]))
            state.seen.append((time.monotonic(), self.headers.get("X-Carga-Signature", ""), body))
            self.send_response(503 if len(state.seen) <= state.fail_first else 204)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    state.url = f"http://127.0.0.1:{server.server_address[1]}/hook?token=very-secret"
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield state
    server.shutdown()
    server.server_close()


def _job(job_id: int) -> Job:
    return Job(job_id, JobSpec("a", "b"), "queued", None, "", 0, None, 1.7e9, 1.7e9)


async def _deliver(events: JobEvents, count: int) -> None:
    events.start()
    for i in range(count):
        events.job_changed(_job(i + 1), "accepted")
    await events.stop(drain_s=10.0)


@pytest.mark.parametrize("hook", [2], indirect=True)
async def test_a_webhook_failing_twice_gets_the_event_on_the_third_try(
    hook: Hook, caplog: pytest.LogCaptureFixture
) -> None:
    events = JobEvents(lambda m: None, lambda: 0.0, hook.url, SECRET.decode(), attempts=4,
                       backoff_s=0.05)  # fmt: skip
    with caplog.at_level(logging.WARNING, "carga.jobs"):
        await _deliver(events, 2)
    assert len(hook.seen) == 4  # event 1: 503, 503, 204; event 2: 204
    bodies = [json.loads(body)["job"]["id"] for _, _, body in hook.seen]
    assert bodies == [1, 1, 1, 2]
    assert (events.delivered, events.dropped) == (2, 0)
    gaps = [b[0] - a[0] for a, b in zip(hook.seen[:2], hook.seen[1:3], strict=True)]
    assert gaps[0] >= 0.05 and gaps[1] >= 0.1  # the back-off doubles
    failures = [r.getMessage() for r in caplog.records]
    assert len(failures) == 2 and "try 1 of 4 failed (HTTP 503)" in failures[0]
    assert "try 2 of 4 failed (HTTP 503)" in failures[1]
    assert all("very-secret" not in m for m in failures)  # the URL's token stays out of logs
    for _, header, body in hook.seen:
        assert verify_signature(SECRET, header, body)


@pytest.mark.parametrize("hook", [1000], indirect=True)
async def test_a_webhook_that_never_answers_well_is_tried_a_bounded_number_of_times(
    hook: Hook, caplog: pytest.LogCaptureFixture
) -> None:
    events = JobEvents(lambda m: None, lambda: 0.0, hook.url, attempts=3, backoff_s=0.01)
    with caplog.at_level(logging.WARNING, "carga.jobs"):
        await _deliver(events, 1)
    assert len(hook.seen) == 3 and (events.delivered, events.dropped) == (0, 1)
    assert hook.seen[0][1] == ""  # no secret: unsigned
    last = caplog.records[-1]
    assert last.levelno == logging.ERROR
    assert "failed 3 times (last: HTTP 503); event dropped" in last.getMessage()


async def test_an_unreachable_webhook_is_logged_and_the_sender_goes_on(
    caplog: pytest.LogCaptureFixture,
) -> None:
    events = JobEvents(lambda m: None, lambda: 0.0, "http://127.0.0.1:1/hook", attempts=2,
                       backoff_s=0.01)  # fmt: skip
    with caplog.at_level(logging.WARNING, "carga.jobs"):
        await _deliver(events, 2)
    assert (events.delivered, events.dropped) == (0, 2)
    assert sum("ConnectError" in r.getMessage() for r in caplog.records) == 4


def test_a_signature_carries_its_time_and_goes_stale() -> None:
    body = b'{"kind": "done"}'
    header = sign(SECRET, body, 1_700_000_000)
    assert header.startswith("t=1700000000,v1=")
    assert verify_signature(SECRET, header, body, now_s=1_700_000_100)
    assert not verify_signature(SECRET, header, body, now_s=1_700_000_301)  # replayed late
    assert not verify_signature(SECRET, header, body + b" ", now_s=1_700_000_000)
    assert not verify_signature(b"other", header, body, now_s=1_700_000_000)
    moved = header.replace("t=1700000000", "t=1700000200")  # a fresh time on an old MAC
    assert not verify_signature(SECRET, moved, body, now_s=1_700_000_200)
    assert not verify_signature(SECRET, "sha256=abc", body)


@pytest.mark.parametrize("url", ["not a url", "ftp://mes/hook", "mes.example/hook", "http://"])
def test_a_bad_webhook_url_is_refused_at_start_with_what_to_write(url: str) -> None:
    with pytest.raises(InvalidWebhook, match="webhook URL"):
        JobEvents(lambda m: None, lambda: 0.0, url)
