"""Shared helpers of the analyses: units at the edges, input checks that work under tracing."""

from __future__ import annotations

import math

import jax
import numpy as np

from .._errors import AnalysisError

RPM_TO_RAD_S = math.pi / 30.0
WHIRL_NAMES = {1: "forward", -1: "backward", 0: "none"}


def rpm_to_rad_s(rpm):
    """Convert rpm to rad/s."""
    return rpm * RPM_TO_RAD_S


def rad_s_to_rpm(omega):
    """Convert rad/s to rpm."""
    return omega / RPM_TO_RAD_S


def is_concrete(x) -> bool:
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(x))


def check_speeds(name: str, rpm):
    """Reject non-finite speeds when the value is concrete (a no-op under tracing)."""
    if is_concrete(rpm):
        arr = np.asarray(rpm, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise AnalysisError(f"{name}: speeds must be finite, got {rpm!r}")


def check_count(count, n_modes: int, name: str = "count") -> int:
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 1 <= count <= n_modes:
        raise AnalysisError(f"{name}: must be an integer from 1 to {n_modes} (the model's modes), got {count!r}")
    return int(count)


def whirl_names(codes) -> list:
    """Nested list of 'forward' / 'backward' / 'none' for an integer whirl array."""
    arr = np.asarray(codes)
    if arr.ndim == 0:
        return WHIRL_NAMES[int(arr)]
    return [whirl_names(a) for a in arr]
