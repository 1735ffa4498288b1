"""Shared helpers of the analyses: units at the edges, input checks that work under tracing."""

from __future__ import annotations

import gc
import math
from typing import Any

import jax
import numpy as np

from .._errors import AnalysisError

ArrayLike = Any  # a number, a numpy or JAX array, or a tracer

RPM_TO_RAD_S = math.pi / 30.0

#: the label of each whirl code, used by every result, report, CLI output and plot:
#: +1 forward (the orbit turns with the spin), -1 backward, 0 none (at rest, or a planar orbit)
WHIRL_LABELS = {1: "forward", -1: "backward", 0: "none"}
_LABELS_BY_CODE = (WHIRL_LABELS[-1], WHIRL_LABELS[0], WHIRL_LABELS[1])  # indexed by code + 1


def rpm_to_rad_s(rpm: ArrayLike) -> ArrayLike:
    """Convert rpm to rad/s.

    >>> round(float(rpm_to_rad_s(60.0)), 6)
    6.283185
    """
    return rpm * RPM_TO_RAD_S


def rad_s_to_rpm(omega: ArrayLike) -> ArrayLike:
    """Convert rad/s to rpm."""
    return omega / RPM_TO_RAD_S


def is_concrete(x: Any) -> bool:
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(x))


def check_speeds(name: str, rpm: ArrayLike) -> None:
    """Reject non-finite speeds when the value is concrete (a no-op under tracing)."""
    if is_concrete(rpm):
        arr = np.asarray(rpm, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise AnalysisError(f"{name}: speeds must be finite, got {rpm!r}")


def check_count(count: int, n_modes: int, name: str = "count") -> int:
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 1 <= count <= n_modes:
        raise AnalysisError(f"{name}: must be an integer from 1 to {n_modes} (the model's modes), got {count!r}")
    return int(count)


def whirl_labels(codes: ArrayLike) -> str | list:
    """`WHIRL_LABELS` of a whirl code, or nested lists of them for an array of codes.

    Vectorised for large arrays (a Campbell diagram of 10^5 speeds): each distinct row of codes
    is labelled once.

    >>> whirl_labels([[1, -1], [0, 1]])
    [['forward', 'backward'], ['none', 'forward']]
    """
    arr = np.asarray(codes)
    if arr.size and (arr.min() < -1 or arr.max() > 1 or not np.all(arr == np.round(arr))):
        bad = arr[~np.isin(arr, (-1, 0, 1))].ravel()[0]
        raise AnalysisError(f"whirl: codes are -1, 0 or +1, got {bad!r}")
    arr = arr.astype(np.int64)
    if arr.ndim == 0:
        return WHIRL_LABELS[int(arr)]
    if arr.ndim == 1:
        return [_LABELS_BY_CODE[c + 1] for c in arr.tolist()]
    rows = arr.reshape(-1, arr.shape[-1])
    if rows.shape[1] <= 39:  # each row as one base-3 integer (3^39 < 2^63): a cheap 1-D unique
        keys = (rows + 1) @ (3 ** np.arange(rows.shape[1], dtype=np.int64))
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        unique = rows[first]
    else:
        unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    labelled = [[_LABELS_BY_CODE[c + 1] for c in row] for row in unique.tolist()]
    # independent lists, built with the cyclic garbage collector paused: it would otherwise
    # rescan the growing result again and again (100,000 rows: 0.3 s instead of 0.02 s)
    collecting = gc.isenabled()
    gc.disable()
    try:
        flat = [list(labelled[i]) for i in inverse.ravel().tolist()]
        for n in reversed(arr.shape[1:-1]):
            flat = [flat[i : i + n] for i in range(0, len(flat), n)]
    finally:
        if collecting:
            gc.enable()
    return flat
