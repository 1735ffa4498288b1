"""Checks shared by the model builder, the identification config and the analyses: the keys of
a TOML table, a number field, an axial position on a node. Each raises the caller's error class
(a `RotorjaxError`) with one line naming the field and the value."""

from __future__ import annotations

import difflib
import math

import numpy as np

#: relative tolerance (of the shaft length) for a position to sit on a node
NODE_TOLERANCE = 1e-9


def check_keys(table, allowed, where, error):
    """`table` is a dict whose keys are all in `allowed` (a typo gets a "did you mean")."""
    if not isinstance(table, dict):
        raise error(f"{where}: expected a table, got {type(table).__name__} {table!r}")
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(key, allowed, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise error(f"{where}: unknown key '{key}'{hint}; allowed: {', '.join(allowed)}")


def number(table, key, where, error, *, required=True, default=None, positive=False, nonnegative=False):
    """`table[key]` as a finite float (`default` when absent and not `required`)."""
    if key not in table:
        if required:
            raise error(f"{where}.{key}: missing required key")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(f"{where}.{key}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise error(f"{where}.{key}: must be finite, got {value}")
    if positive and value <= 0:
        raise error(f"{where}.{key}: must be > 0, got {value}")
    if nonnegative and value < 0:
        raise error(f"{where}.{key}: must be >= 0, got {value}")
    return value


def node_on_shaft(positions, at: float, name: str, error) -> int:
    """Index of the node at axial position `at` (m) among the concrete node `positions`;
    raises unless `at` is on the shaft and on a node (within `NODE_TOLERANCE` of its length),
    naming the nearest nodes."""
    p = np.asarray(positions, dtype=float)
    total = float(p[-1])
    if at < -NODE_TOLERANCE * total or at > total * (1 + NODE_TOLERANCE):
        raise error(f"{name}: {at} m is off the shaft (0 to {total:.6g} m)")
    i = int(np.argmin(np.abs(p - at)))
    if abs(p[i] - at) > NODE_TOLERANCE * total:
        lo = int(np.nonzero(p <= at)[0].max())
        hi = int(np.nonzero(p >= at)[0].min())
        raise error(
            f"{name}: {at} m is not on a node; nearest nodes are {lo} at {p[lo]:.6g} m and {hi} at {p[hi]:.6g} m"
        )
    return i
