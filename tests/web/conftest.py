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
#: CARGA_TOKENS for a console that checks tokens.
TOKEN_SPEC = ",".join(f"{role}:{secret}" for role, secret in TOKENS.items())


def scene_port(console: TestClient) -> int:
    """The port the console's scene serves on."""
    port = console.app.state.scene_port  # type: ignore[attr-defined]
    assert isinstance(port, int) and port > 0
    return port


def panels(console: TestClient) -> list[Any]:
    """The scene's client panels in the order the clients connected (viser counts ids up)."""
    by_id = console.app.state.scene.panels  # type: ignore[attr-defined]
    return [by_id[k] for k in sorted(by_id)]


def with_panel(
    probes: Callable[..., ViserProbe], console: TestClient, token: str | None = None
) -> ViserProbe:
    """A scene client (with ``token``) once its panel is built: a press that came before a
    button's callback was attached would be lost (no user is that fast, a test is)."""
    count = len(panels(console))
    probe = probes(scene_port(console), f"?token={token}" if token else "")
    probe.wait_for(lambda: len(panels(console)) > count, why="the client's panel")
    panel = panels(console)[-1]  # the newest client's (viser counts ids up)
    built = len(panel.client.gui._gui_input_handle_from_uuid)  # complete on the server
    probe.wait_for(lambda: len(probe.input_ids()) == built, why="the whole panel to arrive")
    # the display-only parts (folders, text) come after the last input: wait for them too
    shown = {h._impl.uuid for h in panel._handles}
    probe.wait_for(lambda: shown <= probe.gui.keys(), why="the panel's folders and text")
    return probe


def count_requests(console: TestClient) -> list[Any]:
    """From now on, every request submitted to the console's runtime is appended here."""
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    seen: list[Any] = []
    submit = runtime.submit

    async def counted(request: Any) -> Any:
        seen.append(request)
        return await submit(request)

    runtime.submit = counted
    return seen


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
