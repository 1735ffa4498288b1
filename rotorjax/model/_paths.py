"""Numeric model values addressed by path: `bearing.lower.kxx`, `disk.separator.Id`,
`shaft.0.od`, `material.steel.E`, `housing.pedestal.mass`, one entry of a bearing's speed
table, `bearing.upper.kxx.2` (the coefficient at the table's third speed), and a layer's
diameters, `shaft.0.layer.1.od` (the second layer over section 0). Used by
identification, sensitivities and Monte Carlo.

A coefficient given as a table has no 3-part path (it is not one number); each entry has its
own. `housing.<name>.mass` sets both `mx` and `my` (and reads them where they are equal).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import ModelError
from ._fields import FIELDS, VARIANT_FIELDS
from ._rotor import STRUCTURES, Rotor, support_structure
from ._support_base import SupportElement, support_type, support_types

_MATERIAL = ("E", "rho", "nu")
_SECTION = ("length", "od", "id")
_TAPER = ("od_end", "id_end")
_LAYER = ("od", "id")


def _names(group):
    return tuple(f.name for f in FIELDS[group])


def _items(rotor, group):
    """The items of a group: shaft sections, disks, or the support elements of a type."""
    if group == "shaft":
        return rotor.sections
    if group == "disk":
        return rotor.disks
    return rotor.supports_of(group)


def _read(item, field):
    """The value of `field` of `item` (a support element's alias: its first field)."""
    return item.read(field) if isinstance(item, SupportElement) else getattr(item, field)


def _locate_layer(rotor: Rotor, path: str, parts: list):
    """`_locate` of a layer's value, shaft.<section>.layer.<j>.<od|id>: ("shaft", i, "layer.od", j)."""
    _, key, _, j, field = parts
    if field not in _LAYER:
        raise ModelError(f"path: {path!r}: unknown layer field {field!r}; layer fields: {', '.join(_LAYER)}")
    n = len(rotor.sections)
    if not (key.isdigit() and int(key) < n):
        raise ModelError(f"path: {path!r}: no shaft section {key!r}; sections: 0 to {n - 1}")
    layers = rotor.sections[int(key)].layers
    if not layers:
        raise ModelError(f"path: {path!r}: shaft section {key} has no layers")
    if not (j.isdigit() and int(j) < len(layers)):
        raise ModelError(f"path: {path!r}: layer index must be 0 to {len(layers) - 1}, got {j!r}")
    return "shaft", int(key), f"layer.{field}", int(j)


def _locate(rotor: Rotor, path: str):
    """Return (group, index-or-key, field, table index or None) for a path, or raise ModelError
    (a layer's value: field "layer.od" / "layer.id" and the layer's index, `_locate_layer`)."""
    parts = path.split(".") if isinstance(path, str) else []
    if len(parts) == 5 and parts[0] == "shaft" and parts[2] == "layer":
        return _locate_layer(rotor, path, parts)
    groups = tuple(FIELDS)
    if len(parts) not in (3, 4) or parts[0] not in groups:
        raise ModelError(
            f"path: {path!r} is not of the form <{'|'.join(groups)}>.<name or index>.<field>"
            " (or bearing.<name>.<coefficient>.<table index>, shaft.<section>.layer.<index>.<od|id>)"
        )
    group, key, field = parts[:3]
    allowed = _MATERIAL if group == "material" else _names(group)
    variant_fields = tuple(f.name for f in VARIANT_FIELDS.get(group, ()))
    if field not in allowed and field not in variant_fields:
        raise ModelError(f"path: {path!r}: unknown field {field!r}; {group} fields: {', '.join(allowed)}")
    if group == "material":
        if key not in rotor.materials:
            raise ModelError(f"path: {path!r}: no material {key!r}; materials: {', '.join(rotor.materials)}")
        if len(parts) == 4:
            raise ModelError(f"path: {path!r}: only bearing coefficients have table entries")
        return group, key, field, None
    items = _items(rotor, group)
    names = [getattr(it, "name", "") for it in items]
    if key in names and key:
        i = names.index(key)
    elif key.isdigit() and int(key) < len(items):
        i = int(key)
    else:
        known = ", ".join(n or str(j) for j, n in enumerate(names)) or "none"
        raise ModelError(f"path: {path!r}: no {group} {key!r}; {group}s: {known}")
    item = items[i]
    if variant_fields and isinstance(item, SupportElement) and field not in {f.name for f in item.fields}:
        own = ", ".join(f.name for f in item.fields)
        kind = getattr(item, "variant", group)
        raise ModelError(f"path: {path!r}: {group} {key!r} ({kind}) has no field {field!r}; its fields: {own}")
    if group == "shaft" and field in _TAPER and getattr(item, field) is None:
        raise ModelError(f"path: {path!r}: shaft section {key} is not tapered (give od_end / id_end in the model)")
    support = type(item) if isinstance(item, SupportElement) else support_type(group)
    joined = support.aliases.get(field, ()) if support else ()
    if joined and not all(_equal(getattr(item, joined[0]), getattr(item, f)) for f in joined):
        use = " or ".join(f".{f}" for f in joined)
        raise ModelError(f"path: {path!r}: {group} {key!r} has {' != '.join(joined)}; use {use}")
    table = support is not None and np.ndim(item.read(field)) > 0
    if len(parts) == 4:
        if not table:
            raise ModelError(f"path: {path!r}: {group} {key!r} has no table for {field!r} (use {'.'.join(parts[:3])})")
        n = np.shape(item.read(field))[0]
        if not parts[3].isdigit() or int(parts[3]) >= n:
            raise ModelError(f"path: {path!r}: table index must be 0 to {n - 1}, got {parts[3]!r}")
        return group, i, field, int(parts[3])
    if table:
        n = np.shape(item.read(field))[0]
        raise ModelError(
            f"path: {path!r}: {field} of {group} {key!r} is a table of {n} values; address an entry, "
            f"{path}.0 to {path}.{n - 1}"
        )
    return group, i, field, None


def _equal(a, b) -> bool:
    if a is b:
        return True
    if isinstance(a, jax.core.Tracer) or isinstance(b, jax.core.Tracer):
        return False
    return bool(np.all(np.asarray(a) == np.asarray(b)))


def check_path(rotor: Rotor, path: str) -> str:
    """Validate a path; return it unchanged (raises ModelError naming it otherwise)."""
    _locate(rotor, path)
    return path


def get_value(rotor: Rotor, path: str) -> Any:
    """The value at `path` (a leaf of the rotor pytree, or one entry of a table)."""
    group, key, field, entry = _locate(rotor, path)
    if group == "material":
        return getattr(rotor.materials[key], field)
    item = _items(rotor, group)[key]
    if field.startswith("layer."):
        return getattr(item.layers[entry], field[len("layer.") :])
    value = _read(item, field)
    return value if entry is None else jnp.asarray(value)[entry]


def value_paths(rotor: Rotor) -> list[str]:
    """Every numeric model value's path, in a stable order."""
    out = [f"material.{k}.{f}" for k in rotor.materials for f in _MATERIAL]
    for i, s in enumerate(rotor.sections):
        out += [f"shaft.{i}.{f}" for f in _SECTION]
        out += [f"shaft.{i}.{f}" for f in _TAPER if getattr(s, f) is not None]
        out += [f"shaft.{i}.layer.{j}.{f}" for j in range(len(s.layers)) for f in _LAYER]
    out += [f"disk.{n}.{f}" for n in rotor.disk_names() for f in _names("disk")]
    for group in support_types():
        for i, s in enumerate(rotor.supports_of(group)):
            n = s.name or str(i)
            for f in s.value_fields():
                v = s.read(f)
                out += [f"{group}.{n}.{f}.{j}" for j in range(np.shape(v)[0])] if np.ndim(v) else [f"{group}.{n}.{f}"]
    return out


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def _replaced(item, changes: dict):
    """`item` with {(field, entry or None): value} applied. Where two paired fields were equal
    and receive the very same values at the same entries, they stay one object, so an isotropic
    support given linked values stays isotropic under tracing."""
    new = {}
    layered = {(f, e): v for (f, e), v in changes.items() if f.startswith("layer.")}
    if layered:
        layers = list(item.layers)
        for (field, j), value in layered.items():
            layers[j] = dataclasses.replace(layers[j], **{field[len("layer.") :]: value})
        new["layers"] = tuple(layers)
        changes = {k: v for k, v in changes.items() if k not in layered}
    # a support element's pairs (kxx, kyy; ...: `SupportElement.pairs`) and aliases (a housing's mass)
    aliases = getattr(type(item), "aliases", {})
    targets = lambda f: aliases.get(f, (f,))
    for (field, entry), value in changes.items():
        for f in targets(field):
            old = new.get(f, getattr(item, f))
            new[f] = value if entry is None else jnp.asarray(old, dtype=float).at[entry].set(value)
    for a, b in getattr(type(item), "pairs", ()):
        if a in new and b in new and _equal(getattr(item, a), getattr(item, b)):
            ca = {e: v for (f, e), v in changes.items() if a in targets(f)}
            cb = {e: v for (f, e), v in changes.items() if b in targets(f)}
            if ca.keys() == cb.keys() and all(ca[e] is cb[e] for e in ca):
                new[b] = new[a]
    return dataclasses.replace(item, **new)


_ORDER = {s: i for i, s in enumerate(STRUCTURES)}


def replace_values(rotor: Rotor, values: Mapping[str, Any], *, structure: str | None = None) -> Rotor:
    """A new rotor with the values at the given paths replaced (pure; works under jit/vmap/grad).

    The solver `structure` is re-derived from the support elements. Traced values never look
    equal to anything but themselves, so under tracing the structure only becomes more general:
    replacing `kxx` and `kyy` of a bearing by the same object (or the same table entries by the
    same objects) keeps an isotropic model isotropic; replacing one of them alone, or any
    cross-coupling or damping term, leaves it to the Hermitian or general solver, so a fit or a
    sample never silently uses a solver that assumes a symmetry it breaks.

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
    groups = {g: list(_items(rotor, g)) for g in ("shaft", "disk", *support_types())}
    changes: dict = {}
    for path, value in values.items():
        group, key, field, entry = _locate(rotor, path)
        if group == "material":
            materials[key] = dataclasses.replace(materials[key], **{field: value})
        else:
            changes.setdefault((group, key), {})[(field, entry)] = value
    for (group, key), ch in changes.items():
        groups[group][key] = _replaced(groups[group][key], ch)
    supports = {g: tuple(groups[g]) for g in support_types() if any(c == g for c, _ in changes)}
    new = rotor.with_supports(supports) if supports else rotor
    if structure is None:
        structure = rotor.structure
        if supports:
            derived = support_structure(new.supports)
            leaves = jax.tree_util.tree_leaves(new.supports)
            traced = not all(_is_concrete(x) for x in leaves)
            structure = max(structure, derived, key=_ORDER.get) if traced else derived
    return dataclasses.replace(
        new,
        materials=materials,
        sections=tuple(groups["shaft"]),
        disks=tuple(groups["disk"]),
        structure=structure,
    )
