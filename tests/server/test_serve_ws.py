"""``carga serve`` as operators run it: telemetry WebSockets are sent uncompressed, so one
tick's bytes are encoded once for every client (a browser offers permessage-deflate, and with
it the server would compress each message once per client on the control loop)."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
from websockets.asyncio.client import connect

TOKEN = "serve-ws-viewer-token"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_client_offering_deflate_gets_plain_telemetry(tmp_path: Path) -> None:
    port = _free_port()
    env = {**os.environ, "CARGA_DATA_DIR": str(tmp_path / "data"),
           "CARGA_TOKENS": f"viewer:{TOKEN}", "CARGA_PLANNING": "thread"}  # fmt: skip
    carga = Path(sys.executable).with_name("carga")
    log = tmp_path / "serve.log"
    with log.open("wb") as out:
        proc = subprocess.Popen([str(carga), "serve", "--port", str(port), "--no-scene"],
                                env=env, stdout=out, stderr=subprocess.STDOUT)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, f"carga serve exited: {log.read_text()[-3000:]}"
            try:
                if httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=1).is_success:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, f"carga serve did not start: {log.read_text()}"
            time.sleep(0.1)
        extensions, message = asyncio.run(_first_message(port))
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert extensions is None  # the offer was declined: no permessage-deflate
    assert message["type"] == "tick"  # and the stream flows


async def _first_message(port: int) -> tuple[str | None, dict[str, object]]:
    url = f"ws://127.0.0.1:{port}/api/v1/telemetry?token={TOKEN}"
    async with connect(url, compression="deflate") as ws:  # offers permessage-deflate
        assert ws.response is not None
        extensions = ws.response.headers.get("Sec-WebSocket-Extensions")
        message = json.loads(await asyncio.wait_for(ws.recv(), 10.0))
    return extensions, message
