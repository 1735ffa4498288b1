"""Measured curves from CSV files: a header line, then one row of numbers per point. Every
problem is one line naming the measurement's `file` field, the file, and the line, column and
cell where it is."""

from __future__ import annotations

import csv
import math

import numpy as np

from .._tables import ConfigError, resolve

#: a measured curve needs at least this many points
MIN_ROWS = 5


def read_columns(base, name, where, *, required, optional=(), alternatives=()):
    """The numeric columns of a CSV file.

    Arguments:
        base: directory that `name` is relative to.
        name: the `file` value from the config.
        where: the table's place in the config (messages name `<where>.file`).
        required: column names that must be present.
        optional: column names read when present.
        alternatives: further column-name sets of which one must be present complete (as
            `hz,real,imag` or `hz,magnitude,phase_deg`); the first complete one is read.

    Returns:
        dict column -> float array, every column of the same length (>= MIN_ROWS).
    """
    w = f"{where}.file"
    path = resolve(base, name, w)
    if not path.is_file():
        raise ConfigError(f"{w}: no such file: {name!r} (paths are relative to the config file)")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{w}: cannot read {name!r}: {exc.__class__.__name__}: {exc}") from None
    rows = [(k + 1, r) for k, r in enumerate(csv.reader(text.splitlines())) if r and any(c.strip() for c in r)]
    if not rows:
        raise ConfigError(f"{w}: {name!r} is empty (expected a header line such as {','.join(required)})")
    header = [c.strip() for c in rows[0][1]]
    want = list(required)
    if alternatives:
        chosen = next((alt for alt in alternatives if all(c in header for c in alt)), None)
        if chosen is None:
            sets = " or ".join(",".join(a) for a in alternatives)
            raise ConfigError(f"{w}: {name!r} needs the columns {sets}; its header is {','.join(header)!r}")
        want += [c for c in chosen if c not in want]
    for c in want:
        if c not in header:
            raise ConfigError(f"{w}: {name!r} has no column {c!r} (header: {','.join(header)!r})")
    cols = want + [c for c in optional if c in header and c not in want]
    at = {c: header.index(c) for c in cols}
    out = {c: [] for c in cols}
    for line, r in rows[1:]:
        for c in cols:
            j = at[c]
            cell = r[j].strip() if j < len(r) else ""
            try:
                v = float(cell)
            except ValueError:
                raise ConfigError(f"{w}: {name!r} line {line}, column {c!r}: not a number: {cell!r}") from None
            if not math.isfinite(v):
                raise ConfigError(f"{w}: {name!r} line {line}, column {c!r}: must be finite, got {cell!r}")
            out[c].append(v)
    n = len(rows) - 1
    if n < MIN_ROWS:
        raise ConfigError(f"{w}: {name!r} has {n} data rows; at least {MIN_ROWS} are needed")
    return {c: np.asarray(v, dtype=float) for c, v in out.items()}
