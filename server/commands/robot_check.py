"""``carga robot-check``: connect to an ARCOS robot, drive 0.2 m out and back, report."""

from __future__ import annotations

import argparse
import asyncio
from typing import Any

from server.arcos.link import parse_robot_url
from server.commands import summary
from server.commands._io import add_json_flag, emit_json, log
from server.robots import ArcosRobot, drive_distance

DISTANCE_M = 0.2
SPEED_MPS = 0.1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``robot-check`` sub-command."""
    p = sub.add_parser(
        "robot-check",
        help=summary("robot-check"),
        description=(
            "Connect over ARCOS, print the robot's name/type/subtype, battery and sonar count, "
            "drive 0.2 m forward at 0.1 m/s and back (position-controlled stops), report the "
            "odometric distances and disconnect. The robot needs 0.3 m of free space ahead."
        ),
    )
    p.add_argument(
        "--robot",
        required=True,
        help="tcp://HOST:PORT (e.g. tcp://127.0.0.1:8101) or serial:///dev/ttyUSB0?baud=9600",
    )
    add_json_flag(p)
    p.set_defaults(run=run)


async def check(url: str) -> dict[str, Any]:
    """The check itself; the report as a dict."""
    robot = ArcosRobot(url)
    c = robot.client
    try:
        await robot.connect()
        seen: set[int] = set()
        for _ in range(5):
            seen.update((await c.next_state()).fired)
        decel = c.config.trans_decel / 1000.0 if c.config and c.config.trans_decel else 0.3
        forward = await drive_distance(robot, DISTANCE_M, SPEED_MPS, decel)
        back = -(await drive_distance(robot, -DISTANCE_M, SPEED_MPS, decel))
        state = await c.next_state()
        seen.update(s.index for s in state.sonars)
    finally:
        await robot.close()
    ident = c.identity
    assert ident is not None
    return {
        "ok": True,
        "name": ident.name,
        "type": ident.type,
        "subtype": ident.subtype,
        "battery_v": state.battery_v,
        "sonar_count": len(seen),
        "forward_m": round(forward, 4),
        "back_m": round(back, 4),
        "final_pose": [round(state.pose.x, 4), round(state.pose.y, 4), round(state.pose.theta, 4)],
        "parser": {
            "packets": c.parser.stats.packets,
            "bad_checksums": c.parser.stats.bad_checksums,
            "garbage_bytes": c.parser.stats.garbage_bytes,
        },
    }


def run(args: argparse.Namespace) -> int:
    """Entry point of ``carga robot-check``."""
    parse_robot_url(args.robot)  # a bad address fails before anything else
    report = asyncio.run(check(args.robot))
    if args.json:
        emit_json(report)
    else:
        print(f"robot:    {report['name']} ({report['type']} / {report['subtype']})")
        print(f"battery:  {report['battery_v']:.1f} V")
        print(f"sonars:   {report['sonar_count']} reporting")
        print(f"forward:  {report['forward_m']:.4f} m (asked {DISTANCE_M} m at {SPEED_MPS} m/s)")
        print(f"back:     {report['back_m']:.4f} m")
        x, y, th = report["final_pose"]
        print(f"odometry: x {x:+.4f} m, y {y:+.4f} m, theta {th:+.4f} rad")
    log.debug("robot-check done")
    return 0
