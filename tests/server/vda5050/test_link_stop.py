"""A vehicle link stops when asked even if aiomqtt's disconnect fails while it is cancelled
(its MqttError then replaces the cancellation: the link used to reconnect, and the console's
stop waited for it for ever)."""

from __future__ import annotations

import asyncio
from types import TracebackType

import aiomqtt

from server.vda5050.messages import Headers
from server.vda5050.schemas import Topic
from server.vda5050.transport import MqttLink
from tests.server.vda5050.conftest import Broker, link_settings


class _FailingDisconnect(aiomqtt.Client):
    """A real client whose disconnect fails, as it does when the broker drops it meanwhile."""

    async def __aexit__(
        self,
        kind: type[BaseException] | None,
        err: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await super().__aexit__(kind, err, tb)
        raise aiomqtt.MqttError("Disconnected during message iteration")


class _Link(MqttLink):
    def _client_for(self) -> aiomqtt.Client:
        client = super()._client_for()
        client.__class__ = _FailingDisconnect
        return client


async def _ignore(topic: Topic, payload: bytes) -> None:
    return None


async def _nothing() -> None:
    return None


async def test_a_link_whose_disconnect_fails_still_stops_and_does_not_reconnect(
    broker: Broker,
) -> None:
    settings = link_settings(broker.url)
    link = _Link(settings, Headers("carga", "test-1"), _ignore, _nothing)
    link.start()
    for _ in range(500):
        if link.state == "ONLINE":
            break
        await asyncio.sleep(0.01)
    assert link.state == "ONLINE" and link.connects == 1
    stopping = asyncio.create_task(link.stop())
    done, _ = await asyncio.wait({stopping}, timeout=5.0)
    if not done:  # it reconnected instead (the bug): end it, so the test fails rather than hangs
        broker.kill()  # the loop now fails to reconnect and sleeps, where a cancel does land
        stopping.cancel()
        await asyncio.wait({stopping}, timeout=10.0)
    assert done, "stop() did not return: the link reconnected after being cancelled"
    await asyncio.sleep(5 * settings.reconnect_min_s)  # time enough to reconnect, had it gone on
    assert link.connects == 1 and link.state == "OFFLINE"
