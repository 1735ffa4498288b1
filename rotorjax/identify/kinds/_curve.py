"""What the measured curves (run-up curves and FRFs) share: their residual rows, and reading
their sigmas, ranges and positive columns from the config (one-line `ConfigError`s naming the
field and the value).

Rows of a curve of n points: ln(amplitude) (n rows, std `sigma_log`), then, with a phase, the
phase in radians (n rows, std `sigma_phase_deg`, differences wrapped); see
`rotorjax.identify.kinds.response_curve` for why.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from .._tables import ConfigError, num, number_pair
from ._csv import MIN_ROWS

DEFAULT_SIGMA_REL = 0.05
DEFAULT_SIGMA_PHASE_DEG = 5.0


class CurveRows:
    """Rows of a measured curve; needs `amplitude` (n,), `phase_deg` ((n,) or None),
    `sigma_log` (n,), `sigma_phase_deg` and the class table `QUANTITIES` {quantity: (unit,
    power of i w)} with the field `quantity`."""

    QUANTITIES: ClassVar[dict] = {}

    @property
    def unit(self) -> str:
        return self.QUANTITIES[self.quantity][0]

    @property
    def power(self) -> int:
        """(i w)^power turns a displacement (receptance) into the quantity."""
        return self.QUANTITIES[self.quantity][1]

    @property
    def points(self) -> int:
        return int(self.amplitude.shape[0])

    @property
    def size(self) -> int:
        return self.points * (1 if self.phase_deg is None else 2)

    @property
    def rows_measured(self) -> np.ndarray:
        rows = [np.log(self.amplitude)]
        if self.phase_deg is not None:
            rows.append(np.radians(self.phase_deg))
        return np.concatenate(rows)

    @property
    def rows_sigma(self) -> np.ndarray:
        rows = [self.sigma_log]
        if self.phase_deg is not None:
            rows.append(np.full(self.points, math.radians(self.sigma_phase_deg)))
        return np.concatenate(rows)

    @property
    def rows_wrap(self) -> np.ndarray:
        rows = [np.zeros(self.points, bool)]
        if self.phase_deg is not None:
            rows.append(np.ones(self.points, bool))
        return np.concatenate(rows)


def check_positive(where, name, columns):
    """Every value of the columns {label: array} is > 0 (the CSV line is named: line 1 is the
    header)."""
    for label, v in columns.items():
        bad = np.nonzero(v <= 0)[0]
        if bad.size:
            raise ConfigError(
                f"{where}.file: {name!r} line {int(bad[0]) + 2}, column {label!r}: must be > 0, got {v[bad[0]]:g}"
            )


def in_range(table, key, where, x, unit, name, what):
    """The mask of the points of `x` inside the optional `key = [lo, hi]` (None: all), with at
    least MIN_ROWS of them."""
    rng = number_pair(table, key, where, unit)
    if rng is None:
        return None
    keep = (x >= rng[0]) & (x <= rng[1])
    if int(keep.sum()) < MIN_ROWS:
        raise ConfigError(
            f"{where}.{key}: keeps {int(keep.sum())} of the {x.size} {what} of {name!r}; "
            f"at least {MIN_ROWS} are needed, got [{rng[0]:g}, {rng[1]:g}]"
        )
    return keep


def relative_sigma(table, where):
    return num(table, "sigma_rel", where, default=DEFAULT_SIGMA_REL, positive=True)


def phase_sigma(table, where):
    return num(table, "sigma_phase_deg", where, default=DEFAULT_SIGMA_PHASE_DEG, positive=True)
