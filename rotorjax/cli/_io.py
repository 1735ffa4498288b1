"""Shared CLI helpers: argument types, output files, tables."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from .._errors import RotorjaxError


class OutputExists(RotorjaxError):
    """An output file exists (and --force was not given), or its directory does not."""


#: orjson options of every JSON document the CLI writes: 2-space indentation, numpy arrays
#: written directly (one vectorised pass, no Python floats), a final newline
JSON_OPTIONS = orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS | orjson.OPT_APPEND_NEWLINE


def speed_grid(text: str) -> np.ndarray:
    """Parse START:STOP:NUM (rpm) into a numpy grid."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, num = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:STOP:NUM (rpm), e.g. 0:10000:201, got {text!r}") from None
    if (
        not (math.isfinite(start) and math.isfinite(stop))
        or num < 1
        or start < 0
        or stop < start
        or (num > 1 and stop == start)
    ):
        raise argparse.ArgumentTypeError(f"expected 0 <= START < STOP finite and NUM >= 1 (rpm), got {text!r}")
    return np.linspace(start, stop, num)


def finite_float(name: str, *, positive: bool = False, nonnegative: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite float (> 0 with `positive`, >= 0 with `nonnegative`)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(v) or (positive and v <= 0) or (nonnegative and v < 0):
            cond = "> 0" if positive else (">= 0" if nonnegative else "finite")
            raise argparse.ArgumentTypeError(f"must be {cond}, got {text!r}")
        return v

    parse.__name__ = name
    return parse


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def check_writable(path: str | None, force: bool, flag: str) -> None:
    """Refuse to overwrite an existing file unless --force was given."""
    if path in (None, "-"):
        return
    p = Path(path)
    if p.exists() and not force:
        raise OutputExists(f"{flag}: {path} exists; pass --force to overwrite it")
    if not p.parent.exists():
        raise OutputExists(f"{flag}: directory {p.parent} does not exist")


def write_json(obj: Any, path: str | None) -> None:
    """Write `obj` as JSON to `path` (stdout for None or "-"); numpy arrays are written as
    nested lists of numbers by orjson itself (non-finite floats become null)."""
    data = orjson.dumps(obj, option=JSON_OPTIONS)
    if path in (None, "-"):
        sys.stdout.write(data.decode("utf-8"))
    else:
        Path(path).write_bytes(data)


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    line = lambda r: "  ".join(c.rjust(w) for c, w in zip(r, widths))
    return "\n".join([line(cells[0]), "  ".join("-" * w for w in widths)] + [line(r) for r in cells[1:]])


def add_model(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="model TOML file, or an embedded example name (acww1000)")


def add_force(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")


def out(text: str = "") -> None:
    sys.stdout.write(text + "\n")
