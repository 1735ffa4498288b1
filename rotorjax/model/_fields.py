"""The one table of numeric model fields: name, unit, meaning and allowed range, per group.

The model builder (TOML loader), value paths, the identification config, Monte Carlo samples
and the CLI all check values against these `Field`s, so a range lives in one place.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class Field:
    """One numeric model field.

    Arguments:
        name: the key in the model file and the last part of a value path.
        unit: SI unit ("" for a pure number).
        meaning: a few words for messages and documentation.
        low: lowest allowed value (None: no bound); `strict` excludes it.
        high: upper bound, excluded (None: no bound).
    """

    name: str
    unit: str
    meaning: str
    low: float | None = None
    strict: bool = False
    high: float | None = None

    def describe(self) -> str:
        """The allowed range in words: "> 0", ">= 0", "in (-1, 0.5)" or "any"."""
        if self.low is not None and self.high is not None:
            return f"in ({self.low:g}, {self.high:g})" if self.strict else f"in [{self.low:g}, {self.high:g})"
        if self.low is not None:
            return f"{'>' if self.strict else '>='} {self.low:g}"
        if self.high is not None:
            return f"< {self.high:g}"
        return "any finite number"

    def violations(self, values) -> np.ndarray:
        """Boolean mask of the (concrete) values outside the range (non-finite included)."""
        a = np.asarray(values, dtype=float)
        bad = ~np.isfinite(a)
        if self.low is not None:
            bad |= (a <= self.low) if self.strict else (a < self.low)
        if self.high is not None:
            bad |= a >= self.high
        return bad

    def check(self, value, where: str, error) -> None:
        """Raise `error` (one line naming `where` and the value) unless every value is in range."""
        a = np.asarray(value, dtype=float)
        bad = self.violations(a)
        if np.any(bad):
            v = float(a[bad].flat[0]) if a.ndim else float(a)
            if not math.isfinite(v):
                raise error(f"{where}: must be finite, got {v}")
            unit = f", {self.unit}" if self.unit else ""
            raise error(f"{where}: must be {self.describe()} ({self.meaning}{unit}), got {v}")


def _f(name, unit, meaning, **kw):
    return Field(name, unit, meaning, **kw)


MATERIAL_FIELDS = (
    _f("E", "Pa", "Young's modulus", low=0.0, strict=True),
    _f("rho", "kg/m^3", "density", low=0.0, strict=True),
    _f("nu", "", "Poisson's ratio", low=-1.0, strict=True, high=0.5),
)
SECTION_FIELDS = (
    _f("length", "m", "section length", low=0.0, strict=True),
    _f("od", "m", "outer diameter at the section start", low=0.0, strict=True),
    _f("id", "m", "inner diameter at the section start", low=0.0),
    _f("od_end", "m", "outer diameter at the section end (tapered section)", low=0.0, strict=True),
    _f("id_end", "m", "inner diameter at the section end (tapered section)", low=0.0),
)
DISK_FIELDS = (
    _f("mass", "kg", "disk mass", low=0.0, strict=True),
    _f("Id", "kg m^2", "diametral moment of inertia", low=0.0),
    _f("Ip", "kg m^2", "polar moment of inertia", low=0.0),
)
#: support coefficients (bearings and housings): direct terms >= 0, cross terms any sign
_COEFFICIENTS = (
    _f("kxx", "N/m", "direct stiffness in x", low=0.0),
    _f("kyy", "N/m", "direct stiffness in y", low=0.0),
    _f("kxy", "N/m", "cross-coupled stiffness, force in x per unit y"),
    _f("kyx", "N/m", "cross-coupled stiffness, force in y per unit x"),
    _f("cxx", "N s/m", "direct damping in x", low=0.0),
    _f("cyy", "N s/m", "direct damping in y", low=0.0),
    _f("cxy", "N s/m", "cross-coupled damping, force in x per unit y velocity"),
    _f("cyx", "N s/m", "cross-coupled damping, force in y per unit x velocity"),
)
BEARING_FIELD_TABLE = _COEFFICIENTS
HOUSING_FIELD_TABLE = (
    _f("mass", "kg", "housing mass in x and y", low=0.0, strict=True),
    _f("mx", "kg", "housing mass in x", low=0.0, strict=True),
    _f("my", "kg", "housing mass in y", low=0.0, strict=True),
    *_COEFFICIENTS,
    _f("loss_factor", "", "hysteretic loss factor of the housing's stiffness to the ground", low=0.0, high=2.0),
)
#: table speeds of a speed-dependent bearing (not a value path: the speeds are static)
TABLE_SPEED = _f("rpm", "rpm", "bearing table speed", low=0.0)

#: group (first part of a value path) -> its fields
FIELDS = {
    "material": MATERIAL_FIELDS,
    "shaft": SECTION_FIELDS,
    "disk": DISK_FIELDS,
    "bearing": BEARING_FIELD_TABLE,
    "housing": HOUSING_FIELD_TABLE,
}
#: group -> the fields of the support types sharing its table by `type` (a journal bearing's
#: geometry in `bearing`), which `field` finds too
VARIANT_FIELDS: dict = {}


def field(group: str, name: str) -> Field:
    """The `Field` `name` of `group` or of a variant sharing its table (KeyError if none)."""
    for f in (*FIELDS[group], *VARIANT_FIELDS.get(group, ())):
        if f.name == name:
            return f
    raise KeyError(f"{group}.{name}")


def field_of_path(path: str) -> Field | None:
    """The `Field` a value path (`bearing.upper.kxx`, `bearing.upper.kxx.2`, ...) addresses, or
    None when the path is not of that form."""
    parts = path.split(".") if isinstance(path, str) else []
    if len(parts) < 3 or parts[0] not in FIELDS:
        return None
    if len(parts) == 5 and parts[0] == "shaft" and parts[2] == "layer":  # shaft.<i>.layer.<j>.<od|id>
        parts = parts[:2] + parts[4:]
    try:
        return field(parts[0], parts[2])
    except KeyError:
        return None


__all__ = [
    "BEARING_FIELD_TABLE",
    "DISK_FIELDS",
    "FIELDS",
    "HOUSING_FIELD_TABLE",
    "MATERIAL_FIELDS",
    "SECTION_FIELDS",
    "TABLE_SPEED",
    "VARIANT_FIELDS",
    "Field",
    "field",
    "field_of_path",
]
