"""Property-based run of the whole OpenAPI schema (schemathesis): no request may get a 5xx.

The console runs for real (uvicorn on a loopback port, the simulated robot at 25x), and
schemathesis sends what the schema allows and what it does not, as an admin (who may call
every route), so the requests reach the handlers instead of stopping at 403.
"""

from __future__ import annotations

import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
import uvicorn
from hypothesis import HealthCheck, given, settings

from server.app import create_app
from server.settings import Settings

ADMIN = {"Authorization": "Bearer admin-secret-fuzz"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def console_url() -> Iterator[str]:
    data = Path(tempfile.mkdtemp(prefix="carga-fuzz-"))
    app = create_app(
        Settings(
            data_dir=data,
            tokens="admin:admin-secret-fuzz",
            sim_speed=25.0,
            scene=False,
            planning="thread",
        )
    )
    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="error"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    for _ in range(200):
        if server.started:
            break
        time.sleep(0.05)
    assert server.started, "the console did not start"
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(10)


def test_no_request_gets_a_server_error(console_url: str) -> None:
    schema = schemathesis.openapi.from_url(f"{console_url}/openapi.json")
    checked: list[str] = []
    statuses: dict[int, int] = {}
    for result in schema.get_all_operations():
        operation = result.ok()

        @given(case=operation.as_strategy())
        @settings(
            max_examples=40,
            deadline=None,
            database=None,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
        )
        def no_5xx(case: schemathesis.Case) -> None:
            response = case.call(base_url=console_url, headers=ADMIN, timeout=30)
            statuses[response.status_code] = statuses.get(response.status_code, 0) + 1
            assert response.status_code < 500, (case.method, case.path, response.text[:500])

        no_5xx()
        checked.append(operation.label)
    assert len(checked) >= 15, checked  # every route of the schema was exercised
    assert sum(statuses.values()) >= 10 * len(checked), statuses
    assert any(200 <= code < 300 for code in statuses), statuses  # some requests were valid
