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
from server.commands import COMMANDS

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


def chosen_command(argv: Sequence[str]) -> str | None:
    """The sub-command named on the command line (the first token that is one), if any."""
    return next((token for token in argv if token in COMMANDS), None)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser: every sub-command registered in full, or, given the command line,
    only the one it names (the others listed by name and help, their modules not imported:
    ``carga --help`` and ``carga plan`` start without numba, scipy and matplotlib of the
    commands that do not run)."""
    parser = CargaParser(prog="carga", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = None if argv is None else chosen_command(argv)
    for name, (module, summary) in COMMANDS.items():
        if argv is None or name == chosen:
            importlib.import_module(f"server.commands.{module}").register(sub)
        else:
            sub.add_parser(name, help=summary)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; exit status 2 with one line on stderr for a user error."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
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
            from server.commands._io import emit_json  # numpy: only on this path

            emit_json({"ok": False, "kind": err.kind, "error": str(err)})
        return 2


if __name__ == "__main__":
    sys.exit(main())
