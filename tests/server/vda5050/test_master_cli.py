"""``carga vda5050``: the operators' master control drives the vehicle through stations."""

from __future__ import annotations

import argparse

import pytest

from server.commands import vda5050 as command
from tests.server.vda5050.conftest import Rig


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="carga")
    command.register(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


async def test_send_order_drives_through_named_stations(rig: Rig) -> None:
    s = rig.bridge.settings
    args = parse(["vda5050", "--broker", s.broker, "--serial-number", s.serial_number,
                  "--timeout", "40", "send-order", "--nodes", "goal", "--map", "courtyard",
                  "--pick-drop"])  # fmt: skip
    report = await command._run(args, s)
    assert report["ok"] and report["last_node_id"] == "goal" and report["errors"] == []
    pose = rig.runtime.state().pose
    assert pose is not None and abs(pose.x - 7.87) <= 0.15 and abs(pose.y - 2.98) <= 0.15


async def test_send_order_names_the_stations_a_map_has(rig: Rig) -> None:
    s = rig.bridge.settings
    args = parse(["vda5050", "--broker", s.broker, "--serial-number", s.serial_number,
                  "send-order", "--nodes", "pickup_9", "--map", "courtyard"])  # fmt: skip
    with pytest.raises(command.MasterError, match="unknown stations .*goal, home"):
        await command._run(args, s)


def test_a_bad_broker_url_is_a_clear_error() -> None:
    args = parse(["vda5050", "--broker", "http://x", "instant", "stateRequest"])
    with pytest.raises(command.MasterError, match="mqtt://host:port"):
        command.run(args)
