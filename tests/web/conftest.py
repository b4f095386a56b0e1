"""A console with the scene on a free port and the simulated robot, for the web tests."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings
from tests.web.viser_probe import ViserProbe

TOKENS = {"viewer": "viewer-secret-1", "operator": "operator-secret-1", "admin": "admin-secret-1"}


def console_settings(tmp_path: Path, **overrides: Any) -> Settings:
    values: dict[str, Any] = {
        "data_dir": tmp_path,
        "auth": "open",
        "viser_port": 0,
        "sim_speed": 20.0,
        "planning": "thread",
    }
    values.update(overrides)
    return Settings(**values)


@pytest.fixture
def make_console(tmp_path: Path) -> Iterator[Callable[..., TestClient]]:
    """Start a console (the lifespan runs: runtime, scene, feeder); stopped after the test."""
    started: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
        # a browser on this machine: open auth admits only loopback callers
        app = create_app(console_settings(tmp_path, **overrides))
        client = TestClient(app, client=("127.0.0.1", 50000))
        client.__enter__()
        started.append(client)
        return client

    yield make
    for client in reversed(started):
        client.__exit__(None, None, None)


@pytest.fixture
def probes() -> Iterator[Callable[..., ViserProbe]]:
    """Connect headless viser clients; closed after the test."""
    opened: list[ViserProbe] = []

    def connect(port: int, query: str = "") -> ViserProbe:
        probe = ViserProbe(f"ws://127.0.0.1:{port}/{query}")
        opened.append(probe)
        return probe

    yield connect
    for probe in opened:
        probe.close()
