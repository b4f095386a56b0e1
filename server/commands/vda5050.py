"""``carga vda5050``: a tiny VDA 5050 master control, to try a vehicle's link by hand.

``send-order`` drives a vehicle through named stations of a map (the order starts at a
temporary node where the vehicle stands, as the standard suggests); ``instant`` sends one
instant action (``cancelOrder``, ``startPause``, ``stopPause``, ``stateRequest``, …);
``watch`` prints the vehicle's state messages.
"""

from __future__ import annotations

import argparse
import asyncio
import uuid
from pathlib import Path
from typing import Any

from core.errors import CargaError
from server.commands._io import add_json_flag, emit_json, log
from server.data import data_dir

_MAPS = data_dir("maps")


class MasterError(CargaError, ValueError):
    """A ``carga vda5050`` argument is wrong, or the vehicle did not answer."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``vda5050`` sub-command and its actions."""
    p = sub.add_parser(
        "vda5050",
        help="a tiny VDA 5050 master control: send orders and instant actions, watch state",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--broker", default="mqtt://127.0.0.1:1883", help="mqtt://HOST:PORT")
    p.add_argument("--manufacturer", default="carga", help="the vehicle's manufacturer level")
    p.add_argument("--serial-number", default="p3dx-1", help="the vehicle's serial number")
    p.add_argument("--interface-name", default="uagv", help="the first topic level")
    p.add_argument("--timeout", type=float, default=600.0, help="wall seconds to wait (600)")
    add_json_flag(p)
    actions = p.add_subparsers(dest="vda_action", required=True, metavar="ACTION")
    o = actions.add_parser("send-order", help="drive through named stations")
    o.add_argument("--nodes", required=True, help="stations in order, e.g. pickup_1,dropoff_2")
    o.add_argument("--map", default="warehouse", help="map name in maps/ or a .yaml path")
    o.add_argument("--order-id", default=None, help="the order id (default: a fresh UUID)")
    o.add_argument("--pick-drop", action="store_true", help="pick at the first, drop at the last")
    o.add_argument("--no-wait", action="store_true", help="send and return at once")
    i = actions.add_parser("instant", help="send one instant action")
    i.add_argument("action_type", help="e.g. cancelOrder, startPause, stopPause, stateRequest")
    w = actions.add_parser("watch", help="print state messages")
    w.add_argument("--count", type=int, default=10, help="how many states to print (10)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the chosen action."""
    from server.vda5050.settings import Vda5050Settings

    try:
        settings = Vda5050Settings(
            broker=args.broker,
            manufacturer=args.manufacturer,
            serial_number=args.serial_number,
            interface_name=args.interface_name,
        )
    except ValueError as err:
        raise MasterError(str(err)) from None
    report = asyncio.run(_run(args, settings))
    if args.json:
        emit_json(report)
    return 0 if report.get("ok", True) else 1


async def _run(args: argparse.Namespace, settings: Any) -> dict[str, Any]:
    import aiomqtt

    from server.vda5050.master import MasterControl, action

    try:
        async with MasterControl(settings, f"carga-cli-{uuid.uuid4().hex[:8]}") as master:
            if args.vda_action == "instant":
                await master.instant(action(args.action_type, "NONE"))
                return {"ok": True, "sent": args.action_type}
            if args.vda_action == "watch":
                return await _watch(master, args.count, args.timeout)
            return await _send_order(master, args)
    except aiomqtt.MqttError as err:
        raise MasterError(f"cannot reach the broker at {settings.broker}: {err}") from None
    except TimeoutError as err:
        raise MasterError(f"the vehicle did not answer in time: {err}") from None


async def _watch(master: Any, count: int, timeout_s: float) -> dict[str, Any]:
    last_id = -1
    for _ in range(count):
        s = await master.wait_for(
            "state", lambda m, after=last_id: int(m["headerId"]) > after, timeout_s
        )
        last_id = int(s["headerId"])
        log.info(
            "state %d: order %r/%d, last node %r, %d nodes left, driving %s, errors %s",
            s["headerId"], s["orderId"], s["orderUpdateId"], s["lastNodeId"],
            len(s["nodeStates"]), s["driving"], [e["errorType"] for e in s["errors"]],
        )  # fmt: skip
    return {"ok": True, "states": count}


async def _send_order(master: Any, args: argparse.Namespace) -> dict[str, Any]:
    from core.maps import load_map
    from server.vda5050.master import NodeSpec, action, order_message

    map_path = Path(args.map) if args.map.endswith(".yaml") else _MAPS / f"{args.map}.yaml"
    grid = load_map(map_path)
    names = [n.strip() for n in args.nodes.split(",") if n.strip()]
    unknown = [n for n in names if n not in grid.stations]
    if not names or unknown:
        raise MasterError(
            f"unknown stations {unknown} on map {grid.name!r}; it has "
            f"{', '.join(sorted(grid.stations))}"
        )
    state = await master.position_state(10.0)  # asks again: idle vehicles report every 30 s
    here = state["agvPosition"]
    if here["mapId"] != grid.name:
        raise MasterError(f"the vehicle is on map {here['mapId']!r}, not {grid.name!r}")
    nodes = [NodeSpec(f"start-{uuid.uuid4().hex[:6]}", here["x"], here["y"], None, (), 0.5)]
    for k, name in enumerate(names):
        x, y, theta = grid.stations[name]
        acts: tuple[dict[str, Any], ...] = ()
        if args.pick_drop and k in (0, len(names) - 1):
            acts = (action("pick" if k == 0 else "drop", "HARD"),)
        nodes.append(NodeSpec(name, x, y, theta, acts))
    order_id = args.order_id or str(uuid.uuid4())
    await master.send_order(order_message(master.headers, order_id, nodes, grid.name))
    log.info("order %s sent: %s", order_id, " → ".join(n.node_id for n in nodes))
    if args.no_wait:
        return {"ok": True, "order_id": order_id}
    final = await master.wait_for(
        "state",
        lambda s: (
            bool(s["errors"])
            or s["orderId"] == order_id
            and not s["nodeStates"]
            and all(a["actionStatus"] in ("FINISHED", "FAILED") for a in s["actionStates"])
        ),
        args.timeout,
    )
    ok = final["orderId"] == order_id and not final["errors"]
    log.info("order %s: last node %r, errors %s", order_id, final["lastNodeId"], final["errors"])
    return {"ok": ok, "order_id": order_id, "last_node_id": final["lastNodeId"],
            "errors": final["errors"]}  # fmt: skip
