"""One module per ``carga`` sub-command; each exposes ``register(subparsers)``.

:data:`COMMANDS` names them with their one-line help, so ``carga --help`` lists every
command without importing any of their modules (numba, scipy and matplotlib load only for
the command that runs).
"""

from __future__ import annotations

#: Sub-command name → (module in ``server.commands``, one-line help).
COMMANDS: dict[str, tuple[str, str]] = {
    "plan": ("plan", "plan a path on a map"),
    "sim-server": (
        "sim_server",
        "serve a simulated P3-DX over ARCOS/TCP (ARIA programs and robot-check drive it)",
    ),
    "robot-check": (
        "robot_check",
        "connect to a robot, drive 0.2 m forward and back, report odometry",
    ),
    "track": ("track", "track a formula trajectory on the simulator"),
    "experiment": ("experiment", "run the thesis' experiments on the simulator"),
    "ident": ("ident", "identify process models from an input/output log"),
    "design": ("design", "design PID / 2-DOF PID gains by pole placement"),
    "serve": ("serve", "run the operator console: REST + WebSocket API and the 3-D scene"),
    "mission": ("mission", "drive the simulated robot to a goal (plan, track, avoid, replan)"),
    "bench": ("bench", "run a benchmark"),
    "calibrate": ("calibrate", "calibrate odometry (UMBmark)"),
    "warmup": ("warmup", "compile the numba kernels into their cache (make install runs it)"),
    "vda5050": (
        "vda5050",
        "a tiny VDA 5050 master control: send orders and instant actions, watch state",
    ),
}


def summary(command: str) -> str:
    """The one-line help of ``command`` (what ``carga --help`` shows for it)."""
    return COMMANDS[command][1]
