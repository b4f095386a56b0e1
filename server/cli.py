"""The ``carga`` command: one sub-command per module in ``server.commands``."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from core.errors import CargaError
from server.commands._io import emit_json

#: Sub-command modules; each defines ``register(subparsers)`` and sets ``run=`` on its parser.
COMMANDS: tuple[str, ...] = (
    "plan",
    "sim_server",
    "robot_check",
    "track",
    "experiment",
    "ident",
    "design",
    "serve",
    "mission",
    "bench",
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(prog="carga", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"server.commands.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; exit status 2 with one line on stderr for a user error."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        return int(args.run(args) or 0)
    except CargaError as err:
        print(f"carga {args.command}: {err}", file=sys.stderr)
        if getattr(args, "json", False):
            emit_json({"ok": False, "kind": err.kind, "error": str(err)})
        return 2


if __name__ == "__main__":
    sys.exit(main())
