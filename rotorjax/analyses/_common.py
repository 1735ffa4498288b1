"""Shared helpers of the analyses: units at the edges, input checks that work under tracing."""

from __future__ import annotations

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
_LABEL_OF_CODE = np.array([WHIRL_LABELS[-1], WHIRL_LABELS[0], WHIRL_LABELS[1]], dtype=object)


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
    """`WHIRL_LABELS` of a whirl code, or nested lists of them for an array of codes (vectorised).

    >>> whirl_labels([[1, -1], [0, 1]])
    [['forward', 'backward'], ['none', 'forward']]
    """
    arr = np.asarray(codes)
    if arr.size and not np.all(np.isin(arr, (-1, 0, 1))):
        bad = arr[~np.isin(arr, (-1, 0, 1))].ravel()[0]
        raise AnalysisError(f"whirl: codes are -1, 0 or +1, got {bad!r}")
    labels = _LABEL_OF_CODE[arr.astype(np.int64) + 1]
    return labels.item() if arr.ndim == 0 else labels.tolist()
