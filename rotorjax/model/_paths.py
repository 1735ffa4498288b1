"""Numeric model values addressed by path: `bearing.lower.kxx`, `disk.separator.Id`,
`shaft.0.od`, `material.steel.E`. Used by identification, sensitivities and Monte Carlo."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import jax
import numpy as np

from .._errors import ModelError
from ._rotor import BEARING_FIELDS, STRUCTURES, Rotor, support_structure

_FIELDS = {
    "material": ("E", "rho", "nu"),
    "shaft": ("length", "od", "id"),
    "disk": ("mass", "Id", "Ip"),
    "bearing": BEARING_FIELDS,
}


def _locate(rotor: Rotor, path: str):
    """Return (group, index-or-key, field) for a path, or raise ModelError."""
    parts = path.split(".") if isinstance(path, str) else []
    if len(parts) != 3 or parts[0] not in _FIELDS:
        raise ModelError(f"path: {path!r} is not of the form <material|shaft|disk|bearing>.<name or index>.<field>")
    group, key, field = parts
    if field not in _FIELDS[group]:
        raise ModelError(f"path: {path!r}: unknown field {field!r}; {group} fields: {', '.join(_FIELDS[group])}")
    if group == "material":
        if key not in rotor.materials:
            raise ModelError(f"path: {path!r}: no material {key!r}; materials: {', '.join(rotor.materials)}")
        return group, key, field
    items = {"shaft": rotor.sections, "disk": rotor.disks, "bearing": rotor.bearings}[group]
    names = [getattr(it, "name", "") for it in items]
    if key in names and key:
        return group, names.index(key), field
    if key.isdigit() and int(key) < len(items):
        return group, int(key), field
    known = ", ".join(n or str(i) for i, n in enumerate(names)) or "none"
    raise ModelError(f"path: {path!r}: no {group} {key!r}; {group}s: {known}")


def check_path(rotor: Rotor, path: str) -> str:
    """Validate a path; return it unchanged (raises ModelError naming it otherwise)."""
    _locate(rotor, path)
    return path


def get_value(rotor: Rotor, path: str) -> Any:
    """The value at `path` (a leaf of the rotor pytree)."""
    group, key, field = _locate(rotor, path)
    if group == "material":
        return getattr(rotor.materials[key], field)
    items = {"shaft": rotor.sections, "disk": rotor.disks, "bearing": rotor.bearings}[group]
    return getattr(items[key], field)


def value_paths(rotor: Rotor) -> list[str]:
    """Every numeric model value's path, in a stable order."""
    out = [f"material.{k}.{f}" for k in rotor.materials for f in _FIELDS["material"]]
    out += [f"shaft.{i}.{f}" for i in range(len(rotor.sections)) for f in _FIELDS["shaft"]]
    out += [f"disk.{n}.{f}" for n in rotor.disk_names() for f in _FIELDS["disk"]]
    out += [f"bearing.{n}.{f}" for n in rotor.bearing_names() for f in _FIELDS["bearing"]]
    return out


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def replace_values(rotor: Rotor, values: Mapping[str, Any], *, structure: str | None = None) -> Rotor:
    """A new rotor with the values at the given paths replaced (pure; works under jit/vmap/grad).

    The solver `structure` is re-derived when all bearing values are concrete. When traced
    values change bearings, the structure only ever becomes more general: replacing `kxx`
    and `kyy` of a bearing by the same object keeps an isotropic model isotropic; replacing
    one of them alone, or any cross-coupling or damping term, leaves it to the Hermitian or
    general solver, so a fit or a sample never silently uses a solver that assumes a
    symmetry it breaks.

    Arguments:
        rotor: the model.
        values: {path: value}.
        structure: force the solver structure instead (the caller vouches for it; e.g.
            sensitivities of an isotropic model, where derivatives with respect to kxx alone
            are those of the circular whirl modes).

    Example (a stiffer lower bearing: isotropic when kxx and kyy change together)::

        >>> import rotorjax as rj
        >>> rotor = rj.examples.acww1000()
        >>> stiff = rj.replace_values(rotor, {"bearing.lower.kxx": 2e8, "bearing.lower.kyy": 2e8})
        >>> rj.get_value(stiff, "bearing.lower.kxx"), stiff.structure
        (200000000.0, 'isotropic')
        >>> rj.replace_values(rotor, {"bearing.lower.kxx": 2e8}).structure
        'hermitian'
    """
    materials = dict(rotor.materials)
    sections = list(rotor.sections)
    disks = list(rotor.disks)
    bearings = list(rotor.bearings)
    changed_bearings: dict[int, dict] = {}
    for path, value in values.items():
        group, key, field = _locate(rotor, path)
        if group == "material":
            materials[key] = dataclasses.replace(materials[key], **{field: value})
        elif group == "shaft":
            sections[key] = dataclasses.replace(sections[key], **{field: value})
        elif group == "disk":
            disks[key] = dataclasses.replace(disks[key], **{field: value})
        else:
            bearings[key] = dataclasses.replace(bearings[key], **{field: value})
            changed_bearings.setdefault(key, {})[field] = value
    if structure is None:
        structure = _structure_after(rotor.structure, bearings, changed_bearings)
    return dataclasses.replace(
        rotor,
        materials=materials,
        sections=tuple(sections),
        disks=tuple(disks),
        bearings=tuple(bearings),
        structure=structure,
    )


_ORDER = {s: i for i, s in enumerate(STRUCTURES)}


def _structure_after(old: str, bearings, changed: dict) -> str:
    if not changed:
        return old
    leaves = [getattr(b, f) for b in bearings for f in BEARING_FIELDS]
    if all(_is_concrete(x) and np.ndim(x) == 0 for x in leaves):
        return support_structure(bearings)
    need = old
    for i, fields in changed.items():
        b = bearings[i]
        if any(f in fields for f in ("cxx", "cyy", "cxy", "cyx")):
            need = "general"
        if ("kxy" in fields) or ("kyx" in fields):
            need = max(need, "general" if b.kxy is not b.kyx else "hermitian", key=_ORDER.get)
        if ("kxx" in fields) != ("kyy" in fields) or ("kxx" in fields and fields["kxx"] is not fields["kyy"]):
            need = max(need, "hermitian", key=_ORDER.get)
    return max(old, need, key=_ORDER.get)
