"""The `rotorjax` command line: one subcommand module per analysis family.

Exit codes: 0 success, 1 an analysis ran but failed its goal (e.g. a fit did not converge),
2 bad input (a one-line message naming the field and value, never a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

from .._errors import RotorjaxError

#: subcommand modules, each with `register(subparsers)`; a module's commands set `func`
COMMAND_MODULES = ["._core", "._response", "._identify", "._design", "._fleet", "._scale", "._frf", "._convert"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rotorjax", description="Differentiable rotordynamics (JAX).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name, __name__).register(sub)
    return parser


def _enable_compilation_cache():
    """Persist compiled programs between runs (`ROTORJAX_CACHE_DIR`, default
    ~/.cache/rotorjax/jax; set it to "off" to disable): a repeated command skips compilation."""
    where = os.environ.get("ROTORJAX_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "rotorjax", "jax"))
    if where.strip().lower() in ("", "0", "off", "none", "false"):
        return
    import jax

    try:
        os.makedirs(where, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", where)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
    except (OSError, AttributeError):  # read-only home, or a JAX without the option
        pass


def main(argv: Sequence[str] | None = None) -> int:
    import jax

    # the command's own process: float64 everywhere, its own array code too (a library user's
    # process keeps its setting: rotorjax._float64)
    jax.config.update("jax_enable_x64", True)
    parser = build_parser()
    args = parser.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures go to files: no window, no display needed
    _enable_compilation_cache()

    def one_line(message, category, filename, lineno, file=None, line=None):
        # a warning is one line naming the command, as errors are (not Python's source echo)
        print(f"rotorjax {args.command}: warning: {message}", file=sys.stderr if file is None else file)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line
            return int(args.func(args) or 0)
    except RotorjaxError as exc:
        print(f"rotorjax {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


__all__ = ["build_parser", "main"]
