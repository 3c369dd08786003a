"""``tablegen`` command line: dispatches to the sub-command modules in ``tablegen.commands``.

Errors that a user can fix (bad configuration, out-of-range arguments, a trim that does not converge)
are raised as :class:`tablegen.errors.UserError` subclasses; they are printed as one clear line on
stderr and give exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from tablegen import __version__
from tablegen.commands import COMMANDS
from tablegen.errors import UserError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tablegen",
        description="First-principles rotor model and Q-SAM noise-table builder "
        "(trim, flight simulation, FW-H noise, tip-vortex wake).",
    )
    parser.add_argument("--version", action="version", version=f"tablegen {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"tablegen.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"tablegen.commands.{name}":
                continue  # sub-command not built yet
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"tablegen {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
