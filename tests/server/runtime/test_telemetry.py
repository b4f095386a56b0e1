"""Typed telemetry: the runtime's ticks carry the belief; wire and type round-trip."""

from __future__ import annotations

import asyncio
import json
import math
from typing import Any

from core.geometry import Pose
from server.runtime import (
    Belief,
    CommandSent,
    EventMessage,
    Runtime,
    TickMessage,
    from_wire,
    to_wire,
)
from tests.server.runtime.conftest import HOME, ScriptedRobot, until

#: Every key the WebSocket's tick carried before messages were typed (clients read these).
WIRE_TICK_KEYS = {
    "type", "seq", "wall_s", "t_s", "status", "reason", "mode", "pose", "true_pose",
    "reference", "goal", "error_m", "v_mps", "omega_radps", "left_mps", "right_mps", "cmd",
    "sonar_m", "battery_v", "stalled", "zone", "replans", "estopped", "link_ok",
}  # fmt: skip


def a_tick() -> TickMessage:
    belief = Belief(
        t_s=1.5, pose=Pose(1.0, 2.0, 0.5), covariance=((0.01, 0.0, 0.0), (0.0, 0.02, 0.0),
        (0.0, 0.0, 0.003)), status="uncertain", score=0.7, std_xy_m=0.141, std_theta_rad=0.055,
        particles=((1.0, 2.0, 0.5), (1.1, 2.1, 0.4)),
    )  # fmt: skip
    return TickMessage(
        seq=7, wall_s=100.0, t_s=1.5, status="moving", reason="", mode="goal",
        pose=Pose(1.0, 2.0, 0.5), true_pose=None, reference=Pose(1.1, 2.0, 0.5),
        goal=Pose(5.0, 2.0, 0.0), error_m=0.1, v_mps=0.3, omega_radps=0.0, left_mps=0.3,
        right_mps=0.3, cmd=CommandSent(0.3, 0.01), sonar_m=(1.2, None), battery_v=12.8,
        stalled=False, zone="clear", replans=0, estopped=False, link_ok=True,
        localization=belief,
    )  # fmt: skip


def test_a_tick_round_trips_through_its_json_text() -> None:
    tick = a_tick()
    wire = json.loads(json.dumps(to_wire(tick)))
    assert WIRE_TICK_KEYS | {"localization"} == set(wire)
    assert wire["pose"] == {"x": 1.0, "y": 2.0, "theta": 0.5}
    assert wire["cmd"] == {"v_mps": 0.3, "omega_radps": 0.01}
    assert wire["localization"]["particles"] == [[1.0, 2.0, 0.5], [1.1, 2.1, 0.4]]
    assert from_wire(wire) == tick


def test_events_round_trip_and_job_messages_are_left_to_their_publisher() -> None:
    event = EventMessage(3.0, "link", "robot link lost: no SIP for 1.00 s")
    assert to_wire(event) == {"type": "event", "t_s": 3.0, "kind": "link",
                              "detail": "robot link lost: no SIP for 1.00 s"}  # fmt: skip
    assert from_wire(to_wire(event)) == event
    assert from_wire({"type": "job", "kind": "queued", "job": {"id": 3}}) is None


async def test_the_runtimes_ticks_carry_the_belief_and_every_tenth_a_cloud(
    scripted: tuple[Runtime, ScriptedRobot],
) -> None:
    runtime, robot = scripted
    ticks: list[TickMessage] = []
    stream = runtime.subscribe()

    async def listen() -> None:
        async for wire in stream:
            message = from_wire(wire)
            if isinstance(message, TickMessage):
                ticks.append(message)

    listener = asyncio.ensure_future(listen())
    await asyncio.sleep(0)
    robot.report(20)
    await until(lambda: len(ticks) == 20, "twenty ticks")
    listener.cancel()
    for tick in ticks:
        belief = tick.localization
        assert belief is not None and belief.status == "localized"
        assert math.dist((belief.pose.x, belief.pose.y), (HOME.x, HOME.y)) < 1e-9
        assert len(belief.covariance) == 3 and all(len(row) == 3 for row in belief.covariance)
        assert belief.t_s == tick.t_s
    with_cloud = [t.seq for t in ticks if t.localization and t.localization.particles]
    every = runtime.options.cloud_every
    assert with_cloud == [s for s in range(ticks[0].seq, ticks[-1].seq + 1) if s % every == 0]
    cloud: Any = ticks[with_cloud[0] - ticks[0].seq].localization
    assert 1 <= len(cloud.particles) <= runtime.options.cloud_max
    assert runtime.last_tick == ticks[-1]
