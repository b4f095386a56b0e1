"""The scene's map upload is refused as it starts when its declared size is over the limit
(issue 12 item 1), over viser's wire protocol with a real client: nothing is buffered, the
client is told the limit, the map stays; a file at the limit is taken; a client whose parts
grow past the size it declared is cut off."""

from __future__ import annotations

import uuid
from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient
from viser import _messages as m

from server.settings import Settings
from tests.web.conftest import TOKEN_SPEC, TOKENS, with_panel
from tests.web.viser_probe import ViserProbe

UPLOAD = "Upload map (.map or image)"
MAP = (Settings().map_path.parent / "courtyard.map").read_bytes()


def admin_with_limit(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe], limit: int
) -> tuple[TestClient, ViserProbe]:
    """A console run with ``CARGA_MAX_MAP_UPLOAD_BYTES=limit`` (the setting reaches the scene
    as it reaches ``POST /maps``), and an admin's client."""
    console = make_console(auth="tokens", tokens=TOKEN_SPEC, max_map_upload_bytes=limit)
    assert console.app.state.scene.options.max_upload_bytes == limit  # type: ignore[attr-defined]
    return console, with_panel(probes, console, TOKENS["admin"])


def send_upload(probe: ViserProbe, name: str, declared: int, parts: list[bytes]) -> None:
    """An upload as a browser sends it: the start with the declared size, then the parts."""
    button, transfer = probe.find(UPLOAD), str(uuid.uuid4())
    probe.send(m.FileTransferStartUpload(button, transfer, name, "*/*", len(parts), declared))
    for k, part in enumerate(parts):
        probe.send(m.FileTransferPart(button, transfer, k, part))


def settled(probe: ViserProbe) -> None:
    """A barrier: the client's messages are handled in order, so once this press is answered
    every message before it was."""
    probe.press("Pick goal on map")
    probe.wait_note("Pick the goal")


def buffered(console: TestClient) -> list[dict[str, object]]:
    scene = console.app.state.scene  # type: ignore[attr-defined]
    clients = scene.server.get_clients().values()
    return [s for c in clients for s in c.gui._current_file_upload_states.values()]


def test_an_upload_over_the_limit_is_refused_at_its_start_naming_the_limit(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    limit = len(MAP) - 1
    console, admin = admin_with_limit(make_console, probes, limit)
    active = console.app.state.active_map  # type: ignore[attr-defined]
    half = len(MAP) // 2
    send_upload(admin, "big.map", len(MAP), [MAP[:half]])  # the start, then one part only
    note = admin.wait_note("Upload refused")
    assert f"the file has {len(MAP):,} bytes; the limit is {limit:,}" in note["body"]
    assert "CARGA_MAX_MAP_UPLOAD_BYTES" in note["body"]
    settled(admin)
    assert buffered(console) == []  # the part that came after the refused start was dropped
    admin.send(m.FileTransferPart(admin.find(UPLOAD), "no-such-transfer", 1, MAP[half:]))
    settled(admin)
    assert buffered(console) == []
    assert console.app.state.active_map == active  # type: ignore[attr-defined]
    assert "Map uploaded" not in admin.titles()


def test_an_upload_at_the_limit_is_taken(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console, admin = admin_with_limit(make_console, probes, len(MAP))
    admin.upload(UPLOAD, "yard-at-limit.map", MAP)
    admin.wait_note("Map uploaded")
    assert "Upload refused" not in admin.titles()
    assert buffered(console) == []


@pytest.mark.parametrize(
    ("declared", "parts", "says"),
    [
        (100, [MAP[:5000]], "more bytes came than the file declared"),
        (100, [b"x" * 50, b"y" * 50, b"z" * 50], "3 parts for 100 bytes"),
    ],
)
def test_an_upload_that_lies_about_its_size_is_cut_off(
    make_console: Callable[..., TestClient],
    probes: Callable[..., ViserProbe],
    declared: int,
    parts: list[bytes],
    says: str,
) -> None:
    console, admin = admin_with_limit(make_console, probes, len(MAP))
    active = console.app.state.active_map  # type: ignore[attr-defined]
    send_upload(admin, "liar.map", declared, parts)
    note = admin.wait_note("Upload refused")
    assert says in note["body"]
    settled(admin)
    assert buffered(console) == []
    assert console.app.state.active_map == active  # type: ignore[attr-defined]
