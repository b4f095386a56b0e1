"""The dashboard page, its settings endpoint, roles, and the same-origin scene relay."""

from __future__ import annotations

from collections.abc import Callable

import viser
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from tests.web.conftest import TOKENS
from tests.web.viser_probe import decode_frame

SPEC = ",".join(f"{r}:{s}" for r, s in TOKENS.items())


def test_the_dashboard_is_served_at_the_root(make_console: Callable[..., TestClient]) -> None:
    client = make_console(scene=False)
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert 'id="scene"' in page.text and "/static/dashboard.js" in page.text
    script = client.get("/static/dashboard.js")
    assert script.status_code == 200 and "text/javascript" in script.headers["content-type"]
    assert client.get("/static/chart.js").status_code == 200
    assert client.get("/static/nothing.js").status_code == 404
    assert client.get("/static/..%2Fscene.py").status_code == 404
    assert client.get("/dashboard/config.json").json() == {"auth": "open", "scene": None}


def test_config_names_the_scene_port_and_mode(make_console: Callable[..., TestClient]) -> None:
    client = make_console(scene_embed="relay")
    config = client.get("/dashboard/config.json").json()
    assert config["scene"] == {"mode": "relay", "port": client.app.state.scene_port}  # type: ignore[attr-defined]
    assert client.get("/viser/").text.startswith("<!doctype html>")


def test_whoami_tells_the_role_of_a_token(make_console: Callable[..., TestClient]) -> None:
    client = make_console(scene=False, auth="tokens", tokens=SPEC)
    assert client.get("/dashboard/config.json").json()["auth"] == "tokens"
    assert client.get("/dashboard/whoami").status_code == 401
    for role in ("viewer", "operator"):
        reply = client.get("/dashboard/whoami", headers={"Authorization": f"Bearer {TOKENS[role]}"})
        assert reply.json() == {"role": role}
    assert (
        client.get("/dashboard/whoami", headers={"Authorization": "Bearer nope"}).status_code == 401
    )


def test_relay_carries_the_scene_over_the_app_port(make_console: Callable[..., TestClient]) -> None:
    client = make_console(scene_embed="relay", auth="tokens", tokens=SPEC)
    protocol = f"viser-v{viser.__version__}"
    try:
        with client.websocket_connect("/viser", subprotocols=[protocol]) as ws:
            ws.receive_bytes()
        raise AssertionError("the relay let a client without a token in")
    except WebSocketDisconnect as closed:
        assert closed.code == 1008
    url = f"/viser?token={TOKENS['viewer']}"
    with client.websocket_connect(url, subprotocols=[protocol]) as ws:
        names: set[str] = set()
        for _ in range(20):
            names |= {m.get("name", "") for m in decode_frame(ws.receive_bytes())}
            if "/map" in names:
                break
        assert "/map" in names and "/robot" in names
