"""The `rotorjax` command line: one subcommand module per analysis family.

Exit codes: 0 success, 1 an analysis ran but failed its goal (e.g. a fit did not converge),
2 bad input (a one-line message naming the field and value, never a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .._errors import RotorjaxError

#: subcommand modules, each with `register(subparsers)`; a module's commands set `func`
COMMAND_MODULES = ["._core", "._response"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rotorjax", description="Differentiable rotordynamics (JAX).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name, __name__).register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RotorjaxError as exc:
        print(f"rotorjax {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


__all__ = ["build_parser", "main"]
