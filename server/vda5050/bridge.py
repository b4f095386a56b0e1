"""The VDA 5050 bridge: the MQTT link, the vehicle and the runtime, wired together.

The vehicle steps on every runtime tick (so node traversal sees every pose, whatever the
simulation speed); ``state`` goes out on every event, once a second while an order runs and at
least every ``state_interval_s``; ``visualization`` at its own, higher rate.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from typing import Any

from core.robot import P3DX, RobotModel
from server.runtime import Runtime
from server.vda5050.messages import (
    Headers,
    factsheet_message,
    topic_base,
    velocity,
    visualization_message,
)
from server.vda5050.schemas import Topic
from server.vda5050.settings import Vda5050Settings
from server.vda5050.snapshot import order_snapshot
from server.vda5050.transport import MqttLink, connection_state
from server.vda5050.vehicle import Vehicle
from server.vda5050.work_source import WorkSource

log = logging.getLogger("carga.vda5050")

#: Wall seconds between looks at whether a periodic message is due.
_TIMER_S = 0.05


class Vda5050Bridge:
    """carga as a VDA 5050 vehicle.

    Args:
        runtime: the running navigation runtime orders are handed to.
        settings: the link's settings (``Vda5050Settings.from_env()``).
        model: the robot model the factsheet describes.
        work_source: the console's work source; with ``jobs`` every order is refused with an
            ``orderError`` (the link still reports the robot's state).
    """

    def __init__(
        self,
        runtime: Runtime,
        settings: Vda5050Settings,
        model: RobotModel = P3DX,
        work_source: WorkSource = "vda5050",
    ) -> None:
        self.runtime = runtime
        self.settings = settings
        self.model = model
        self.headers = Headers(settings.manufacturer, settings.serial_number)
        self.vehicle = Vehicle(runtime, settings, self.headers, work_source)
        self.link = MqttLink(settings, self.headers, self._on_message, self._on_connect)
        self._tasks: list[asyncio.Task[None]] = []
        self._last_state_s = 0.0
        self._last_vis_s = 0.0
        self._lock = asyncio.Lock()

    async def start(self) -> None:
        """Connect to the broker and follow the runtime."""
        self.link.start()
        loop = asyncio.get_running_loop()
        self._tasks = [
            loop.create_task(self._follow_ticks(), name="carga-vda5050-ticks"),
            loop.create_task(self._timer(), name="carga-vda5050-timer"),
        ]

    async def stop(self) -> None:
        """Stop following the runtime; OFFLINE, then disconnect."""
        for task in self._tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks = []
        await self.link.stop()

    def status(self) -> dict[str, Any]:
        """The link for ``/api/v1/health`` and the dashboard."""
        v = self.vehicle
        return {
            "connection": connection_state(self.link),
            "broker": self.settings.broker,
            "topics": topic_base(self.settings),
            "work_source": v.work_source,
            "order_id": v.order.order_id if v.order else "",
            "order_update_id": v.order.update_id if v.order else 0,
            "last_node_id": v.last_node_id,
        }

    def snapshot(self) -> dict[str, Any]:
        """What the dashboard draws, as plain data (read-only; see :func:`order_snapshot`)."""
        return order_snapshot(self.vehicle, connection_state(self.link))

    # -- inputs -------------------------------------------------------------------------

    async def _on_message(self, topic: Topic, payload: bytes) -> None:
        try:
            async with self._lock:
                if topic == "order":
                    self.vehicle.on_order(payload)
                else:
                    await self.vehicle.on_instant_actions(payload)
                await self.vehicle.step()
        except Exception:  # a bug must not take the link down; the master sees no state change
            log.exception("vda5050: handling a %s message failed", topic)
        await self._publish_state()

    async def _on_connect(self) -> None:
        await self.link.publish(
            "factsheet", factsheet_message(self.headers, self.model, self.settings)
        )
        await self._publish_state()

    # -- outputs ------------------------------------------------------------------------

    async def _follow_ticks(self) -> None:
        async for message in self.runtime.subscribe():
            if message.get("type") != "tick":
                continue
            cmd = message.get("cmd") or {}
            try:
                async with self._lock:
                    changed = self.vehicle.note_tick(
                        float(message.get("t_s", 0.0)), str(message.get("status", "")),
                        float(cmd.get("v_mps", 0.0)), float(cmd.get("omega_radps", 0.0)),
                    )  # fmt: skip
                    changed |= await self.vehicle.step()
            except Exception:
                log.exception("vda5050: vehicle step failed")
                changed = False
            if changed:
                await self._publish_state()

    async def _timer(self) -> None:
        while True:
            await asyncio.sleep(_TIMER_S)
            now = time.monotonic()
            v, s = self.vehicle, self.settings
            if v.factsheet_due:
                v.factsheet_due = False
                await self.link.publish("factsheet", factsheet_message(self.headers, self.model, s))
            busy = v.driving or v.order is not None and not v.cancelled and not _done(v)
            interval = s.driving_state_interval_s if busy else s.state_interval_s
            if now - self._last_state_s >= interval:
                await self._publish_state()
            vis = s.visualization_interval_s
            if vis > 0 and now - self._last_vis_s >= vis:
                self._last_vis_s = now
                await self._publish_visualization()

    async def _publish_state(self) -> None:
        self._last_state_s = time.monotonic()
        if self.link.state != "ONLINE":
            return  # a state is sent on reconnect; no headerId is spent on one never sent
        await self.link.publish("state", self.vehicle.state_message())

    async def _publish_visualization(self) -> None:
        if self.link.state != "ONLINE":
            return
        obs = self.runtime.observation
        speed = velocity(obs.v_mps, obs.omega_radps) if obs is not None else None
        message = visualization_message(self.headers, self.vehicle.position(), speed)
        await self.link.publish("visualization", message)


def _done(v: Vehicle) -> bool:
    return v.order is None or v.next_index >= len(v.order.nodes)
