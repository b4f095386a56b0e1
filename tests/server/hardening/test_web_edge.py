"""The web edge: open auth only on loopback, trusted Host names, no state changes from foreign
origins, bodies capped (413) and unauthenticated uploads refused before they are read, tokens
masked in logs."""

from __future__ import annotations

import json
import logging
from collections.abc import AsyncIterator, MutableMapping
from pathlib import Path
from typing import Any

import httpx
import pytest

from server.api.auth import EdgeGuard, EdgePolicy, TokenStore, mask_tokens
from server.app import create_app, edge_policy
from server.settings import Settings, SettingsError

OPERATOR = "operator-secret-1"
TOKENS = f"operator:{OPERATOR},viewer:viewer-secret-1"
BEARER = {"Authorization": f"Bearer {OPERATOR}"}


def _settings(tmp_path: Path, **overrides: Any) -> Settings:
    base: dict[str, Any] = {
        "data_dir": tmp_path, "tokens": TOKENS, "sim_speed": 25.0, "scene": False,
        "planning": "thread", "cors_origins": ["https://mes.example.com"],
    }  # fmt: skip
    return Settings(**{**base, **overrides})


@pytest.fixture
async def client(tmp_path: Path) -> AsyncIterator[httpx.AsyncClient]:
    app = create_app(_settings(tmp_path))
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://localhost") as c:
            await app.state.runtime.robot.next_observation(5.0)
            yield c


@pytest.mark.parametrize(
    ("overrides", "api_host", "named"),
    [
        ({}, "0.0.0.0", "--host (the API) is '0.0.0.0'"),
        ({"scene": True, "viser_host": "0.0.0.0"}, "127.0.0.1", "CARGA_VISER_HOST (the scene)"),
        ({}, "192.168.1.20", "--host (the API) is '192.168.1.20'"),
    ],
)
def test_open_auth_is_refused_off_loopback(
    tmp_path: Path, overrides: dict[str, Any], api_host: str, named: str
) -> None:
    settings = _settings(tmp_path, auth="open", **overrides)
    with pytest.raises(SettingsError, match="not a loopback address") as info:
        create_app(settings, api_host=api_host)
    assert named in str(info.value)


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "::1", "127.0.0.2"])
def test_open_auth_on_loopback_is_accepted(tmp_path: Path, host: str) -> None:
    settings = _settings(tmp_path, auth="open", scene=True, viser_host=host)
    assert create_app(settings, api_host=host).state.settings.auth == "open"


async def test_open_auth_serves_no_caller_off_this_machine(tmp_path: Path) -> None:
    app = create_app(_settings(tmp_path, auth="open"), api_host="127.0.0.1")
    remote = httpx.ASGITransport(app=app, client=("192.168.1.9", 50000))
    async with httpx.AsyncClient(transport=remote, base_url="http://localhost") as c:
        r = await c.post("/api/v1/robot/stop")
    assert r.status_code == 403 and r.json()["kind"] == "OpenAuthRemote"


async def test_a_foreign_host_header_is_a_400_naming_the_setting(
    client: httpx.AsyncClient,
) -> None:
    r = await client.get("/api/v1/robot", headers={**BEARER, "Host": "rebound.attacker.example"})
    assert r.status_code == 400
    assert {k: r.json()[k] for k in ("kind", "detail")} == {
        "kind": "UntrustedHost",
        "detail": "Host 'rebound.attacker.example' is not one of the names this console answers "
        "to; add it to CARGA_TRUSTED_HOSTS if it is really this console",
    }
    for trusted in ("localhost:8000", "127.0.0.1", "[::1]:8000"):
        ok = await client.get("/api/v1/robot", headers={**BEARER, "Host": trusted})
        assert ok.status_code == 200, trusted


@pytest.mark.parametrize(
    ("origin", "status"),
    [
        ("http://evil.example", 403),
        ("null", 403),
        ("http://localhost:9999", 403),  # another port of this machine is another origin
        ("http://localhost", 200),  # the console's own page
        ("https://mes.example.com", 200),  # a configured CORS origin
        ("https://mes.example.com:443", 200),
    ],
)
async def test_state_changes_from_a_foreign_origin_are_refused(
    client: httpx.AsyncClient, origin: str, status: int
) -> None:
    r = await client.post("/api/v1/robot/stop", headers={**BEARER, "Origin": origin})
    assert r.status_code == status
    if status == 403:
        assert r.json()["kind"] == "ForeignOrigin" and origin in r.json()["detail"]


async def test_reads_from_a_foreign_origin_pass_the_edge(client: httpx.AsyncClient) -> None:
    r = await client.get("/api/v1/robot", headers={**BEARER, "Origin": "http://evil.example"})
    assert r.status_code == 200


async def test_a_map_upload_over_the_body_cap_is_a_413(tmp_path: Path) -> None:
    app = create_app(_settings(tmp_path, tokens=f"admin:{OPERATOR}", max_body_bytes=10_000))
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://localhost") as c:
            files = {"file": ("big.map", b"2D-Map\n" + b"0 0\n" * 5000)}
            r = await c.post("/api/v1/maps", headers=BEARER, files=files)
    assert r.status_code == 413 and r.json()["kind"] == "BodyTooLarge"
    assert "limit is 10,000 (CARGA_MAX_BODY_BYTES)" in r.json()["detail"]


class _Recorder:
    """A bare ASGI exchange: the body chunks the client offers, what was read and answered."""

    def __init__(self, chunks: list[bytes]) -> None:
        self.chunks, self.reads = list(chunks), 0
        self.sent: list[MutableMapping[str, Any]] = []
        self.app_saw = b""

    async def receive(self) -> dict[str, Any]:
        self.reads += 1
        if not self.chunks:
            return {"type": "http.disconnect"}
        chunk = self.chunks.pop(0)
        return {"type": "http.request", "body": chunk, "more_body": bool(self.chunks)}

    async def send(self, message: MutableMapping[str, Any]) -> None:
        self.sent.append(message)

    async def app(self, scope: Any, receive: Any, send: Any) -> None:
        while True:
            message = await receive()
            if message["type"] != "http.request":
                raise RuntimeError("client went away")  # what Starlette does
            self.app_saw += message.get("body", b"")
            if not message.get("more_body"):
                break
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})

    @property
    def status(self) -> int:
        return int(self.sent[0]["status"])

    @property
    def body(self) -> dict[str, Any]:
        return dict(json.loads(self.sent[1]["body"]))


def _guard(recorder: _Recorder, limit: int = 1000) -> EdgeGuard:
    policy = EdgePolicy(
        frozenset({"localhost"}), frozenset(), limit, False, TokenStore.from_spec(TOKENS)
    )
    return EdgeGuard(recorder.app, policy)


def _scope(headers: dict[str, str], path: str = "/api/v1/maps") -> dict[str, Any]:
    raw = [(k.lower().encode(), v.encode()) for k, v in {"host": "localhost", **headers}.items()]
    return {"type": "http", "method": "POST", "path": path, "headers": raw,
            "client": ("127.0.0.1", 5000)}  # fmt: skip


async def test_a_declared_oversized_body_is_refused_before_a_byte_is_read() -> None:
    rec = _Recorder([b"x" * 500] * 10)
    scope = _scope({"content-length": "5000", "authorization": f"Bearer {OPERATOR}"})
    await _guard(rec)(scope, rec.receive, rec.send)
    assert (rec.status, rec.reads, rec.body["kind"]) == (413, 0, "BodyTooLarge")


async def test_a_streamed_body_is_cut_off_at_the_cap() -> None:
    rec = _Recorder([b"x" * 400] * 10)  # chunked, no Content-Length: 4000 bytes in all
    scope = _scope({"transfer-encoding": "chunked", "authorization": f"Bearer {OPERATOR}"})
    await _guard(rec)(scope, rec.receive, rec.send)
    assert rec.status == 413 and len(rec.sent) == 2  # only the 413, not the app's reply
    assert rec.reads == 3 and len(rec.app_saw) == 800  # stopped at the chunk that crossed 1000


async def test_a_body_under_the_cap_reaches_the_app_whole() -> None:
    rec = _Recorder([b"x" * 400] * 2)
    scope = _scope({"content-length": "800", "authorization": f"Bearer {OPERATOR}"})
    await _guard(rec)(scope, rec.receive, rec.send)
    assert rec.status == 200 and len(rec.app_saw) == 800


@pytest.mark.parametrize("auth", [None, "Bearer wrong-token-1", "Basic abc"])
async def test_an_api_body_without_a_valid_token_is_refused_before_it_is_read(
    auth: str | None,
) -> None:
    rec = _Recorder([b"x" * 400])
    headers = {"content-length": "400", **({"authorization": auth} if auth else {})}
    await _guard(rec)(_scope(headers), rec.receive, rec.send)
    assert (rec.status, rec.reads, rec.body["kind"]) == (401, 0, "Unauthorized")
    assert (b"www-authenticate", b"Bearer") in rec.sent[0]["headers"]


def test_tokens_are_masked_in_the_access_log(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    create_app(_settings(tmp_path))
    # a uvicorn started by an earlier test configures its access logger not to propagate
    monkeypatch.setattr(logging.getLogger("uvicorn.access"), "propagate", True)
    monkeypatch.setattr(logging.getLogger("uvicorn.access"), "disabled", False)
    with caplog.at_level(logging.INFO), caplog.at_level(logging.INFO, logger="uvicorn.access"):
        logging.getLogger("uvicorn.access").info(
            '%s - "%s %s HTTP/%s" %d', "127.0.0.1", "GET",
            f"/api/v1/telemetry?token={OPERATOR}&x=1", "1.1", 101,
        )  # fmt: skip
        logging.getLogger("carga").warning("header was Bearer %s", OPERATOR)
    assert OPERATOR not in caplog.text
    assert "/api/v1/telemetry?token=oper…&x=1" in caplog.text and "Bearer oper…" in caplog.text


def test_mask_tokens_keeps_the_rest_of_the_line() -> None:
    assert (
        mask_tokens("GET /a?token=abcdefgh&b=2 #token=zzzzzzzz")
        == "GET /a?token=abcd…&b=2 #token=zzzz…"
    )
    assert mask_tokens("no secrets here") == "no secrets here"


def test_the_policy_takes_the_settings(tmp_path: Path) -> None:
    policy = edge_policy(_settings(tmp_path, trusted_hosts=["Console.Example"]), TokenStore([]))
    assert policy.trusted_hosts == frozenset({"console.example"})
    assert policy.allowed_origins == frozenset({("https", "mes.example.com")})
