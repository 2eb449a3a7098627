"""Command line: ``eelsweep <command> ...``; each command parses and calls one library function.

Commands live beside the code they drive; each module exposes ``register(subparsers)``
which adds its sub-parser(s) and sets ``func`` to a callable taking the parsed args and
returning the exit code.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: Modules that contribute sub-commands, in the order ``--help`` lists them.
COMMAND_MODULES = ("eelsweep.commands_simulate", "eelsweep.sweep.commands", "eelsweep.reproduce", "eelsweep.optimize.commands")


class _Parser(argparse.ArgumentParser):
    """Reports a bad command line in one line (and exit code 2), pointing to --help."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="eelsweep", description="Simulate and sweep an eel-inspired soft robot.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
