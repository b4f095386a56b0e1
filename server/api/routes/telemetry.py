"""``WS /api/v1/telemetry``: ticks and events, thinned to the rate a client asks for."""

from __future__ import annotations

import contextlib
import json
import math
from collections import OrderedDict
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect, status

from server.api.deps import websocket_principal

router = APIRouter(tags=["telemetry"])

#: Messages whose JSON text is kept; every client sees the same few newest ones.
_ENCODED_KEEP = 64
_encoded: OrderedDict[int, tuple[dict[str, Any], str]] = OrderedDict()


def encoded(message: dict[str, Any]) -> str:
    """``message`` as JSON text, encoded once however many clients send it.

    Keyed by identity (the runtime publishes each message object once, to every client);
    the entry holds the object, so its id cannot be reused while it is cached.
    """
    key = id(message)
    hit = _encoded.get(key)
    if hit is not None and hit[0] is message:
        return hit[1]
    text = json.dumps(message)
    _encoded[key] = (message, text)
    if len(_encoded) > _ENCODED_KEEP:
        _encoded.popitem(last=False)
    return text


@router.websocket("/telemetry")
async def telemetry(websocket: WebSocket, rate_hz: float = 10.0) -> None:
    """Stream ``{"type": "tick", ...}`` at most ``rate_hz`` times per second (of robot time),
    and every ``{"type": "event", ...}``. Authenticate with ``?token=`` or a bearer header."""
    if websocket_principal(websocket) is None:
        await websocket.close(code=status.WS_1008_POLICY_VIOLATION, reason="invalid token")
        return
    if not (math.isfinite(rate_hz) and 0 < rate_hz <= 100):
        await websocket.close(code=status.WS_1003_UNSUPPORTED_DATA, reason="rate_hz in (0, 100]")
        return
    await websocket.accept()
    runtime = websocket.app.state.runtime
    period = 1.0 / rate_hz
    next_t = -math.inf
    with contextlib.suppress(WebSocketDisconnect, RuntimeError):
        async for message in runtime.subscribe():
            if message["type"] == "tick":
                if message["t_s"] < next_t - 1e-6:
                    continue
                next_t = message["t_s"] + period
            await websocket.send_text(encoded(message))
