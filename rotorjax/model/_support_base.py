"""The support element interface (`SupportElement`) and the registry of support types.

A support type is one pytree dataclass deriving from `SupportElement`, registered with
`register_support`: the model reader, value paths, assembly, the solver-path choice, the x/y
mirror of identification and the TOML writer look it up by its table key (`[[bearing]]`,
`[[housing]]`) instead of naming it. What each consumer reads:

* `table` (the model file's array of tables and the first part of value paths) and `fields`
  (`Field`s: name, unit, meaning, range) for the reader, value paths and range checks;
* `dofs(rotor)`, `stiffness(rpm, frequency)`, `damping(rpm, frequency)`, `mass()` for assembly,
  and `is_hysteretic` / `loss_stiffness(rpm)` for a loss factor (the complex stiffness' i eta k);
  `own_dofs` for a support with DOFs of its own (a housing's translations);
* `is_isotropic`, `is_symmetric`, `is_damped` (a loss factor counts), `is_speed_dependent`,
  `pairs` for the solver path;
* `mirror` (field -> field under x <-> y) for identification's mirror twin;
* `from_table` (its reader), `check_model` and `supported_nodes` for model validation.

An abstract base class (not a Protocol) so a type that misses a method fails when it is first
built, naming the method, rather than deep inside an assembly; subclasses are pytree dataclasses
(`rotorjax._pytree`), so every numeric field stays a differentiable leaf under jit/vmap/grad.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import ModelError
from .._validate import check_keys, node_on_shaft, number
from ._fields import FIELDS, VARIANT_FIELDS, Field

if TYPE_CHECKING:
    from ._rotor import Rotor


# ---- small helpers on concrete or traced values -------------------------------------------
def concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def same(a, b) -> bool:
    """a == b everywhere (concrete values) or the very same object (traced)."""
    if a is b:
        return True
    if not (concrete(a) and concrete(b)):
        return False
    return bool(np.all(np.asarray(a) == np.asarray(b)))


def zero(a) -> bool:
    return concrete(a) and bool(np.all(np.asarray(a) == 0))


def block(xx, xy, yx, yy):
    """[[xx, xy], [yx, yy]] of arrays of one shape -> (..., 2, 2)."""
    return jnp.stack([jnp.stack([xx, xy], axis=-1), jnp.stack([yx, yy], axis=-1)], axis=-2)


# ---- reading a model file's table -------------------------------------------------------------
@dataclasses.dataclass
class Reader:
    """What a support type's `from_table` reads a table with: the shaft's node positions (m),
    the support elements read so far ({table key: [elements]}, in registry order) and the
    one-line `ModelError` checks of the model builder."""

    positions: np.ndarray
    built: dict = dataclasses.field(default_factory=dict)

    def keys(self, table, allowed, where):
        check_keys(table, allowed, where, ModelError)

    def number(self, table, key, where, **kw):
        return number(table, key, where, ModelError, **kw)

    def field(self, table, f: Field, where, *, required=True, default=None):
        """`table[f.name]` as a number checked against the `Field` f (the one range table)."""
        value = self.number(table, f.name, where, required=required, default=default)
        if value is not None and f.name in table:
            f.check(value, f"{where}.{f.name}", ModelError)
        return value

    def name(self, table, where, seen, kind):
        """The table's optional `name`: a string, unique among the `kind`s (`seen`), not a
        plain number, without '.'."""
        name = table.get("name", "")
        if not isinstance(name, str):
            raise ModelError(f"{where}.name: expected a string, got {name!r}")
        if name:
            if name in seen:
                raise ModelError(f"{where}.name: two {kind}s named '{name}'")
            if name.isdigit():
                raise ModelError(f"{where}.name: '{name}' must not be a plain number (it would clash with indices)")
            if "." in name:
                raise ModelError(f"{where}.name: '{name}' must not contain '.'")
            seen.add(name)
        return name

    def node(self, table, where):
        """The shaft node at the table's axial position `at` (m)."""
        return node_on_shaft(self.positions, self.number(table, "at", where), f"{where}.at", ModelError)


# ---- the interface ------------------------------------------------------------------------
class SupportElement(abc.ABC):
    """A linear support element: springs, dampers and masses on a few global DOFs.

    Subclasses are `pytree_dataclass`es with a `name` (static) and, for one acting at a shaft
    node, a `node` (static); they set the class attributes below and implement the abstract
    methods. Blocks are small dense arrays on `dofs(rotor)`, x DOFs first, then the y DOFs, in
    SI units (N/m, N s/m, kg), jit-able and differentiable in every leaf.
    """

    #: the model file's array of tables (`[[bearing]]`) and the first part of value paths
    table: ClassVar[str]
    #: the numeric fields (name, unit, meaning, range) the reader checks and value paths address
    fields: ClassVar[tuple[Field, ...]]
    #: the x/y mirror of the fields: field -> its image under x <-> y (absent: itself)
    mirror: ClassVar[Mapping[str, str]] = MappingProxyType({})
    #: pairs of fields whose equality keeps the element isotropic (x and y) or Hermitian (cross
    #: terms): `replace_values` keeps such a pair one object when it is given one value
    pairs: ClassVar[tuple[tuple[str, str], ...]] = ()
    #: value-path names that set several fields together and read them where they are equal
    #: (a housing's `mass`: mx and my)
    aliases: ClassVar[Mapping[str, tuple[str, ...]]] = MappingProxyType({})
    #: names of the DOFs the element adds to the model, x DOFs first, then y, one of each per
    #: bending plane pair (a housing: its translations "x", "y"); () for none. They follow the
    #: shaft nodes' DOFs in each plane, in the order of `Rotor.supports`
    own_dofs: ClassVar[tuple[str, ...]] = ()
    #: the `Rotor` attribute holding the elements ("bearings", "housings"); None: a registered
    #: type of its own, kept in `Rotor.extra_supports[table]`
    rotor_field: ClassVar[str | None] = None
    #: True when `mass()` can be non-zero (assembly places mass blocks of these only)
    has_mass: ClassVar[bool] = False
    #: True when the blocks depend on the whirl frequency (`stiffness(rpm, frequency)`)
    is_frequency_dependent: ClassVar[bool] = False
    #: table speeds (rpm) of a speed-dependent element; () for none
    rpm: tuple = ()

    name: str

    # ---- assembly -----------------------------------------------------------------------
    @abc.abstractmethod
    def dofs(self, rotor: Rotor) -> tuple:
        """The global DOFs the element touches (static): its x DOFs first, then its y DOFs."""

    @abc.abstractmethod
    def stiffness(self, rpm=None, frequency=None):
        """Stiffness block on `dofs` at the rotor speed `rpm` (rpm; None: at rest), N/m, shape
        rpm.shape + (d, d). `frequency` (rad/s) is the whirl frequency for a frequency-dependent
        element; the assembly passes none (the solvers have no frequency-dependent support yet),
        so such an element gives its blocks at `frequency=None` too and says so in its facts."""

    @abc.abstractmethod
    def damping(self, rpm=None, frequency=None):
        """Damping block on `dofs` at `rpm` (and `frequency`, as `stiffness`), N s/m."""

    def mass(self):
        """Mass block on `dofs` (kg); none by default (then `has_mass` stays False)."""
        d = jnp.shape(self.stiffness())[-1]
        return jnp.zeros((d, d))

    @property
    def is_hysteretic(self) -> bool:
        """True when the element has a hysteretic (loss-factor) part: `loss_stiffness`."""
        return False

    def loss_stiffness(self, rpm=None):
        """Hysteretic stiffness block on `dofs` (N/m): the imaginary part of the element's
        complex stiffness k (1 + i eta) at a whirl frequency > 0; zeros by default."""
        return jnp.zeros_like(jnp.asarray(self.stiffness(rpm)))

    # ---- solver-path facts ---------------------------------------------------------------
    @property
    @abc.abstractmethod
    def is_damped(self) -> bool:
        """Some damping is not (concretely) zero."""

    @property
    @abc.abstractmethod
    def is_symmetric(self) -> bool:
        """Undamped with symmetric stiffness (kxy == kyx): a Hermitian pencil."""

    @property
    @abc.abstractmethod
    def is_isotropic(self) -> bool:
        """Undamped, the same in x and y, no cross-coupling: the real symmetric whirl problem."""

    @property
    def is_speed_dependent(self) -> bool:
        """True when the blocks change with the rotor speed (a table over `rpm`)."""
        return False

    def at_speed(self, rpm) -> SupportElement:
        """The constant element with this element's blocks at the speed `rpm` (scalar)."""
        return self

    def outside_speeds(self, kind: str, name: str, lo: float, hi: float) -> list:
        """Warnings (one line each) for an analysis over the concrete speeds lo..hi (rpm) of a
        speed-dependent element: by default, leaving its table `rpm` (end values held); none for
        a table with `extrapolation = "linear"` (asked for in the file, as ROSS extrapolates)."""
        out = []
        if getattr(self, "extrapolation", "hold") == "linear":
            return out
        if lo < self.rpm[0]:
            out.append(
                f"{kind} {name!r}: speeds below its table ({self.rpm[0]:g} rpm) use the coefficients at "
                f"{self.rpm[0]:g} rpm (end values held)"
            )
        if hi > self.rpm[-1]:
            out.append(
                f"{kind} {name!r}: speeds above its table ({self.rpm[-1]:g} rpm) use the coefficients at "
                f"{self.rpm[-1]:g} rpm (end values held)"
            )
        return out

    # ---- model file and validation ---------------------------------------------------------
    @classmethod
    def table_keys(cls) -> tuple:
        """The keys a `[[table]]` may have (default: name, at if the type has a node, the fields)."""
        has_node = "node" in {f.name for f in dataclasses.fields(cls)}
        return ("name", *(("at",) if has_node else ()), *(f.name for f in cls.fields))

    @classmethod
    def from_table(cls, table: dict, where: str, reader: Reader, seen: set) -> SupportElement:
        """The element of one `[[table]]` (default: an optional name, its node from `at` when the
        type has a node, and every field checked against its range; a field with a default in
        the dataclass may be left out). Raises ModelError naming the key and value."""
        reader.keys(table, cls.table_keys(), where)
        kw = {"name": reader.name(table, where, seen, cls.table)}
        defaults = {f.name: f.default for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
        if "node" in {f.name for f in dataclasses.fields(cls)}:
            kw["node"] = reader.node(table, where)
        for f in cls.fields:
            optional = f.name in defaults
            kw[f.name] = reader.field(table, f, where, required=not optional, default=defaults.get(f.name))
        return cls(**kw)

    @classmethod
    def check_model(cls, elements: list, built: dict, where: str) -> None:
        """Checks across the model once every table is read (`built`: {table: [elements]});
        none by default."""
        return None

    def supported_nodes(self, axis: str, built: dict) -> tuple:
        """The shaft nodes this element holds to the ground in `axis` ("x" or "y") with a
        stiffness > 0 at every table speed (the check that the rotor is supported)."""
        return ()

    # ---- value paths -------------------------------------------------------------------------
    def read(self, name: str):
        """The value of field `name` (an alias: its first field's)."""
        return getattr(self, self.aliases.get(name, (name,))[0])

    def value_fields(self) -> tuple:
        """The fields with a value path, in order: an alias where its fields are equal, its
        fields where they differ."""
        out = []
        targets = {t: a for a, ts in self.aliases.items() for t in ts}
        for f in self.fields:
            if f.name in self.aliases:
                if all(same(getattr(self, t), self.read(f.name)) for t in self.aliases[f.name]):
                    out.append(f.name)
            elif f.name in targets:
                a = targets[f.name]
                if not all(same(getattr(self, t), self.read(a)) for t in self.aliases[a]):
                    out.append(f.name)
            else:
                out.append(f.name)
        return tuple(out)


# ---- the registry ---------------------------------------------------------------------------
_TYPES: dict[str, type[SupportElement]] = {}


def register_support(cls: type[SupportElement]) -> type[SupportElement]:
    """Register a support type (a decorator, after `pytree_dataclass`): its `table` becomes a
    model-file table and a value-path group, its `fields` the group's fields in `FIELDS`."""
    if not (isinstance(cls, type) and issubclass(cls, SupportElement)):
        raise TypeError(f"{cls!r} is not a SupportElement subclass")
    key = getattr(cls, "table", None)
    if not isinstance(key, str) or not key.isidentifier():
        raise TypeError(f"{cls.__name__}.table must be a model-file table name, got {key!r}")
    if key in _TYPES and _TYPES[key] is not cls and _TYPES[key].__qualname__ != cls.__qualname__:
        raise TypeError(f"support table {key!r} is already registered by {_TYPES[key].__name__}")
    if key in FIELDS and key not in _TYPES and FIELDS[key] is not cls.fields:
        raise TypeError(f"{key!r} is a model group already; its support type must use FIELDS[{key!r}]")
    names = {f.name for f in cls.fields}
    for a, b in (*cls.mirror.items(), *cls.pairs):
        if a not in names or b not in names:
            raise TypeError(f"{cls.__name__}: mirror and pairs must name fields, got {a!r}, {b!r}")
    _TYPES[key] = cls
    FIELDS[key] = cls.fields
    return cls


_VARIANTS: dict[str, dict[str, type[SupportElement]]] = {}


def register_variant(cls: type[SupportElement]) -> type[SupportElement]:
    """Register a support type that shares another type's table and is chosen there by
    `type = "<cls.variant>"` (a journal bearing in `[[bearing]]`): the table's own type reads
    the other keys when `type` is absent and hands the table to the variant when it is given.
    Its elements live beside the table type's (`Rotor.bearings` may hold both); its fields are
    value paths of the table's group (`FIELDS_OF_VARIANTS`)."""
    key, name = getattr(cls, "table", None), getattr(cls, "variant", None)
    if support_type(key) is None or not isinstance(name, str):
        raise TypeError(f"{cls.__name__}: a variant needs a registered table and a `variant` name")
    _VARIANTS.setdefault(key, {})[name] = cls
    known = {f.name for f in VARIANT_FIELDS.get(key, ())} | {f.name for f in FIELDS[key]}
    VARIANT_FIELDS[key] = (*VARIANT_FIELDS.get(key, ()), *(f for f in cls.fields if f.name not in known))
    return cls


def variants(key: str) -> dict[str, type[SupportElement]]:
    """{type name: support type} of the variants registered in table `key`."""
    return dict(_VARIANTS.get(key, {}))


def unregister_support(key: str) -> None:
    """Remove the support type of table `key` (tests that register a type of their own)."""
    if _TYPES.pop(key, None) is not None:
        FIELDS.pop(key, None)


def support_types() -> dict[str, type[SupportElement]]:
    """{table key: support type}, in registration order (the order the reader reads them in)."""
    return dict(_TYPES)


def support_type(key: str) -> type[SupportElement] | None:
    """The support type of table `key`, or None."""
    return _TYPES.get(key)


__all__ = [
    "Reader",
    "SupportElement",
    "block",
    "concrete",
    "register_support",
    "register_variant",
    "same",
    "support_type",
    "support_types",
    "unregister_support",
    "variants",
    "zero",
]
