"""The ``carga`` command: one sub-command per module in ``server.commands``."""

from __future__ import annotations

import argparse
import importlib
import logging
import re
import sys
from collections.abc import Sequence
from typing import Any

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
    "calibrate",
    "vda5050",
)


#: A comma-separated list of numbers that starts with a minus (``-2.0,-0.5``, ``-1e3,2,0.5``).
#: argparse takes it for an option; one lone negative number it already reads as a value.
_NEGATIVE_NUMBERS = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)+$"
)


def join_negative_values(argv: Sequence[str]) -> list[str]:
    """``--start -2.0,-0.5`` → ``--start=-2.0,-0.5``, so every pose option takes negatives.

    Applied once to the whole command line (every sub-command, every option), instead of a
    per-option workaround; any other token is left as typed.
    """
    out: list[str] = []
    for token in argv:
        previous = out[-1] if out else ""
        if (
            _NEGATIVE_NUMBERS.match(token)
            and previous.startswith("--")
            and "=" not in previous
            and previous != "--"
        ):
            out[-1] = f"{previous}={token}"
        else:
            out.append(token)
    return out


class CargaParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose option values may be negative coordinate lists."""

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: Any = None
    ) -> tuple[argparse.Namespace, list[str]]:
        """As argparse, after ``join_negative_values`` (argv from ``sys.argv`` if None)."""
        argv = sys.argv[1:] if args is None else args
        return super().parse_known_args(join_negative_values(argv), namespace)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = CargaParser(prog="carga", description=__doc__)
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
