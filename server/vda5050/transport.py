"""The MQTT link of VDA 5050 (aiomqtt): a last will of CONNECTIONBROKEN, ONLINE on connect,
OFFLINE on a clean stop, reconnects with a doubling back-off, QoS as the standard asks.

aiomqtt has no reconnect of its own; the documented pattern is a loop that builds a new client
after each :class:`aiomqtt.MqttError` (which also gives each connection a fresh will header).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import Awaitable, Callable
from typing import Any, Literal

import aiomqtt

from server.vda5050.messages import ConnectionState, Headers, connection_message, topic_name
from server.vda5050.schemas import Topic, schema_errors
from server.vda5050.settings import Vda5050Settings, broker_address

log = logging.getLogger("carga.vda5050")

#: QoS and retain flag per outgoing topic (VDA 5050 2.1 §6.2: connection QoS 1 retained,
#: factsheet retained, the rest QoS 0).
DELIVERY: dict[Topic, tuple[Literal[0, 1], bool]] = {
    "state": (0, False),
    "visualization": (0, False),
    "connection": (1, True),
    "factsheet": (0, True),
}
#: Incoming topics and their QoS.
SUBSCRIPTIONS: tuple[tuple[Topic, int], ...] = (("order", 0), ("instantActions", 0))

LinkState = Literal["DISABLED", "CONNECTING", "ONLINE", "OFFLINE"]
#: how long :meth:`MqttLink.stop` waits for the link's task to end
STOP_WAIT_S = 10.0


class InvalidMessage(ValueError):
    """carga built a message its schema rejects (a bug: it is logged and not sent)."""


class MqttLink:
    """One vehicle's connection to the broker.

    Args:
        settings: broker address, credentials, topic levels, keep-alive and back-off.
        headers: the header counters (the connection topic's counter lives there too).
        on_message: called with each incoming message's topic and payload.
        on_connect: called after every (re)connect, once ONLINE is out (to publish the
            factsheet and a state).
    """

    def __init__(
        self,
        settings: Vda5050Settings,
        headers: Headers,
        on_message: Callable[[Topic, bytes], Awaitable[None]],
        on_connect: Callable[[], Awaitable[None]],
    ) -> None:
        self.settings = settings
        self.headers = headers
        self.state: LinkState = "CONNECTING"
        self.connects = 0
        self._on_message = on_message
        self._on_connect = on_connect
        self._client: aiomqtt.Client | None = None
        self._task: asyncio.Task[None] | None = None
        self._topics = {topic_name(settings, t): t for t, _ in SUBSCRIPTIONS}

    def start(self) -> None:
        """Connect in the background (and keep reconnecting)."""
        self._task = asyncio.get_running_loop().create_task(self._run(), name="carga-vda5050")

    async def stop(self) -> None:
        """Publish OFFLINE and disconnect cleanly (the broker then drops the will)."""
        client = self._client
        if client is not None:
            with contextlib.suppress(aiomqtt.MqttError, TimeoutError):
                await self._send(client, "connection", connection_message(self.headers, "OFFLINE"))
        self.state = "OFFLINE"
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            done, _ = await asyncio.wait({task}, timeout=STOP_WAIT_S)
            if not done:  # never expected (see _run); a console's stop must not hang on it
                log.error("vda5050: the broker link did not stop within %.0f s", STOP_WAIT_S)
            elif not task.cancelled() and task.exception() is not None:
                log.error("vda5050: the broker link ended with %r", task.exception())

    async def publish(self, topic: Topic, message: dict[str, Any]) -> bool:
        """Send ``message`` on ``topic`` if connected; whether it went out."""
        client = self._client
        if client is None:
            return False
        try:
            await self._send(client, topic, message)
        except (aiomqtt.MqttError, TimeoutError) as err:
            log.debug("vda5050: %s not sent: %s", topic, err)
            return False
        except InvalidMessage:
            log.exception("vda5050: not sending an invalid %s message", topic)
            return False
        return True

    async def _send(self, client: aiomqtt.Client, topic: Topic, message: dict[str, Any]) -> None:
        problems = schema_errors(topic, message)
        if problems:
            raise InvalidMessage(f"{topic}: {'; '.join(problems[:3])}")
        qos, retain = DELIVERY[topic]
        payload = json.dumps(message, allow_nan=False, separators=(",", ":"))
        await client.publish(topic_name(self.settings, topic), payload, qos, retain, timeout=5.0)

    def _client_for(self) -> aiomqtt.Client:
        s = self.settings
        host, port = broker_address(s.broker)
        will = connection_message(self.headers, "CONNECTIONBROKEN")
        tls = aiomqtt.TLSParameters(ca_certs=str(s.tls_ca_file) if s.tls_ca_file else None)
        return aiomqtt.Client(
            host,
            port,
            username=s.username or None,
            password=s.password or None,
            identifier=f"{s.manufacturer}-{s.serial_number}",
            protocol=aiomqtt.ProtocolVersion.V5 if s.protocol == "5" else None,
            will=aiomqtt.Will(topic_name(s, "connection"), json.dumps(will), 1, True),
            keepalive=s.keepalive_s,
            tls_params=tls if s.tls else None,
            tls_insecure=s.tls_insecure if s.tls else None,
            timeout=10.0,
        )

    async def _run(self) -> None:
        wait_s = self.settings.reconnect_min_s
        while True:
            self.state = "CONNECTING"
            try:
                async with self._client_for() as client:
                    # subscribed before ONLINE: a master may send an order as soon as it sees it
                    for topic, qos in SUBSCRIPTIONS:
                        await client.subscribe(topic_name(self.settings, topic), qos, timeout=5.0)
                    await self._send(
                        client, "connection", connection_message(self.headers, "ONLINE")
                    )
                    self._client, self.state = client, "ONLINE"
                    self.connects += 1
                    wait_s = self.settings.reconnect_min_s
                    log.info("vda5050: online at %s", self.settings.broker)
                    await self._on_connect()
                    async for message in client.messages:
                        incoming = self._topics.get(message.topic.value)
                        payload = message.payload
                        if incoming is not None and isinstance(payload, bytes | bytearray):
                            await self._on_message(incoming, bytes(payload))
            except aiomqtt.MqttError as err:
                current = asyncio.current_task()
                if current is not None and current.cancelling():
                    # cancelled (stop) while aiomqtt disconnected, and its disconnect failed:
                    # its MqttError replaced the CancelledError; going on would reconnect and
                    # stop() would wait for this task for ever (a test's teardown hung so)
                    raise asyncio.CancelledError from err
                log.warning("vda5050: broker link lost (%s); retrying in %.1f s", err, wait_s)
            finally:
                self._client = None
            self.state = "CONNECTING"
            await asyncio.sleep(wait_s)
            wait_s = min(self.settings.reconnect_max_s, 2 * wait_s)


def connection_state(link: MqttLink | None) -> ConnectionState | Literal["DISABLED"]:
    """What the dashboard shows of the link."""
    if link is None:
        return "DISABLED"
    return "ONLINE" if link.state == "ONLINE" else "OFFLINE"
